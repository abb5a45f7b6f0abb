// almmpc tests — Algorithm 1 (faithful mode) re-implemented from its text with plain dense
// linear algebra, compared with SolveAlm (online/alm_solver.h → online/alm_core.h).
//
// The reference below shares no code with online/alm_core.h or online/alm_solver.h: it uses the
// Prediction only as data (Φ, F, Q_w, Q, f, γ̄) and forms everything else itself in dense
// Eigen::MatrixXd: ‖Q_w‖ by an SVD, ω(λ) = γ̄Q_w + γ̄Q_w(λI − γ̄Q_w)⁻¹γ̄Q_w with a general
// (LU) inverse, the (36) solve by a full-pivoting LU, Y of (33) with the same general inverse.
// The library instead works in the eigen-coordinates of the blocks of γ̄Q_w, forms Fᵀω F from six
// precomputed group matrices and solves (36) by its own Cholesky.
//
// The two safeguards of the library are mirrored (they are part of the library's definition of
// "faithful mode", alm_core.h, not of the paper's text):
//   * λ_{h+1} = λ_h + σ_h c is projected back to λ₁ if it would fall below λ₁;
//   * if the (36) matrix Q + [λ_h − σ_h c]f²I + FᵀωF is not positive definite (tested here with
//     Eigen's LLT), the regulariser [λ_h − σ_h c] is set to 0 for that iteration, in the solve and
//     in L_h.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <Eigen/Dense>

#include "online/alm_solver.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

using test::Mat;
using test::Vec;

/// Relative agreement required of U, λ and L between the two implementations. Both run the same
/// arithmetic in double, only with different factorisations; the worst conditioned step is the
/// first one, at λ₁ = λ_low(1 + 1e-6), where λ₁I − γ̄Q_w has condition ~1e6, so rounding of
/// ~1e-16 can be amplified to ~1e-10; 1e-9 leaves an order of magnitude on top of that.
constexpr double kRelativeTolerance = 1e-9;
/// L_h contains ‖Φx + FU‖²_{ω(λ)}, and ω has eigenvalues up to λh/(λ − h) ≈ 1e6λ at λ₁: an
/// error in U along that direction is amplified in L. Measured worst 5e-9 with ρ = 10, where the
/// zero-regulariser safeguard fires and λ is projected back to λ₁ (elsewhere ≤ 4e-11); 1e-8.
/// (U and λ, the outputs compared, are held to kRelativeTolerance everywhere.)
constexpr double kCostTolerance = 1e-8;

struct ReferenceRun {
  Vec U;
  double lambda{0};
  double cost{0};  ///< L_h of the last iteration
  int iterations{0};
  bool stopped_on_eta{false};
  bool clamped{false};          ///< either safeguard fired
  int projections{0};           ///< how often λ was projected back to λ₁
  int zero_regularisers{0};     ///< how often the (36) matrix was indefinite and the regulariser set to 0
  int negative_constraints{0};  ///< iterations that computed c < 0 (so −σc raised the regulariser)
};

/// Algorithm 1, faithful mode, from its text (see the comment at the top of the file).
ReferenceRun ReferenceAlgorithm1(const Mat& Phi, const Mat& F, const Mat& Qw, const Mat& Q, double f, double gamma_bar,
                                 const Vec& x, const AlmOptions<double>& options) {
  const int nx = static_cast<int>(Qw.rows());
  const int nu = static_cast<int>(Q.rows());
  const Mat H = gamma_bar * Qw;
  const Mat I_x = Mat::Identity(nx, nx);
  const Mat I_u = Mat::Identity(nu, nu);
  const double qw_norm = Eigen::JacobiSVD<Mat>(Qw).singularValues()(0);  // ‖Q_w‖₂
  const double lambda1 = gamma_bar * qw_norm * (1 + options.lambda_start_offset);
  const double f2 = f * f;
  const Vec phi_x = Phi * x;

  ReferenceRun run;
  double lambda = lambda1;
  double sigma = options.sigma0;
  double c = 0;  // before the first Y
  double previous = std::numeric_limits<double>::infinity();
  for (int h = 1; h <= options.max_iterations; ++h) {
    const Mat shifted_inverse = (lambda * I_x - H).inverse();  // (λI − γ̄Q_w)⁻¹, general LU inverse
    const Mat omega = H + H * shifted_inverse * H;
    const Mat FtOmegaF = F.transpose() * omega * F;
    double regulariser = lambda - sigma * c;
    Mat system = Q + regulariser * f2 * I_u + FtOmegaF;
    if (!std::isfinite(regulariser) || Eigen::LLT<Mat>(system).info() != Eigen::Success) {
      regulariser = 0;
      run.clamped = true;
      ++run.zero_regularisers;
      system = Q + FtOmegaF;
    }
    const Vec U = system.fullPivLu().solve(-(F.transpose() * (omega * phi_x)));
    const Vec b = phi_x + F * U;
    const double L = f2 * regulariser * U.squaredNorm() + U.dot(Q * U) + b.dot(omega * b);
    run.U = U;
    run.lambda = lambda;
    run.cost = L;
    run.iterations = h;
    if (previous - L < options.eta) {
      run.stopped_on_eta = true;
      return run;
    }
    if (h == options.max_iterations) break;
    const Vec Y = shifted_inverse * (H * b);
    c = Y.squaredNorm() - f2 * U.squaredNorm();
    if (c < 0) ++run.negative_constraints;
    double next = lambda + sigma * c;
    if (!(next >= lambda1)) {
      next = lambda1;
      run.clamped = true;
      ++run.projections;
    }
    lambda = next;
    sigma *= options.rho;
    previous = L;
  }
  return run;
}

