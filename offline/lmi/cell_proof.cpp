#include "offline/lmi/cell_proof.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

namespace almmpc {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

LmiVariables VariablesOf(const std::array<double, kTableValues>& x) {
  return UnpackLmiVariables(Eigen::Map<const Eigen::VectorXd>(x.data(), kTableValues), Multiplier::kScalar);
}

void AddTerm(LmiExpansion* e, const Eigen::MatrixXd& h, int x, int a, int b1, int b2) {
  LmiExpansion::Term t;
  t.x = x, t.a = a, t.b1 = b1, t.b2 = b2;
  for (int i = 0; i < h.rows(); ++i)
    for (int j = 0; j < h.cols(); ++j)
      if (h(i, j) != 0) t.nonzero.emplace_back(i, j), t.value.push_back(h(i, j));
  if (!t.nonzero.empty()) e->terms.push_back(std::move(t));
}

// [lo, hi] widened outward by a few units of rounding (libm and products stay within that).
void Widen(double* lo, double* hi, double ulps) {
  const double w = ulps * kEps * std::max(std::abs(*lo), std::abs(*hi)) + std::numeric_limits<double>::min();
  *lo -= w;
  *hi += w;
}

struct Interval {
  double lo, hi;
};

Interval Multiply(Interval p, Interval q) {
  const double c[4] = {p.lo * q.lo, p.lo * q.hi, p.hi * q.lo, p.hi * q.hi};
  Interval r{*std::min_element(c, c + 4), *std::max_element(c, c + 4)};
  Widen(&r.lo, &r.hi, 2);
  return r;
}

double MaxRowSum(const Eigen::MatrixXd& m) { return m.cwiseAbs().rowwise().sum().maxCoeff(); }

}  // namespace

LmiExpansion LmiExpansion::Build(const LmiParameters& params) {
  using Model = std::pair<Eigen::Matrix3d, Eigen::Matrix<double, 3, 2>>;
  auto f = [&](const Model& model, const std::array<double, kTableValues>& x) {
    return LmiMatrixFromModel(params, model.first, model.second, VariablesOf(x));
  };
  const Model zero{Eigen::Matrix3d::Zero(), Eigen::Matrix<double, 3, 2>::Zero()};
  auto with_a = [&](int e) {
    Model m = zero;
    m.first(e / 3, e % 3) = 1;
    return m;
  };
  auto with_b = [&](int e, int e2 = -1) {
    Model m = zero;
    m.second(e / 2, e % 2) = 1;
    if (e2 >= 0) m.second(e2 / 2, e2 % 2) += 1;
    return m;
  };
  LmiExpansion out;
  const std::array<double, kTableValues> x0{};
  out.constant = f(zero, x0);
  for (int i = 0; i < kTableValues; ++i) {
    std::array<double, kTableValues> xi{};
    xi[static_cast<std::size_t>(i)] = 1;
    const Eigen::MatrixXd mi = f(zero, xi);
    AddTerm(&out, mi - out.constant, i, -1, -1, -1);
    for (int e = 0; e < 9; ++e) AddTerm(&out, f(with_a(e), xi) - mi, i, e, -1, -1);
    if (i != kValueM) {
      for (int e = 0; e < 6; ++e) AddTerm(&out, f(with_b(e), xi) - mi, i, -1, e, -1);
      continue;
    }
    // m enters with B twice (m·B·Bᵀ): the squares, then the cross terms by polarisation.
    for (int e = 0; e < 6; ++e) AddTerm(&out, f(with_b(e), xi) - mi, i, -1, e, e);
    for (int e = 0; e < 6; ++e)
      for (int g = e + 1; g < 6; ++g)
        AddTerm(&out, f(with_b(e, g), xi) - f(with_b(e), xi) - f(with_b(g), xi) + mi, i, -1, e, g);
  }
  return out;
}

