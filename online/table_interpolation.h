// almmpc — interpolation of a gridded LMI table in its decision variables (W̄, S̄, ν′, m), and
// the lookup that turns them into what the controller reads (W, K, α_u and the certificate).
//
// LMI (19) is affine in its decision variables at a fixed operating point, so the table
// interpolates those (not W): φ_d periodically on [0, 2π), v_d and δ_d on clamped axes.
//
// A table in reduced form (HeadingForm::kReduced) holds heading 0 only. LMI (19) at heading φ
// is the congruence of LMI (19) at heading 0 by blkdiag(P, P, P, I₂, P, I₂), P = blkdiag(R(φ), 1),
// when Q1 commutes with P (docs/lmi.md §"Heading symmetry"). So W̄(φ) = P W̄(0) Pᵀ and
// S̄(φ) = S̄(0) Pᵀ solve it with the same eigenvalues: the lookup interpolates over (v_d, δ_d) at
// heading 0 and rotates, which is exact in φ.
//
// This file is the single source of the lookup: the table schedule (offline/) calls it, the
// certifier uses its interpolation, and `almmpc codegen` copies it verbatim into every generated
// header (hence the include guard and no includes beyond the standard library).
#ifndef ALMMPC_ONLINE_TABLE_INTERPOLATION_H_
#define ALMMPC_ONLINE_TABLE_INTERPOLATION_H_

#include <cmath>
#include <cstdint>