/// Example 1 (Section 4): l = 0.2 m, T = 0.1 s, v = 0.4 m/s, δ = atan(0.25), Q1 = 2I, Q2 = 0.05I,
/// Δ_u = 1, M_u = 10, γ̄ = 0.9, α_u = 0.5, W from the Riccati equation.
template <int P>
Prediction<P, double> ExampleOnePrediction(double heading_rad) {
  const VehicleParams<double> vehicle{0.2, 0.1};
  const OperatingPoint<double> op = test::ExampleOneOperatingPoint(heading_rad);
  const StateMatrix<double> a = ErrorModelA(op, vehicle);
  const InputMatrix<double> b = ErrorModelB(op, vehicle);
  PredictionWeights<double> w;
  w.W = test::SolveRiccati(a, b, w.Q1, w.Q2).W;
  w.alpha_u = 0.5;
  return MakePrediction<P, double>(a, b, w);
}

/// Car scale: l = 2.7 m, T = 0.05 s, v = 10 m/s, δ = 0.05 rad, Q1 = I, Q2 = diag(1, 10), the
/// defaults γ̄ = 0.9, Δ_u = 1, M_u = 10, α_u = 0.5, W from the Riccati equation.
template <int P>
Prediction<P, double> CarScale(double heading_rad) {
  const VehicleParams<double> vehicle{2.7, 0.05};
  const OperatingPoint<double> op{heading_rad, 10.0, 0.05};
  const StateMatrix<double> a = ErrorModelA(op, vehicle);
  const InputMatrix<double> b = ErrorModelB(op, vehicle);
  PredictionWeights<double> w;
  w.Q1 = StateMatrix<double>::Identity();
  w.Q2 = Eigen::Vector2d(1.0, 10.0).asDiagonal();
  w.W = test::SolveRiccati(a, b, w.Q1, w.Q2).W;
  w.alpha_u = 0.5;
  return MakePrediction<P, double>(a, b, w);
}

struct Agreement {
  double worst_u{0}, worst_lambda{0}, worst_cost{0};
  int states{0}, eta_stops{0}, clamped{0}, projections{0}, zero_regularisers{0}, negative_constraints{0};
  int min_iterations{std::numeric_limits<int>::max()}, max_iterations{0};
};

/// Runs both implementations on `count` seeded random states x = scale ⊙ N(0, I) and checks the
/// agreement state by state.
template <int P>
Agreement Compare(const char* label, const Prediction<P, double>& p, const StateVector<double>& scale,
                  const AlmOptions<double>& options, unsigned seed, int count) {
  REQUIRE(p.valid);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  Agreement a;
  for (int trial = 0; trial < count; ++trial) {
    StateVector<double> x;
    for (int i = 0; i < 3; ++i) x(i) = scale(i) * normal(rng);
    const SolverResult<P, double> lib = SolveAlm(p, x, options);
    const ReferenceRun ref =
        ReferenceAlgorithm1(Mat(p.Phi), Mat(p.F), Mat(p.Qw), Mat(p.Q), p.f, p.gamma_bar, Vec(x), options);
    // The library's cost adds the (1 − γ̄)‖Φx‖²_{Q_w} rest, which does not depend on U.
    const Vec phi_x = Mat(p.Phi) * Vec(x);
    const double ref_cost = ref.cost + (1 - p.gamma_bar) * phi_x.dot(Mat(p.Qw) * phi_x);
    INFO(label << ", trial " << trial << ", x = [" << x.transpose() << "], sigma0 = " << options.sigma0
               << ", rho = " << options.rho);
    REQUIRE(IsUsable(lib.status));
    CHECK(lib.iterations == ref.iterations);
    CHECK((lib.status == SolverStatus::kOk) == ref.stopped_on_eta);
    CHECK(lib.clamped == ref.clamped);
    const double du = (Vec(lib.U) - ref.U).norm() / ref.U.norm();
    const double dl = std::abs(lib.lambda - ref.lambda) / ref.lambda;
    const double dc = std::abs(lib.cost - ref_cost) / ref_cost;
    CHECK(du <= kRelativeTolerance);
    CHECK(dl <= kRelativeTolerance);
    CHECK(dc <= kCostTolerance);
    a.worst_u = std::max(a.worst_u, du);
    a.worst_lambda = std::max(a.worst_lambda, dl);
    a.worst_cost = std::max(a.worst_cost, dc);
    ++a.states;
    a.eta_stops += ref.stopped_on_eta ? 1 : 0;
    a.clamped += ref.clamped ? 1 : 0;
    a.projections += ref.projections;
    a.zero_regularisers += ref.zero_regularisers;
    a.negative_constraints += ref.negative_constraints;
    a.min_iterations = std::min(a.min_iterations, ref.iterations);
    a.max_iterations = std::max(a.max_iterations, ref.iterations);
  }
  std::printf(
      "%-34s sigma0 %.2g rho %.2g: %3d states, iterations %d..%d, eta stops %3d, clamped %3d "
      "(projections %d, zero regularisers %d), c<0 steps %d; worst rel |dU| %.2e, |dlambda| %.2e, "
      "|dL| %.2e\n",
      label, options.sigma0, options.rho, a.states, a.min_iterations, a.max_iterations, a.eta_stops, a.clamped,
      a.projections, a.zero_regularisers, a.negative_constraints, a.worst_u, a.worst_lambda, a.worst_cost);
  return a;
}

