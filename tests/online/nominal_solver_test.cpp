#include "online/nominal_solver.h"

#include <catch2/catch.hpp>

#include "tests/online/test_support.h"

namespace almmpc {
namespace {

// Central differences with step 1e-6 on an O(1) quadratic: truncation is exact for a quadratic,
// rounding ~1e-16/1e-6 = 1e-10.
constexpr double kGradientTolerance = 1e-8;

TEST_CASE("nominal solution zeroes the gradient of E{J} with Y = 0", "[nominal]") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 30; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    const Prediction<2, double> p = test::MakeInstancePrediction<2>(instance);
    const SolverResult<2, double> result = SolveNominal(p, instance.x);
    REQUIRE(result.status == SolverStatus::kOk);
    const StackedState<2, double> phi_x = p.Phi * instance.x;
    auto cost = [&](const StackedInput<2, double>& u) {
      const StackedState<2, double> b = phi_x + p.F * u;
      return p.gamma_bar * p.QwNormSquared(b) + (1 - p.gamma_bar) * p.QwNormSquared(phi_x) + u.dot(p.Q * u);
    };
    CHECK(result.cost == Approx(cost(result.U)).epsilon(1e-14));
    const double h = 1e-6;
    for (int i = 0; i < 4; ++i) {
      StackedInput<2, double> plus = result.U, minus = result.U;
      plus(i) += h;
      minus(i) -= h;
      CHECK(std::abs((cost(plus) - cost(minus)) / (2 * h)) <= kGradientTolerance * (1 + result.cost));
    }
    CHECK(result.u == result.U.head<2>());
  }
}

}  // namespace
}  // namespace almmpc