namespace almmpc {

/// Per grid point: W̄ upper triangle (00, 01, 02, 11, 12, 22), S̄ row-major (6), ν′, m.
inline constexpr int kTableValues = 14;
inline constexpr int kValueSbar = 6;  ///< first S̄ entry in the layout above
inline constexpr int kValueNu = 12;   ///< ν′
inline constexpr int kValueM = 13;    ///< m, Lemma 1's multiplier scale (1 for `identity`)
/// π as the lookup uses it (this header depends on nothing of the project).
inline constexpr double kTablePi = 3.14159265358979323846;

/// How a table covers the heading: a periodic grid of headings, or heading 0 only, rotated
/// at lookup (exact when Q1 commutes with the heading rotation).
enum class HeadingForm : std::uint8_t {
  kGridded = 0,
  kReduced = 1,
};

enum class Interpolation : std::uint8_t {
  kLinear = 0,  ///< piecewise (multi)linear: reproduces affine data exactly.
  kCubic = 1,   ///< Catmull–Rom: reproduces polynomials of degree ≤ 2 on uniform grids (interior;
                ///< on a non-periodic axis the end cells use linear extrapolated ghost points).
};

/// A closed axis sampled at `points` equally spaced values; points = 1 is a constant.
template <typename Scalar>
struct TableAxis {
  Scalar min{0};
  Scalar max{0};
  int points{1};
};

/// At most 4 nodes with weights along one axis.
template <typename Scalar>
struct AxisStencil {
  int count{0};
  int index[4]{0, 0, 0, 0};
  Scalar weight[4]{0, 0, 0, 0};
  bool clamped{false};
};

template <typename Scalar>
void CatmullRomWeights(Scalar f, Scalar w[4]) {
  const Scalar f2 = f * f, f3 = f2 * f;
  w[0] = (-f3 + Scalar(2) * f2 - f) / Scalar(2);
  w[1] = (Scalar(3) * f3 - Scalar(5) * f2 + Scalar(2)) / Scalar(2);
  w[2] = (Scalar(-3) * f3 + Scalar(4) * f2 + f) / Scalar(2);
  w[3] = (f3 - f2) / Scalar(2);
}

/// Stencil along the periodic heading axis: nodes φ_i = 2π i / n.
template <typename Scalar>
AxisStencil<Scalar> PeriodicStencil(Scalar phi_rad, int n, Interpolation scheme) {
  using std::floor;
  AxisStencil<Scalar> s;
  const Scalar two_pi = Scalar(2) * Scalar(kTablePi);
  Scalar u = phi_rad / two_pi;
  u = (u - floor(u)) * Scalar(n);  // in [0, n]
  int i0 = static_cast<int>(floor(u));
  Scalar f = u - Scalar(i0);
  if (i0 >= n) i0 = n - 1, f = Scalar(1);
  if (i0 < 0) i0 = 0, f = Scalar(0);
  if (scheme == Interpolation::kLinear) {
    s.count = 2;
    s.index[0] = i0;
    s.index[1] = (i0 + 1) % n;
    s.weight[0] = Scalar(1) - f;
    s.weight[1] = f;
  } else {
    s.count = 4;
    CatmullRomWeights(f, s.weight);
    for (int k = 0; k < 4; ++k) s.index[k] = ((i0 - 1 + k) % n + n) % n;
  }
  return s;
}

/// Stencil along a clamped axis. Outside [min, max] the value is clamped and `clamped` set.
template <typename Scalar>
AxisStencil<Scalar> ClampedStencil(Scalar value, const TableAxis<Scalar>& axis, Interpolation scheme) {
  using std::floor;
  AxisStencil<Scalar> s;
  if (axis.points <= 1) {
    // A constant axis (e.g. the circle's speed): any other value is outside the table.
    using std::abs;
    s.count = 1;
    s.index[0] = 0;
    s.weight[0] = Scalar(1);
    s.clamped = !(abs(value - axis.min) <= Scalar(1e-9) * (Scalar(1) + abs(axis.min)));
    return s;
  }
  const int n = axis.points;
  Scalar u = (value - axis.min) / (axis.max - axis.min) * Scalar(n - 1);
  if (!(u >= Scalar(0))) u = Scalar(0), s.clamped = true;  // also catches NaN
  if (u > Scalar(n - 1)) u = Scalar(n - 1), s.clamped = true;
  int i0 = static_cast<int>(floor(u));
  if (i0 > n - 2) i0 = n - 2;
  const Scalar f = u - Scalar(i0);
  if (scheme == Interpolation::kLinear || n == 2) {
    s.count = 2;
    s.index[0] = i0;
    s.index[1] = i0 + 1;
    s.weight[0] = Scalar(1) - f;
    s.weight[1] = f;
    return s;
  }
  Scalar w[4];
  CatmullRomWeights(f, w);
  // Ghost nodes beyond the ends are linear extrapolations: v₋₁ = 2v₀ − v₁, v_n = 2v_{n−1} − v_{n−2}.
  if (i0 == 0) {
    w[1] += Scalar(2) * w[0];
    w[2] -= w[0];
    w[0] = Scalar(0);
  }
  if (i0 + 2 > n - 1) {
    w[2] += Scalar(2) * w[3];
    w[1] -= w[3];
    w[3] = Scalar(0);
  }
  s.count = 0;
  for (int k = 0; k < 4; ++k) {
    const int index = i0 - 1 + k;
    if (index < 0 || index > n - 1) continue;
    s.index[s.count] = index;
    s.weight[s.count] = w[k];
    ++s.count;
  }
  return s;
}

/// Index of grid point (φ_i, v_j, δ_k): φ fastest, then δ, then v.
inline int TablePointIndex(int i_phi, int i_speed, int i_steer, int n_phi, int n_steer) {
  return (i_speed * n_steer + i_steer) * n_phi + i_phi;
}

/// Result of one interpolation.
template <typename Scalar>
struct InterpolatedValues {
  Scalar values[kTableValues]{};
  bool clamped{false};
  bool uses_uncertified_point{false};  ///< a node with nonzero weight is not feasible.
};

/// Interpolates the 14 decision values at (φ, v, δ). `values` is point-major
/// (kTableValues per point, in TablePointIndex order); `feasible` (may be null) flags points.
template <typename Scalar>
InterpolatedValues<Scalar> InterpolateTable(const Scalar* values, const std::uint8_t* feasible, int n_phi,
                                            const TableAxis<Scalar>& speed, const TableAxis<Scalar>& steer,
                                            Scalar phi_rad, Scalar speed_mps, Scalar steer_rad, Interpolation scheme) {
  InterpolatedValues<Scalar> out;
  const AxisStencil<Scalar> sp = PeriodicStencil(phi_rad, n_phi, scheme);
  const AxisStencil<Scalar> sv = ClampedStencil(speed_mps, speed, scheme);
  const AxisStencil<Scalar> sd = ClampedStencil(steer_rad, steer, scheme);
  out.clamped = sv.clamped || sd.clamped;
  for (int a = 0; a < sv.count; ++a) {
    for (int b = 0; b < sd.count; ++b) {
      for (int c = 0; c < sp.count; ++c) {
        const Scalar w = sv.weight[a] * sd.weight[b] * sp.weight[c];
        if (w == Scalar(0)) continue;
        const int point = TablePointIndex(sp.index[c], sv.index[a], sd.index[b], n_phi, steer.points);
        if (feasible && !feasible[point]) out.uses_uncertified_point = true;
        const Scalar* v = values + static_cast<long>(point) * kTableValues;
        for (int k = 0; k < kTableValues; ++k) out.values[k] += w * v[k];
      }
    }
  }
  return out;
}

/// Rotates decision values from heading 0 to heading φ: W̄ ← P W̄ Pᵀ, S̄ ← S̄ Pᵀ with
/// P = blkdiag(R(φ), 1), R(φ) = [[c, −s], [s, c]]; ν′ and m are invariant.
template <typename Scalar>
void RotateTableValues(Scalar phi_rad, Scalar x[kTableValues]) {
  using std::cos;
  using std::sin;
  const Scalar c = cos(phi_rad), s = sin(phi_rad);
  const Scalar w00 = x[0], w01 = x[1], w02 = x[2], w11 = x[3], w12 = x[4];
  // (R W̄ Rᵀ) on the position block, R times the (position, heading) column, heading entry kept.
  x[0] = c * c * w00 - Scalar(2) * c * s * w01 + s * s * w11;
  x[1] = c * s * (w00 - w11) + (c * c - s * s) * w01;
  x[3] = s * s * w00 + Scalar(2) * c * s * w01 + c * c * w11;
  x[2] = c * w02 - s * w12;
  x[4] = s * w02 + c * w12;
  for (int row = 0; row < 2; ++row) {  // S̄ Pᵀ: each row's position pair times Rᵀ
    Scalar* r = x + kValueSbar + 3 * row;
    const Scalar r0 = r[0], r1 = r[1];
    r[0] = c * r0 - s * r1;
    r[1] = s * r0 + c * r1;
  }
}

/// A table as the lookup reads it: plain arrays, no ownership. `values` and `feasible` are in
/// TablePointIndex order (phi_points = 1 for a reduced table); `cell_max_eig` (may be null)
/// holds the certified bound per cell in TableCellIndex order.
template <typename Scalar>
struct TableView {
  const Scalar* values = nullptr;
  const std::uint8_t* feasible = nullptr;
  const Scalar* cell_max_eig = nullptr;
  HeadingForm heading = HeadingForm::kGridded;
  int phi_points = 1;
  TableAxis<Scalar> speed;
  TableAxis<Scalar> steer;
  Interpolation scheme = Interpolation::kLinear;
  Scalar error_bound{1};  ///< Δ_u
  Scalar range{10};       ///< M_u
};

/// Cell of a value on a clamped axis (a constant axis has the one cell 0).
template <typename Scalar>
int ClampedCell(Scalar value, const TableAxis<Scalar>& axis) {
  using std::floor;
  if (axis.points <= 1) return 0;
  const Scalar u = (value - axis.min) / (axis.max - axis.min) * Scalar(axis.points - 1);
  if (!(u > Scalar(0))) return 0;
  // Compare before converting: a huge u (a speed of 1e300) does not fit an int.
  if (u >= Scalar(axis.points - 2)) return axis.points - 2;
  return static_cast<int>(floor(u));
}

/// Cells along a clamped axis: points − 1, or 1 for a constant axis.
template <typename Scalar>
int AxisCells(const TableAxis<Scalar>& axis) {
  return axis.points <= 1 ? 1 : axis.points - 1;
}

/// Index of the certification cell that holds (φ, v, δ): φ-cell fastest (none in reduced
/// form), then δ-cell, then v-cell.
template <typename Scalar>
int TableCellIndex(const TableView<Scalar>& t, Scalar phi_rad, Scalar speed_mps, Scalar steer_rad) {
  using std::floor;
  int c_phi = 0;
  if (t.heading == HeadingForm::kGridded) {
    const Scalar two_pi = Scalar(2) * Scalar(kTablePi);
    Scalar u = phi_rad / two_pi;
    u = (u - floor(u)) * Scalar(t.phi_points);
    c_phi = static_cast<int>(floor(u));
    if (c_phi >= t.phi_points || c_phi < 0) c_phi = 0;
  }
  const int n_phi = t.heading == HeadingForm::kGridded ? t.phi_points : 1;
  return (ClampedCell(speed_mps, t.speed) * AxisCells(t.steer) + ClampedCell(steer_rad, t.steer)) * n_phi + c_phi;
}

/// What the controller reads at one operating point.
template <typename Scalar>
struct TableLookupResult {
  Scalar W[9];             ///< W = W̄⁻¹, row-major 3×3 (terminal weight of (10)).
  Scalar alpha_u;          ///< quantiser parameter, 0 < α_u < 1.
  Scalar K[6];             ///< K = S̄W̄⁻¹, row-major 2×3 (certified gain).
  Scalar max_eig;          ///< the certificate's bound on λ_max of LMI (19) over the cell (< 0).
  Scalar x[kTableValues];  ///< the interpolated (and, in reduced form, rotated) W̄, S̄, ν′, m.
  bool clamped;            ///< (v_d, δ_d) outside the table: the nearest edge was used.
  bool valid;              ///< false: no certified entry here (do not use W, K, α_u).
};

/// Interpolated decision values at (φ, v, δ), rotated from heading 0 for a reduced table.
template <typename Scalar>
InterpolatedValues<Scalar> InterpolateTableView(const TableView<Scalar>& t, Scalar phi_rad, Scalar speed_mps,
                                                Scalar steer_rad) {
  if (t.heading == HeadingForm::kGridded) {
    return InterpolateTable(t.values, t.feasible, t.phi_points, t.speed, t.steer, phi_rad, speed_mps, steer_rad,
                            t.scheme);
  }
  InterpolatedValues<Scalar> out =
      InterpolateTable(t.values, t.feasible, 1, t.speed, t.steer, Scalar(0), speed_mps, steer_rad, t.scheme);
  RotateTableValues(phi_rad, out.values);
  return out;
}

/// W, K, α_u and the cell's certificate at (φ_d, v_d, δ_d). Never allocates; non-finite input
/// or a W̄ that is not positive definite gives valid = false.
template <typename Scalar>
TableLookupResult<Scalar> LookupTable(const TableView<Scalar>& t, Scalar phi_rad, Scalar speed_mps, Scalar steer_rad) {
  using std::isfinite;
  TableLookupResult<Scalar> r{};
  if (!(isfinite(phi_rad) && isfinite(speed_mps) && isfinite(steer_rad))) return r;
  const InterpolatedValues<Scalar> iv = InterpolateTableView(t, phi_rad, speed_mps, steer_rad);
  const Scalar* x = iv.values;
  for (int k = 0; k < kTableValues; ++k) r.x[k] = x[k];
  r.clamped = iv.clamped;
  // W̄ (symmetric, from its upper triangle) must be positive definite (leading minors).
  const Scalar a00 = x[0], a01 = x[1], a02 = x[2], a11 = x[3], a12 = x[4], a22 = x[5];
  const Scalar c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22, c02 = a01 * a12 - a02 * a11;
  const Scalar det = a00 * c00 + a01 * c01 + a02 * c02;
  if (iv.uses_uncertified_point || !(a00 > Scalar(0)) || !(a00 * a11 - a01 * a01 > Scalar(0)) || !(det > Scalar(0))) {
    return r;
  }
  const Scalar c11 = a00 * a22 - a02 * a02, c12 = a01 * a02 - a00 * a12, c22 = a00 * a11 - a01 * a01;
  const Scalar inv[9] = {c00 / det, c01 / det, c02 / det, c01 / det, c11 / det,
                         c12 / det, c02 / det, c12 / det, c22 / det};
  for (int k = 0; k < 9; ++k) r.W[k] = inv[k];
  for (int i = 0; i < 2; ++i) {
    const Scalar* s = x + kValueSbar + 3 * i;
    for (int j = 0; j < 3; ++j) r.K[i * 3 + j] = s[0] * inv[j] + s[1] * inv[3 + j] + s[2] * inv[6 + j];
  }
  r.alpha_u = t.error_bound * t.error_bound * x[kValueNu] / (x[kValueM] * t.range * t.range);
  // Without a certificate the entry claims none: 0 is never <= −margin.
  r.max_eig = t.cell_max_eig ? t.cell_max_eig[TableCellIndex(t, phi_rad, speed_mps, steer_rad)] : Scalar(0);
  bool finite = isfinite(r.alpha_u) && isfinite(r.max_eig);
  for (int k = 0; k < 9; ++k) finite = finite && isfinite(r.W[k]);
  for (int k = 0; k < 6; ++k) finite = finite && isfinite(r.K[k]);
  r.valid = finite && r.alpha_u > Scalar(0) && r.alpha_u < Scalar(1);
  return r;
}

}  // namespace almmpc

#endif  // ALMMPC_ONLINE_TABLE_INTERPOLATION_H_