// Seeded state scales: Example 1's x(0) = [−0.1, −0.2, 0.2] is of order 0.2; a car tracks to
// about a metre and a few degrees.
const StateVector<double> kExampleScale(0.3, 0.3, 0.3);
const StateVector<double> kCarScale(1.0, 1.0, 0.1);

TEST_CASE("alm matches an independent dense Algorithm 1 (sigma0 = 1, rho = 1)", "[alm][reference]") {
  const AlmOptions<double> options;  // H = 100, σ₀ = 1, ρ = 1, η = 0.01, offset 1e-6
  std::printf("\nSolveAlm vs a dense re-implementation of Algorithm 1 (100 seeded states each)\n");
  Compare<2>("Example 1, P = 2, phi_d = pi/2", ExampleOnePrediction<2>(M_PI / 2), kExampleScale, options, 101, 100);
  Compare<2>("Example 1, P = 2, phi_d = 0.7", ExampleOnePrediction<2>(0.7), kExampleScale, options, 102, 100);
  const Agreement e5 =
      Compare<5>("Example 1, P = 5, phi_d = pi/2", ExampleOnePrediction<5>(M_PI / 2), kExampleScale, options, 103, 100);
  Compare<2>("car scale, P = 2, phi_d = 0.3", CarScale<2>(0.3), kCarScale, options, 104, 100);
  Compare<5>("car scale, P = 5, phi_d = -1.2", CarScale<5>(-1.2), kCarScale, options, 105, 100);
  // The projection safeguard is compared, not only mirrored: these seeded states take it.
  CHECK(e5.projections > 0);
}

TEST_CASE("alm matches the dense Algorithm 1 with sigma0 = 0.5, rho = 1.5 (the -sigma c term and sigma growth)",
          "[alm][reference]") {
  AlmOptions<double> options;
  options.sigma0 = 0.5;
  options.rho = 1.5;
  std::printf("\nSolveAlm vs the dense Algorithm 1 with a growing sigma\n");
  const Agreement e =
      Compare<2>("Example 1, P = 2, phi_d = pi/2", ExampleOnePrediction<2>(M_PI / 2), kExampleScale, options, 201, 30);
  const Agreement c = Compare<5>("car scale, P = 5, phi_d = 0.3", CarScale<5>(0.3), kCarScale, options, 202, 30);
  // The cases must really take λ steps with c ≠ 0 after the first iteration (otherwise σ and
  // the −σc term never enter): more than one iteration on some state.
  CHECK(std::max(e.max_iterations, c.max_iterations) >= 3);
  // ρ = 10: the regulariser λ_h − σ_h c = λ_{h−1} + σ_{h−1}c(1 − ρ) turns negative quickly, which
  // is where the library's zero-regulariser safeguard fires; the counts are printed.
  options.sigma0 = 1;
  options.rho = 10;
  const Agreement e10 =
      Compare<2>("Example 1, P = 2, phi_d = pi/2", ExampleOnePrediction<2>(M_PI / 2), kExampleScale, options, 301, 30);
  const Agreement c10 = Compare<5>("car scale, P = 5, phi_d = 0.3", CarScale<5>(0.3), kCarScale, options, 302, 30);
  // Both safeguards are taken on these seeded states, so both are compared, not only mirrored.
  CHECK(e10.zero_regularisers + c10.zero_regularisers > 0);
  CHECK(e10.projections + c10.projections > 0);
}

}  // namespace
}  // namespace almmpc
