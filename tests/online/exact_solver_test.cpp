#include "online/exact_solver.h"

#include <catch2/catch.hpp>

#include <iostream>

#include "online/nominal_solver.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

using test::Vec;

// The reference minimiser (Nelder–Mead on a function accurate to ~1e-16 relative) locates a smooth
// minimum to ~1e-8 relative or better; the solver's λ is resolved to 1e-12. 1e-7 is the brief.
constexpr double kCostRelativeTolerance = 1e-7;
// U agreement relative to the size of the nominal action (U* may be 0, where a relative error of U
// itself is meaningless).
constexpr double kInputRelativeTolerance = 1e-7;
constexpr int kRandomStates = 50;
// Relative noise of the reference's cost evaluation (eigen-decomposition + bisection, ~50 ulps).
constexpr double kValueNoise = 1e-14;

template <int P>
void CheckAgainstBruteForce(unsigned seed) {
  std::mt19937 rng(seed);
  int at_infinity = 0, interior = 0, at_lower = 0;
  double worst_cost = 0, worst_input = 0;
  int direct = 0;
  for (int trial = 0; trial < kRandomStates; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    const Prediction<P, double> prediction = test::MakeInstancePrediction<P>(instance);
    REQUIRE(prediction.valid);
    const SolverResult<P, double> exact = SolveExact(prediction, instance.x);
    INFO("status " << int(exact.status) << " trial " << trial);
    REQUIRE(IsUsable(exact.status));
    if (exact.status == SolverStatus::kLambdaAtInfinity)
      ++at_infinity;
    else if (exact.status == SolverStatus::kLambdaAtLowerBound)
      ++at_lower;
    else
      ++interior;
    const test::ReferenceProblem reference = test::MakeReferenceProblem(prediction, instance.x);
    const SolverResult<P, double> nominal = SolveNominal(prediction, instance.x);
    const test::WorstCase objective(reference);
    const Vec start = nominal.U;
    const Vec u_ref = test::NelderMead(objective, start, 0.1 * (start.norm() + 1e-3));
    const double cost_ref = objective(u_ref);
    // The reference is an upper bound of the true minimum: the solver may only be better by rounding.
    const double cost_error = std::abs(exact.cost - cost_ref) / cost_ref;
    const double input_error = (Vec(exact.U) - u_ref).norm() / std::max(u_ref.norm(), nominal.U.norm());
    INFO("trial " << trial << " status " << int(exact.status) << " cost " << exact.cost << " ref " << cost_ref << " U "
                  << exact.U.transpose() << " ref " << u_ref.transpose() << " V(U) - V(U_ref) "
                  << objective(Vec(exact.U)) - cost_ref);
    CHECK(cost_error <= kCostRelativeTolerance);
    // V is strongly convex, V(U) ≥ V* + λ_min(Q)‖U − U*‖² (V − ‖U‖²_Q is convex), so a reference
    // known by its values only resolves U to √((V(U_ref) − V(U_solver) + noise)/λ_min(Q)); where
    // that exceeds 1e-7 (weak curvature, hard case) the certificate replaces the direct check.
    const double lambda_min_q = Eigen::SelfAdjointEigenSolver<test::Mat>(test::Mat(prediction.Q)).eigenvalues()(0);
    const double excess = std::max(0.0, cost_ref - objective(Vec(exact.U))) + kValueNoise * cost_ref;
    const double resolvable = std::sqrt(excess / lambda_min_q);
    if (input_error <= kInputRelativeTolerance) ++direct;
    CHECK((input_error <= kInputRelativeTolerance || (Vec(exact.U) - u_ref).norm() <= resolvable));
    // The solver's cost is the worst case at its own U (S-lemma duality, evaluated independently).
    CHECK(std::abs(objective(exact.U) - exact.cost) <= kCostRelativeTolerance * exact.cost);
    worst_cost = std::max(worst_cost, cost_error);
    worst_input = std::max(worst_input, input_error);
  }
  std::cout << "exact vs brute force, P = " << P << ": " << interior << " interior, " << at_lower << " at λ_low, "
            << at_infinity << " at λ → ∞; worst relative error cost " << worst_cost << ", U " << worst_input
            << "; U within 1e-7 directly in " << direct << "/" << kRandomStates
            << ", the rest within the strong-convexity resolution\n";
}

