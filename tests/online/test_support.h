// almmpc tests — shared problems with known answers and brute-force references for the min-max
// solvers. Everything here is independent of the solvers under test: the inner maximisation is
// solved by eigen-decomposition and bisection on the secular equation, the outer minimisation by
// Nelder–Mead. Test code may allocate (Eigen dynamic matrices).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "online/controller.h"
#include "online/input_limits.h"
#include "online/model.h"
#include "online/prediction.h"
#include "online/schedule.h"

namespace almmpc::test {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

/// Paper Example 1 (Section 4): T = 0.1 s, l = 0.2 m, circle r = 0.8 m, v = 0.4 m/s,
/// δ = atan(l/r) = atan(0.25), Q1 = 2I, Q2 = 0.05I, Δ_u = 1, M_u = 10, γ̄ = 0.9.
inline OperatingPoint<double> ExampleOneOperatingPoint(double heading_rad) {
  return {heading_rad, 0.4, std::atan(0.25)};
}

/// W and K of the discrete Riccati equation W = Q1 + AᵀWA − AᵀWB(Q2 + BᵀWB)⁻¹BᵀWA, u = Kx:
/// an SPD terminal weight and a stabilising gain for the stub schedule (not the LMI solution).
struct RiccatiSolution {
  StateMatrix<double> W;
  GainMatrix<double> K;
};
inline RiccatiSolution SolveRiccati(const StateMatrix<double>& a, const InputMatrix<double>& b,
                                    const StateMatrix<double>& q1, const Eigen::Matrix2d& q2) {
  StateMatrix<double> w = q1;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Matrix2d s = q2 + b.transpose() * w * b;
    const StateMatrix<double> next =
        q1 + a.transpose() * w * a - a.transpose() * w * b * s.ldlt().solve(b.transpose() * w * a);
    const double change = (next - w).norm();
    w = 0.5 * (next + next.transpose());
    if (change < 1e-13 * w.norm()) break;
  }
  const Eigen::Matrix2d s = q2 + b.transpose() * w * b;
  return {w, -s.ldlt().solve(b.transpose() * w * a)};
}

/// A car-scale turn: l = 2.7 m, T = 0.05 s, 10 m/s on κ = 0.04 /m (a_y = 4 m/s²) at heading
/// 0.3 rad, Q1 = I, Q2 = diag(1, 10), and the Riccati entry at its operating point (α_u = 0.5).
struct CarTurnProblem {
  ControllerConfig<double> config;
  ReferenceSample<double> ref;
  ScheduleEntry<double> entry;

  CarTurnProblem() {
    config.vehicle = {2.7, 0.05};
    config.q1_diag = StateVector<double>(1, 1, 1);
    config.q2_diag = InputVector<double>(1, 10);
    ref.speed_mps = 10;
    ref.curvature_per_m = 0.04;
    ref.steer_rad = std::atan(2.7 * 0.04);
    ref.heading_rad = 0.3;
    ref.heading_rate_radps = 0.4;
    const OperatingPoint<double> op = ref.Operating();
    const RiccatiSolution riccati = SolveRiccati(ErrorModelA(op, config.vehicle), ErrorModelB(op, config.vehicle),
                                                 config.q1_diag.asDiagonal(), config.q2_diag.asDiagonal());
    entry.W = riccati.W;
    entry.K = riccati.K;
    entry.alpha_u = 0.5;
  }
};

/// A schedule that returns one fixed entry (or kUnavailable); it does not allocate.
class StubSchedule : public Schedule<double> {
 public:
  explicit StubSchedule(const ScheduleEntry<double>& entry, ScheduleStatus status = ScheduleStatus::kOk)
      : entry_(entry), status_(status) {}
  ScheduleStatus Lookup(const OperatingPoint<double>&, ScheduleEntry<double>* entry) override {
    ++lookups_;
    *entry = entry_;
    return status_;
  }
  int lookups() const { return lookups_; }

 private:
  ScheduleEntry<double> entry_;
  ScheduleStatus status_;
  int lookups_{0};
};

