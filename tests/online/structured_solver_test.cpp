#include "online/structured_solver.h"

#include <catch2/catch.hpp>

#include <iostream>

#include "online/exact_solver.h"
#include "online/nominal_solver.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

using test::Vec;

// As in exact_solver_test.cpp: the Nelder–Mead reference resolves a smooth minimum to ~1e-8.
constexpr double kCostRelativeTolerance = 1e-7;
constexpr double kInputRelativeTolerance = 1e-7;  // relative to max(‖U_ref‖, ‖U_nominal‖)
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
    const SolverResult<P, double> structured = SolveStructured(prediction, instance.x);
    INFO("trial " << trial << " status " << int(structured.status));
    REQUIRE(IsUsable(structured.status));
    if (structured.status == SolverStatus::kLambdaAtInfinity)
      ++at_infinity;
    else if (structured.status == SolverStatus::kLambdaAtLowerBound)
      ++at_lower;
    else
      ++interior;
    const test::ReferenceProblem reference = test::MakeReferenceProblem(prediction, instance.x);
    const SolverResult<P, double> nominal = SolveNominal(prediction, instance.x);
    const test::StructuredWorstCase objective(reference);
    const Vec u_ref = test::NelderMead(objective, Vec(nominal.U), 0.1 * (nominal.U.norm() + 1e-3));
    const double cost_ref = objective(u_ref);
    const double cost_error = std::abs(structured.cost - cost_ref) / cost_ref;
    const double input_error = (Vec(structured.U) - u_ref).norm() / std::max(u_ref.norm(), nominal.U.norm());
    INFO("cost " << structured.cost << " ref " << cost_ref << " U " << structured.U.transpose() << " ref "
                 << u_ref.transpose() << " V(U) - V(U_ref) " << objective(Vec(structured.U)) - cost_ref);
    CHECK(cost_error <= kCostRelativeTolerance);
    // V is strongly convex, V(U) ≥ V* + λ_min(Q)‖U − U*‖² (V − ‖U‖²_Q is convex), so a reference
    // known by its values only resolves U to √((V(U_ref) − V(U_solver) + noise)/λ_min(Q)); where
    // that exceeds 1e-7 (weak curvature, hard case) the certificate replaces the direct check.
    const double lambda_min_q = Eigen::SelfAdjointEigenSolver<test::Mat>(test::Mat(prediction.Q)).eigenvalues()(0);
    const double excess = std::max(0.0, cost_ref - objective(Vec(structured.U))) + kValueNoise * cost_ref;
    const double resolvable = std::sqrt(excess / lambda_min_q);
    if (input_error <= kInputRelativeTolerance) ++direct;
    CHECK((input_error <= kInputRelativeTolerance || (Vec(structured.U) - u_ref).norm() <= resolvable));
    CHECK(std::abs(objective(structured.U) - structured.cost) <= kCostRelativeTolerance * structured.cost);
    // The structured set {FÛ} is inside the unstructured ball ‖Y‖ ≤ f‖U‖: never more conservative.
    const SolverResult<P, double> exact = SolveExact(prediction, instance.x);
    CHECK(structured.cost <= exact.cost * (1 + kCostRelativeTolerance));
    worst_cost = std::max(worst_cost, cost_error);
    worst_input = std::max(worst_input, input_error);
  }
  std::cout << "structured vs brute force, P = " << P << ": " << interior << " interior, " << at_lower << " at λ_low, "
            << at_infinity << " at λ → ∞; worst relative error cost " << worst_cost << ", U " << worst_input
            << "; U within 1e-7 directly in " << direct << "/" << kRandomStates
            << ", the rest within the strong-convexity resolution\n";
}

TEST_CASE("structured solver matches a brute-force min-max reference, P = 1", "[structured]") {
  CheckAgainstBruteForce<1>(111);
}
TEST_CASE("structured solver matches a brute-force min-max reference, P = 2", "[structured]") {
  CheckAgainstBruteForce<2>(112);
}

TEST_CASE("structured solver detects the limit λ → ∞ and handles x = 0", "[structured]") {
  std::mt19937 rng(121);
  test::RandomInstance instance = test::MakeRandomInstance(rng);
  instance.weights.error_bound = 40;  // g ≫ 1: Û can undo any action
  const Prediction<2, double> prediction = test::MakeInstancePrediction<2>(instance);
  const SolverResult<2, double> result = SolveStructured(prediction, instance.x);
  CHECK(result.status == SolverStatus::kLambdaAtInfinity);
  CHECK(result.U.isZero(0));
  const StackedState<2, double> phi_x = prediction.Phi * instance.x;
  CHECK(result.cost == Approx(prediction.QwNormSquared(phi_x)).epsilon(1e-14));
  const SolverResult<2, double> zero = SolveStructured(prediction, StateVector<double>(StateVector<double>::Zero()));
  CHECK(zero.status == SolverStatus::kZeroState);
  CHECK(zero.U.isZero(0));
}

}  // namespace
}  // namespace almmpc