TEST_CASE("exact solver matches a brute-force min-max reference, P = 1", "[exact]") { CheckAgainstBruteForce<1>(11); }
TEST_CASE("exact solver matches a brute-force min-max reference, P = 2", "[exact]") { CheckAgainstBruteForce<2>(12); }

TEST_CASE("exact solver detects the limit λ → ∞ (large f)", "[exact]") {
  // With g = Δ_u/(√α_u M_u) ≥ 1 the perturbation can undo any action: L(λ) decreases towards its
  // limit γ̄‖Φx‖²_{Q_w} and U* = 0.
  std::mt19937 rng(21);
  for (int trial = 0; trial < 10; ++trial) {
    test::RandomInstance instance = test::MakeRandomInstance(rng);
    instance.weights.error_bound = 20;
    instance.weights.alpha_u = 0.5;
    const Prediction<2, double> prediction = test::MakeInstancePrediction<2>(instance);
    const SolverResult<2, double> exact = SolveExact(prediction, instance.x);
    REQUIRE(exact.status == SolverStatus::kLambdaAtInfinity);
    CHECK(exact.U.isZero(0));
    const StackedState<2, double> phi_x = prediction.Phi * instance.x;
    CHECK(exact.cost == Approx(prediction.QwNormSquared(phi_x)).epsilon(1e-14));
    CHECK(std::isfinite(exact.lambda));
    // U = 0 really is the minimiser: random directions never do better.
    const test::ReferenceProblem reference = test::MakeReferenceProblem(prediction, instance.x);
    std::normal_distribution<double> normal(0, 1);
    for (int probe = 0; probe < 20; ++probe) {
      Vec u(4);
      for (int i = 0; i < 4; ++i) u(i) = 0.1 * normal(rng);
      CHECK(test::WorstCaseCost(reference, u) >= exact.cost);
    }
  }
}

TEST_CASE("exact solver: x = 0 and f = 0", "[exact]") {
  std::mt19937 rng(31);
  test::RandomInstance instance = test::MakeRandomInstance(rng);
  const Prediction<2, double> prediction = test::MakeInstancePrediction<2>(instance);
  const SolverResult<2, double> zero = SolveExact(prediction, StateVector<double>(StateVector<double>::Zero()));
  CHECK(zero.status == SolverStatus::kZeroState);
  CHECK(zero.U.isZero(0));
  CHECK(zero.cost == 0);
  instance.weights.error_bound = 0;  // no quantization: the nominal problem
  const Prediction<2, double> exact_nominal = test::MakeInstancePrediction<2>(instance);
  const SolverResult<2, double> nominal_limit = SolveExact(exact_nominal, instance.x);
  const SolverResult<2, double> nominal = SolveNominal(exact_nominal, instance.x);
  CHECK(nominal_limit.status == SolverStatus::kLambdaAtInfinity);
  CHECK((nominal_limit.U - nominal.U).norm() <= 1e-14 * nominal.U.norm());
}

TEST_CASE("exact solver is homogeneous in x and finite for huge x", "[exact]") {
  std::mt19937 rng(41);
  const test::RandomInstance instance = test::MakeRandomInstance(rng);
  const Prediction<2, double> prediction = test::MakeInstancePrediction<2>(instance);
  const SolverResult<2, double> base = SolveExact(prediction, instance.x);
  const SolverResult<2, double> scaled = SolveExact(prediction, StateVector<double>(1e3 * instance.x));
  CHECK((scaled.U - 1e3 * base.U).norm() <= 1e-12 * scaled.U.norm() + 1e-300);
  CHECK(scaled.lambda == Approx(base.lambda).epsilon(1e-12));
  const SolverResult<2, double> huge = SolveExact(prediction, StateVector<double>(1e300, -1e300, 1e300));
  CHECK(internal::AllFinite(huge.U));
  // The cost ~1e600 overflows: reported, not hidden.
  CHECK(huge.status == SolverStatus::kNonFinite);
}

}  // namespace
}  // namespace almmpc