/// max_{‖z‖ ≤ radius} zᵀHz + 2hᵀz + c for a fixed symmetric H ⪰ 0 (a trust-region problem), from
/// the eigen-decomposition of H (computed once): on the boundary z(λ) = (λI − H)⁻¹h with the
/// secular equation ‖z(λ)‖ = radius solved by bisection on log(λ − λ_max); the hard case
/// (h ⟂ top eigenspace and ‖z(λ_max⁺)‖ < radius) is completed along the top eigenvector.
class TrustRegionMax {
 public:
  explicit TrustRegionMax(const Mat& H) {
    Eigen::SelfAdjointEigenSolver<Mat> eigen(0.5 * (H + H.transpose()));
    values_ = eigen.eigenvalues();
    vectors_ = eigen.eigenvectors();
  }

  double operator()(const Vec& h, double c, double radius) const {
    if (!(radius > 0)) return c;
    const Vec beta = vectors_.transpose() * h;
    const int n = static_cast<int>(values_.size());
    const double top = values_(n - 1);
    const double scale = std::max(1.0, std::abs(top));
    auto z_norm2 = [&](double offset) {
      double sum = 0;
      for (int i = 0; i < n; ++i) {
        const double zi = beta(i) / ((top - values_(i)) + offset);
        sum += zi * zi;
      }
      return sum;
    };
    auto value_of = [&](const Vec& z) {
      double v = c;
      for (int i = 0; i < n; ++i) v += values_(i) * z(i) * z(i) + 2 * beta(i) * z(i);
      return v;
    };
    Vec z_limit(n);
    bool top_supported = false;
    for (int i = 0; i < n; ++i) {
      const double gap = top - values_(i);
      if (gap <= 1e-14 * scale) {
        z_limit(i) = 0;
        if (std::abs(beta(i)) > 1e-300) top_supported = true;
      } else {
        z_limit(i) = beta(i) / gap;
      }
    }
    if (!top_supported && z_limit.norm() <= radius) {
      Vec z = z_limit;
      z(n - 1) = std::sqrt(radius * radius - z_limit.squaredNorm());
      return value_of(z);
    }
    const double r2 = radius * radius;
    double lo = std::log(1e-30 * scale), hi = std::log(h.norm() / radius + 1e-300) + 1.0;
    while (z_norm2(std::exp(hi)) > r2) hi += 1.0;
    while (z_norm2(std::exp(lo)) < r2 && lo > -700) lo -= 5.0;
    for (int i = 0; i < 120 && hi - lo > 1e-15; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (z_norm2(std::exp(mid)) > r2)
        lo = mid;
      else
        hi = mid;
    }
    const double offset = std::exp(0.5 * (lo + hi));
    Vec z(n);
    for (int i = 0; i < n; ++i) z(i) = beta(i) / ((top - values_(i)) + offset);
    return value_of(z);
  }

 private:
  Vec values_;
  Mat vectors_;
};

/// The data of the min-max problem, copied into dynamic matrices.
struct ReferenceProblem {
  Mat Phi, F, Qw, Q;
  double gamma_bar, f, g;
  Vec x;
};

template <int P>
ReferenceProblem MakeReferenceProblem(const Prediction<P, double>& p, const StateVector<double>& x) {
  return {p.Phi, p.F, p.Qw, p.Q, p.gamma_bar, p.f, p.g, x};
}

/// Worst-case expected cost max_{‖Y‖ ≤ f‖U‖} E{J} (the unstructured model of (27)).
class WorstCase {
 public:
  explicit WorstCase(const ReferenceProblem& r) : r_(r), inner_(r.gamma_bar * r.Qw) {}
  double operator()(const Vec& U) const {
    const Vec phi_x = r_.Phi * r_.x;
    const Vec b = phi_x + r_.F * U;
    const Vec hb = r_.gamma_bar * (r_.Qw * b);
    return inner_(hb, b.dot(hb), r_.f * U.norm()) + (1 - r_.gamma_bar) * phi_x.dot(r_.Qw * phi_x) + U.dot(r_.Q * U);
  }