Eigen::MatrixXd LmiExpansion::Evaluate(const Eigen::Matrix3d& a, const Eigen::Matrix<double, 3, 2>& b,
                                       const std::array<double, kTableValues>& x) const {
  Eigen::MatrixXd m = constant;
  for (const Term& t : terms) {
    double c = t.x >= 0 ? x[static_cast<std::size_t>(t.x)] : 1.0;
    if (t.a >= 0) c *= a(t.a / 3, t.a % 3);
    if (t.b1 >= 0) c *= b(t.b1 / 2, t.b1 % 2);
    if (t.b2 >= 0) c *= b(t.b2 / 2, t.b2 % 2);
    for (std::size_t k = 0; k < t.nonzero.size(); ++k) m(t.nonzero[k].first, t.nonzero[k].second) += c * t.value[k];
  }
  return m;
}

std::array<double, kTableValues> CellData::At(double f, double g) const {
  std::array<double, kTableValues> x{};
  const double w[4] = {(1 - f) * (1 - g), f * (1 - g), (1 - f) * g, f * g};
  for (int c = 0; c < 4; ++c)
    for (int k = 0; k < kTableValues; ++k)
      x[static_cast<std::size_t>(k)] += w[c] * node[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)];
  return x;
}

OperatingPoint<double> CellData::OpAt(double f, double g) const {
  return {0.0, v0 + f * (v1 - v0), d0 + g * (d1 - d0)};
}

ModelEnclosure EncloseModel(const LmiParameters& params, double v0, double v1, double d0, double d1) {
  std::vector<OperatingPoint<double>> points{{0.0, v0, d0}, {0.0, v1, d0}, {0.0, v0, d1}, {0.0, v1, d1}};
  if (d0 < 0 && d1 > 0) points.push_back({0.0, v0, 0.0}), points.push_back({0.0, v1, 0.0});
  ModelEnclosure e;
  e.a_lo.fill(std::numeric_limits<double>::infinity());
  e.b_lo.fill(std::numeric_limits<double>::infinity());
  e.a_hi.fill(-std::numeric_limits<double>::infinity());
  e.b_hi.fill(-std::numeric_limits<double>::infinity());
  for (const auto& op : points) {
    const Eigen::Matrix3d a = ErrorModelA(op, params.vehicle);
    const Eigen::Matrix<double, 3, 2> b = params.ModelB(op);
    for (int k = 0; k < 9; ++k) {
      e.a_lo[static_cast<std::size_t>(k)] = std::min(e.a_lo[static_cast<std::size_t>(k)], a(k / 3, k % 3));
      e.a_hi[static_cast<std::size_t>(k)] = std::max(e.a_hi[static_cast<std::size_t>(k)], a(k / 3, k % 3));
    }
    for (int k = 0; k < 6; ++k) {
      e.b_lo[static_cast<std::size_t>(k)] = std::min(e.b_lo[static_cast<std::size_t>(k)], b(k / 2, k % 2));
      e.b_hi[static_cast<std::size_t>(k)] = std::max(e.b_hi[static_cast<std::size_t>(k)], b(k / 2, k % 2));
    }
  }
  // tan, cos and the few products of (3)–(4) are each within a couple of units of rounding.
  for (int k = 0; k < 9; ++k) Widen(&e.a_lo[static_cast<std::size_t>(k)], &e.a_hi[static_cast<std::size_t>(k)], 16);
  for (int k = 0; k < 6; ++k) Widen(&e.b_lo[static_cast<std::size_t>(k)], &e.b_hi[static_cast<std::size_t>(k)], 16);
  return e;
}

