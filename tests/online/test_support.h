// almmpc tests — shared problems with known answers and brute-force references for the min-max
// solvers. Everything here is independent of the solvers under test: the inner maximisation is
// solved by eigen-decomposition and bisection on the secular equation, the outer minimisation by
// Nelder–Mead. Test code may allocate (Eigen dynamic matrices).
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>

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

/// max_{‖z‖ ≤ radius} zᵀHz + 2hᵀz + c for symmetric H ⪰ 0 (a trust-region problem), computed from
/// the eigen-decomposition of H: on the boundary z(λ) = (λI − H)⁻¹h with the secular equation
/// ‖z(λ)‖ = radius solved by bisection on log(λ − λ_max); the hard case (h ⟂ top eigenspace and
/// ‖z(λ_max⁺)‖ < radius) is completed along the top eigenvector.
inline double TrustRegionMax(const Mat& H, const Vec& h, double c, double radius) {
  if (!(radius > 0)) return c;
  Eigen::SelfAdjointEigenSolver<Mat> eigen(0.5 * (H + H.transpose()));
  const Vec values = eigen.eigenvalues();
  const Mat vectors = eigen.eigenvectors();
  const Vec beta = vectors.transpose() * h;
  const int n = static_cast<int>(values.size());
  const double top = values(n - 1);
  const double scale = std::max(1.0, std::abs(top));
  auto z_of = [&](double offset) {  // coordinates of z at λ = top + offset
    Vec z(n);
    for (int i = 0; i < n; ++i) z(i) = beta(i) / ((top - values(i)) + offset);
    return z;
  };
  auto value_of = [&](const Vec& z) {
    double v = c;
    for (int i = 0; i < n; ++i) v += values(i) * z(i) * z(i) + 2 * beta(i) * z(i);
    return v;
  };
  // Hard case: the limit offset → 0 with the top components (β ≈ 0) removed.
  const double tiny = 1e-300;
  Vec z_limit(n);
  bool top_supported = false;
  for (int i = 0; i < n; ++i) {
    const double gap = top - values(i);
    if (gap <= 1e-14 * scale) {
      z_limit(i) = 0;
      if (std::abs(beta(i)) > tiny) top_supported = true;
    } else {
      z_limit(i) = beta(i) / gap;
    }
  }
  if (!top_supported && z_limit.norm() <= radius) {
    Vec z = z_limit;
    z(n - 1) = std::sqrt(radius * radius - z_limit.squaredNorm());
    return value_of(z);
  }
  double lo = std::log(1e-300 + 1e-30 * scale), hi = std::log(h.norm() / radius + 1e-300) + 1.0;
  while (z_of(std::exp(hi)).norm() > radius) hi += 1.0;
  while (z_of(std::exp(lo)).norm() < radius && lo > -700) lo -= 5.0;
  for (int i = 0; i < 400; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (z_of(std::exp(mid)).norm() > radius) lo = mid;
    else hi = mid;
  }
  return value_of(z_of(std::exp(0.5 * (lo + hi))));
}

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
inline double WorstCaseCost(const ReferenceProblem& r, const Vec& U) {
  const Vec phi_x = r.Phi * r.x;
  const Vec b = phi_x + r.F * U;
  const Mat H = r.gamma_bar * r.Qw;
  const double inner = TrustRegionMax(H, H * b, b.dot(H * b), r.f * U.norm());
  return inner + (1 - r.gamma_bar) * phi_x.dot(r.Qw * phi_x) + U.dot(r.Q * U);
}

/// Worst-case expected cost with Y = FÛ, ‖Û‖ ≤ g‖U‖ (the structured model).
inline double StructuredWorstCaseCost(const ReferenceProblem& r, const Vec& U) {
  const Vec phi_x = r.Phi * r.x;
  const Vec b = phi_x + r.F * U;
  const Mat weighted = r.gamma_bar * r.Qw;
  const Mat H = r.F.transpose() * weighted * r.F;
  const double inner = TrustRegionMax(H, r.F.transpose() * weighted * b, b.dot(weighted * b), r.g * U.norm());
  return inner + (1 - r.gamma_bar) * phi_x.dot(r.Qw * phi_x) + U.dot(r.Q * U);
}

/// Nelder–Mead (standard coefficients 1, 2, 0.5, 0.5) with restarts from the best point with a
/// shrinking initial simplex; for the convex objectives here it converges to the minimiser.
template <typename Function>
Vec NelderMead(const Function& function, Vec start, double initial_step, int restarts = 12, int iterations = 4000) {
  const int n = static_cast<int>(start.size());
  Vec best = start;
  double step = initial_step;
  for (int restart = 0; restart < restarts; ++restart) {
    std::vector<Vec> simplex(n + 1, best);
    std::vector<double> values(n + 1);
    for (int i = 0; i < n; ++i) simplex[i + 1](i) += step;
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
      if (std::abs(values[n] - values[0]) <= 1e-17 * std::abs(values[0]) &&
          (simplex[n] - simplex[0]).norm() <= 1e-13 * (1 + simplex[0].norm()))
        break;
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
        const Vec contracted = outside ? Vec(centroid + 0.5 * (reflected - centroid))
                                       : Vec(centroid + 0.5 * (simplex[n] - centroid));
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
    best = simplex[arg];
    step = std::max(1e-3 * step, 1e-12);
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

}  // namespace almmpc::test