 private:
  ReferenceProblem r_;
  TrustRegionMax inner_;
};
inline double WorstCaseCost(const ReferenceProblem& r, const Vec& U) { return WorstCase(r)(U); }

/// Worst-case expected cost with Y = FÛ, ‖Û‖ ≤ g‖U‖ (the structured model).
class StructuredWorstCase {
 public:
  explicit StructuredWorstCase(const ReferenceProblem& r)
      : r_(r), inner_(r.F.transpose() * (r.gamma_bar * r.Qw) * r.F) {}
  double operator()(const Vec& U) const {
    const Vec phi_x = r_.Phi * r_.x;
    const Vec b = phi_x + r_.F * U;
    const Vec hb = r_.gamma_bar * (r_.Qw * b);
    return inner_(r_.F.transpose() * hb, b.dot(hb), r_.g * U.norm()) + (1 - r_.gamma_bar) * phi_x.dot(r_.Qw * phi_x) +
           U.dot(r_.Q * U);
  }

 private:
  ReferenceProblem r_;
  TrustRegionMax inner_;
};

/// Nelder–Mead (standard coefficients 1, 2, 0.5, 0.5) with restarts from the best point; each
/// restart uses a randomly rotated initial simplex (seeded) whose size shrinks by √10, so that the
/// method does not stall on the ridges of the nonsmooth (but strongly convex) worst-case cost.
template <typename Function>
Vec NelderMead(const Function& function, Vec start, double initial_step, int restarts = 80, int iterations = 3000) {
  const int n = static_cast<int>(start.size());
  std::mt19937 rng(12345);
  std::normal_distribution<double> normal(0, 1);
  Vec best = start;
  double best_value = function(best);
  double step = initial_step;
  for (int restart = 0; restart < restarts; ++restart) {
    Mat random(n, n);
    for (int i = 0; i < n * n; ++i) random(i) = normal(rng);
    const Mat basis = Eigen::HouseholderQR<Mat>(random).householderQ();
    std::vector<Vec> simplex(n + 1, best);
    std::vector<double> values(n + 1);
    for (int i = 0; i < n; ++i) simplex[i + 1] += step * basis.col(i);
    for (int i = 0; i <= n; ++i) values[i] = function(simplex[i]);
    for (int it = 0; it < iterations; ++it) {
      std::vector<int> order(n + 1);
      for (int i = 0; i <= n; ++i) order[i] = i;
      std::sort(order.begin(), order.end(), [&](int a, int b) { return values[a] < values[b]; });
      std::vector<Vec> s2(n + 1);
      std::vector<double> v2(n + 1);
      for (int i = 0; i <= n; ++i) {
        s2[i] = simplex[order[i]];
        v2[i] = values[order[i]];
      }
      simplex = s2;
      values = v2;
      double diameter = 0;
      for (int i = 1; i <= n; ++i) diameter = std::max(diameter, (simplex[i] - simplex[0]).norm());
      if (diameter <= 1e-14 * (1 + simplex[0].norm())) break;
      Vec centroid = Vec::Zero(n);
      for (int i = 0; i < n; ++i) centroid += simplex[i];
      centroid /= n;
      const Vec reflected = centroid + (centroid - simplex[n]);
      const double fr = function(reflected);
      if (fr < values[0]) {
        const Vec expanded = centroid + 2.0 * (centroid - simplex[n]);
        const double fe = function(expanded);
        if (fe < fr) {
          simplex[n] = expanded;
          values[n] = fe;
        } else {
          simplex[n] = reflected;
          values[n] = fr;
        }
      } else if (fr < values[n - 1]) {
        simplex[n] = reflected;
        values[n] = fr;
      } else {
        const bool outside = fr < values[n];
        const Vec contracted =
            outside ? Vec(centroid + 0.5 * (reflected - centroid)) : Vec(centroid + 0.5 * (simplex[n] - centroid));
        const double fc = function(contracted);
        if (fc < std::min(fr, values[n])) {
          simplex[n] = contracted;
          values[n] = fc;
        } else {
          for (int i = 1; i <= n; ++i) {
            simplex[i] = simplex[0] + 0.5 * (simplex[i] - simplex[0]);
            values[i] = function(simplex[i]);
          }
        }
      }
    }
    int arg = 0;
    for (int i = 1; i <= n; ++i)
      if (values[i] < values[arg]) arg = i;
    if (values[arg] <= best_value) {
      best = simplex[arg];
      best_value = values[arg];
    }
    step = std::max(step / 3.0, 1e-12 * (1 + best.norm()));
  }
  return best;
}