namespace {

double Magnitude(Interval i) { return std::max(std::abs(i.lo), std::abs(i.hi)); }

// How every factor of M(z) = Σ_t c_t(z) H_t moves over the box [f0, f1] × [g0, g1] from its
// centre (f_c, g_c): the decision values exactly, Δx(z) = (f−f_c) x_f + (g−g_c) x_g +
// (f−f_c)(g−g_c) x_fg (bilinear), and enclosed, dx; the model's entries enclosed, da and db.
struct BoxVariation {
  std::array<double, kTableValues> xc{}, xf{}, xg{}, xfg{};
  Eigen::Matrix3d ac;
  Eigen::Matrix<double, 3, 2> bc;
  double hf = 0, hg = 0;  ///< the half-widths of the box in f and g
  std::array<Interval, kTableValues> dx;
  std::array<Interval, 9> da;
  std::array<Interval, 6> db;
};

BoxVariation VaryOverBox(const LmiParameters& params, const CellData& cell, double f0, double f1, double g0, double g1,
                         const OperatingPoint<double>& center) {
  BoxVariation v;
  const double fc = 0.5 * (f0 + f1), gc = 0.5 * (g0 + g1);
  v.xc = cell.At(fc, gc);
  v.ac = ErrorModelA(center, params.vehicle);
  v.bc = params.ModelB(center);
  // Enclosures of every decision value over the box: bilinear, so the extremes are at the corners.
  std::array<Interval, kTableValues> xr;
  for (int k = 0; k < kTableValues; ++k)
    xr[static_cast<std::size_t>(k)] = {std::numeric_limits<double>::infinity(),
                                       -std::numeric_limits<double>::infinity()};
  for (double f : {f0, f1}) {
    for (double g : {g0, g1}) {
      const std::array<double, kTableValues> xv = cell.At(f, g);
      for (int k = 0; k < kTableValues; ++k) {
        Interval& r = xr[static_cast<std::size_t>(k)];
        r.lo = std::min(r.lo, xv[static_cast<std::size_t>(k)]);
        r.hi = std::max(r.hi, xv[static_cast<std::size_t>(k)]);
      }
    }
  }
  for (Interval& r : xr) Widen(&r.lo, &r.hi, 4);
  const OperatingPoint<double> lo = cell.OpAt(f0, g0), hi = cell.OpAt(f1, g1);
  const ModelEnclosure model = EncloseModel(params, lo.speed_mps, hi.speed_mps, lo.steer_rad, hi.steer_rad);
  const std::array<double, kTableValues>& n00 = cell.node[0];
  const std::array<double, kTableValues>& n10 = cell.node[1];
  const std::array<double, kTableValues>& n01 = cell.node[2];
  const std::array<double, kTableValues>& n11 = cell.node[3];
  for (std::size_t k = 0; k < static_cast<std::size_t>(kTableValues); ++k) {
    v.xfg[k] = n11[k] - n10[k] - n01[k] + n00[k];
    v.xf[k] = (n10[k] - n00[k]) + gc * v.xfg[k];
    v.xg[k] = (n01[k] - n00[k]) + fc * v.xfg[k];
  }
  v.hf = 0.5 * (f1 - f0), v.hg = 0.5 * (g1 - g0);
  for (int e = 0; e < 9; ++e)
    v.da[static_cast<std::size_t>(e)] = {model.a_lo[static_cast<std::size_t>(e)] - v.ac(e / 3, e % 3),
                                         model.a_hi[static_cast<std::size_t>(e)] - v.ac(e / 3, e % 3)};
  for (int e = 0; e < 6; ++e)
    v.db[static_cast<std::size_t>(e)] = {model.b_lo[static_cast<std::size_t>(e)] - v.bc(e / 2, e % 2),
                                         model.b_hi[static_cast<std::size_t>(e)] - v.bc(e / 2, e % 2)};
  for (int k = 0; k < kTableValues; ++k)
    v.dx[static_cast<std::size_t>(k)] = {xr[static_cast<std::size_t>(k)].lo - v.xc[static_cast<std::size_t>(k)],
                                         xr[static_cast<std::size_t>(k)].hi - v.xc[static_cast<std::size_t>(k)]};
  return v;
}

// What the terms of M(z) − M(z_c) add up to, in the centre's congruence X:
//   group[g]:  the first-order matrices, grouped by what varies (three for x: J(x_f), J(x_g),
//              J(x_fg); one for each model entry), so that their cancellations stay exact;
//   spread:    Σ |coefficient| |Xᵀ G X| of the products of two or more Δ (bounded term by term);
//   magnitude: |A_c| + Σ_t max|c_t| |H_t| (for the rounding slack).
struct BoxSums {
  std::vector<Eigen::MatrixXd> group;
  std::array<double, 18> group_size{};
  Eigen::MatrixXd spread, magnitude, scratch;
};

// |Xᵀ (scale Σ_k value_k e_r e_cᵀ) X|, formed in `d`.
Eigen::MatrixXd CongruenceAbs(const Eigen::MatrixXd& x, const std::vector<std::pair<int, int>>& nz,
                              const std::vector<double>& value, double scale, Eigen::MatrixXd* d) {
  d->setZero();
  for (std::size_t k = 0; k < nz.size(); ++k)
    d->noalias() += (scale * value[k]) * x.row(nz[k].first).transpose() * x.row(nz[k].second);
  return d->cwiseAbs();
}

// One term c_t(z) H_t, c_t a product of factors p (x_i, a_e, b_e):
//   Π(p_c + Δp) − Π p_c = Σ_k Δp_k Π_{j≠k} p_jc + (products of two or more Δp).
void AddBoxTerm(const LmiExpansion::Term& t, const BoxVariation& v, const Eigen::MatrixXd& x, BoxSums* sums) {
  // Factors of the term: value at the centre and variation over the box.
  struct Factor {
    double center;
    Interval delta;
    int group;  // the first-order group of this factor (x: handled separately)
  };
  Factor f[4];
  int nf = 0;
  double xcoef = 0;  // for the x-groups: product of the non-x factors at the centre
  if (t.x >= 0) f[nf++] = {v.xc[static_cast<std::size_t>(t.x)], v.dx[static_cast<std::size_t>(t.x)], -1};
  if (t.a >= 0) f[nf++] = {v.ac(t.a / 3, t.a % 3), v.da[static_cast<std::size_t>(t.a)], 3 + t.a};
  for (int b : {t.b1, t.b2})
    if (b >= 0) f[nf++] = {v.bc(b / 2, b % 2), v.db[static_cast<std::size_t>(b)], 12 + b};
  xcoef = 1;
  for (int k = 1; k < nf; ++k) xcoef *= f[k].center;
  Interval full{1, 1};
  for (int k = 0; k < nf; ++k) full = Multiply(full, {f[k].center + f[k].delta.lo, f[k].center + f[k].delta.hi});
  const double size = Magnitude(full);
  for (std::size_t k = 0; k < t.nonzero.size(); ++k)
    sums->magnitude(t.nonzero[k].first, t.nonzero[k].second) += size * std::abs(t.value[k]);
  // First order: x-groups (t.x >= 0 always holds for LMI (19): every term carries a decision value).
  if (t.x >= 0) {
    const std::size_t i = static_cast<std::size_t>(t.x);
    const double yf = v.xf[i] * xcoef, yg = v.xg[i] * xcoef, yfg = v.xfg[i] * xcoef;
    for (std::size_t k = 0; k < t.nonzero.size(); ++k) {
      const auto [r, c] = t.nonzero[k];
      sums->group[0](r, c) += yf * t.value[k];
      sums->group[1](r, c) += yg * t.value[k];
      sums->group[2](r, c) += yfg * t.value[k];
    }
  }
  // First order in each model factor: Δp_k Π_{j≠k} p_jc.
  for (int k = 0; k < nf; ++k) {
    if (f[k].group < 0) continue;
    double others = 1;
    for (int j = 0; j < nf; ++j)
      if (j != k) others *= f[j].center;
    for (std::size_t q = 0; q < t.nonzero.size(); ++q)
      sums->group[static_cast<std::size_t>(f[k].group)](t.nonzero[q].first, t.nonzero[q].second) += others * t.value[q];
  }
  // Second and higher order: Π(p_c + Δp) − Π p_c − Σ_k Δp_k Π_{j≠k} p_jc over all subsets of ≥ 2 factors.
  double higher = 0;
  for (int mask = 0; mask < (1 << nf); ++mask) {
    if (__builtin_popcount(static_cast<unsigned>(mask)) < 2) continue;
    double term = 1;
    for (int k = 0; k < nf; ++k) term *= (mask >> k & 1) ? Magnitude(f[k].delta) : std::abs(f[k].center);
    higher += term;
  }
  higher *= 1 + 16 * kEps;
  if (higher > 0) sums->spread += CongruenceAbs(x, t.nonzero, t.value, higher, &sums->scratch);
}

}  // namespace