/// A random symmetric positive definite 3×3 matrix with eigenvalues in [low, high].
inline StateMatrix<double> RandomSpd(std::mt19937& rng, double low, double high) {
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uniform(low, high);
  StateMatrix<double> m;
  for (int i = 0; i < 9; ++i) m(i) = normal(rng);
  const Eigen::HouseholderQR<StateMatrix<double>> qr(m);
  const StateMatrix<double> q = qr.householderQ();
  const StateVector<double> d(uniform(rng), uniform(rng), uniform(rng));
  return q * d.asDiagonal() * q.transpose();
}

/// A random instance of the min-max problem: operating point, weights, α_u ∈ (0, 1), state.
struct RandomInstance {
  OperatingPoint<double> op;
  VehicleParams<double> vehicle;
  PredictionWeights<double> weights;
  StateVector<double> x;
};

inline RandomInstance MakeRandomInstance(std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> normal(0, 1);
  RandomInstance r;
  r.op = {(2 * unit(rng) - 1) * M_PI, 0.05 + 0.95 * unit(rng), (2 * unit(rng) - 1) * 0.8};
  r.vehicle.sample_time_s = 0.05 + 0.45 * unit(rng);
  r.weights.Q1 = StateVector<double>(0.5 + 2.5 * unit(rng), 0.5 + 2.5 * unit(rng), 0.5 + 2.5 * unit(rng)).asDiagonal();
  r.weights.Q2 = Eigen::Vector2d(0.01 + 0.5 * unit(rng), 0.01 + 0.5 * unit(rng)).asDiagonal();
  r.weights.W = RandomSpd(rng, 0.5, 20.0);
  r.weights.gamma_bar = 0.5 + 0.5 * unit(rng);
  r.weights.alpha_u = 0.02 + 0.96 * unit(rng);
  r.weights.error_bound = 0.2 + 2.8 * unit(rng);
  r.weights.range = 10;
  for (int i = 0; i < 3; ++i) r.x(i) = 0.5 * normal(rng);
  return r;
}

template <int P>
Prediction<P, double> MakeInstancePrediction(const RandomInstance& r) {
  return MakePrediction<P, double>(ErrorModelA(r.op, r.vehicle), ErrorModelB(r.op, r.vehicle), r.weights);
}

/// Random limits of car scale around a random operating point.
struct RandomLimits {
  InputLimits<double> limits;
  double speed_mps, steer_rad, previous_steer_rad;
};
inline RandomLimits DrawLimits(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RandomLimits r;
  r.limits.steer_max_rad = 0.1 + 0.5 * unit(rng);
  r.limits.steer_rate_max_radps = 0.2 + 1.0 * unit(rng);
  r.speed_mps = 2 + 18 * unit(rng);
  r.limits.speed_min_mps = r.speed_mps - 3 * unit(rng);
  r.limits.speed_max_mps = r.speed_mps + 3 * unit(rng);
  r.steer_rad = (2 * unit(rng) - 1) * 1.2 * r.limits.steer_max_rad;  // sometimes beyond the limit
  r.previous_steer_rad = (2 * unit(rng) - 1) * r.limits.steer_max_rad;
  if (unit(rng) < 0.2) r.limits.speed_min_mps = -std::numeric_limits<double>::infinity();
  if (unit(rng) < 0.2) r.limits.steer_rate_max_radps = std::numeric_limits<double>::infinity();
  return r;
}

}  // namespace almmpc::test