BoxBound BoundBox(const LmiExpansion& expansion, const LmiParameters& params, const CellData& cell, double f0,
                  double f1, double g0, double g1) {
  BoxBound out;
  out.center = cell.OpAt(0.5 * (f0 + f1), 0.5 * (g0 + g1));
  const BoxVariation v = VaryOverBox(params, cell, f0, f1, g0, g1, out.center);
  const Eigen::MatrixXd neg = -LmiMatrixFromModel(params, v.ac, v.bc, VariablesOf(v.xc));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(neg);
  if (es.info() != Eigen::Success) {
    out.center_max_eig = std::numeric_limits<double>::infinity();
    return out;
  }
  out.center_max_eig = -es.eigenvalues()[0];
  if (!(es.eigenvalues()[0] > 0)) return out;
  // The centre's congruence: Xᵀ(−M_c)X = I up to rounding r0.
  const Eigen::MatrixXd x = es.eigenvectors() * es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal();
  const int n = static_cast<int>(neg.rows());
  const double r0 = MaxRowSum(x.transpose() * neg * x - Eigen::MatrixXd::Identity(n, n));

  // Group matrices (dense 16×16, in the original coordinates) and their coefficient sizes.
  BoxSums sums;
  sums.group.assign(3 + 9 + 6, Eigen::MatrixXd::Zero(n, n));
  sums.group_size[0] = v.hf, sums.group_size[1] = v.hg, sums.group_size[2] = v.hf * v.hg;
  for (int e = 0; e < 9; ++e)
    sums.group_size[static_cast<std::size_t>(3 + e)] = Magnitude(v.da[static_cast<std::size_t>(e)]);
  for (int e = 0; e < 6; ++e)
    sums.group_size[static_cast<std::size_t>(12 + e)] = Magnitude(v.db[static_cast<std::size_t>(e)]);
  sums.spread = Eigen::MatrixXd::Zero(n, n);
  sums.magnitude = neg.cwiseAbs();
  sums.scratch.resize(n, n);
  for (const LmiExpansion::Term& t : expansion.terms) AddBoxTerm(t, v, x, &sums);
  for (std::size_t g = 0; g < sums.group.size(); ++g) {
    if (!(sums.group_size[g] > 0)) continue;
    const Eigen::MatrixXd gx = x.transpose() * sums.group[g] * x;
    sums.spread += (sums.group_size[g] * (1 + 16 * kEps)) * gx.cwiseAbs();
    sums.magnitude += sums.group_size[g] * sums.group[g].cwiseAbs();
  }
  const Eigen::MatrixXd xabs = x.cwiseAbs();
  // Rounding in forming XᵀA_cX, the XᵀH_tX and their sums: γ_n-type bounds, n = 16, generously.
  const double slack = 64 * n * kEps * MaxRowSum(xabs.transpose() * sums.magnitude * xabs);
  out.r = r0 + MaxRowSum(sums.spread) * (1 + 64 * kEps) + slack;
  if (!(out.r < 1)) return out;
  const double xtx = MaxRowSum(x.transpose() * x) * (1 + 64 * n * kEps);
  out.bounded = true;
  out.bound = -(1 - out.r) / xtx;
  return out;
}

}  // namespace almmpc
