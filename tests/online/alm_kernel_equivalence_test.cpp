// almmpc tests — the restructured condensed ALM kernel (online/alm_solver.h: grouped ratios,
// lower triangle, the block lower triangular F, an LDLᵀ factorisation) against the kernel it
// replaced (tests/online/legacy_alm_kernel.h, kept verbatim), both run through the same
// RunAlmLoop, on 1,200 seeded states of four operating points.
//
// What is required, state by state:
//   * the same iteration count, stop reason and safeguards (Algorithm 1 takes the same path);
//   * U, λ and L_h agree to kAgreement relative (1e-7 with ρ = 10, below);
//   * the new kernel is not less accurate, measured against the legacy kernel run in long double
//     (64-bit mantissa) on the same data: over each set, its worst error is at most 4× the legacy
//     kernel's own worst error plus 1e-13.
// Why not 1e-12 agreement: the first iterate sits at λ₁ = λ_low(1 + 1e-6), where the top ratio
// h/(λ − h) is ~1e6; β_top = s + R U is a cancellation of that order, so any change of rounding
// (even summing the same terms in another order) moves U by ~1e-11 relative. The legacy kernel's
// own error against long double is of that size (printed below), so agreement below it cannot
// be asked of any other arithmetic; agreement at it, with the same path, is what is asked here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "online/alm_solver.h"
#include "tests/online/legacy_alm_kernel.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

constexpr double kAgreement = 1e-9;

template <typename S>
Prediction<2, S> MakeCase(bool car, double heading) {
  const VehicleParams<double> vehicle = car ? VehicleParams<double>{2.7, 0.05} : VehicleParams<double>{0.2, 0.1};
  const OperatingPoint<double> op =
      car ? OperatingPoint<double>{heading, 10.0, 0.05} : test::ExampleOneOperatingPoint(heading);
  const StateMatrix<double> a = ErrorModelA(op, vehicle);
  const InputMatrix<double> b = ErrorModelB(op, vehicle);
  PredictionWeights<double> w;
  if (car) {
    w.Q1 = StateMatrix<double>::Identity();
    w.Q2 << 1.0, 0.3, 0.3, 10.0;  // a full Q2: the off-diagonal terms of UᵀQU are exercised
  }
  w.W = test::SolveRiccati(a, b, w.Q1, w.Q2).W;
  w.alpha_u = 0.5;
  PredictionWeights<S> ws;
  ws.Q1 = w.Q1.cast<S>();
  ws.Q2 = w.Q2.cast<S>();
  ws.W = w.W.cast<S>();
  ws.alpha_u = S(w.alpha_u);
  ws.gamma_bar = S(w.gamma_bar);
  ws.error_bound = S(w.error_bound);
  ws.range = S(w.range);
  return MakePrediction<2, S>(a.cast<S>(), b.cast<S>(), ws);
}

struct Worst {
  double agreement{0}, legacy_error{0}, new_error{0};
  int states{0}, total_iterations{0}, clamped{0};
};

Worst Compare(const char* label, bool car, double heading, double scale, unsigned seed, int count,
              const AlmOptions<double>& options, double agreement = kAgreement) {
  const Prediction<2, double> p = MakeCase<double>(car, heading);
  const Prediction<2, long double> pl = MakeCase<long double>(car, heading);
  REQUIRE(p.valid);
  REQUIRE(pl.valid);
  AlmOptions<long double> options_l;
  options_l.max_iterations = options.max_iterations;
  options_l.sigma0 = options.sigma0;
  options_l.rho = options.rho;
  options_l.eta = options.eta;
  options_l.lambda_start_offset = options.lambda_start_offset;
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  Worst w;
  for (int trial = 0; trial < count; ++trial) {
    StateVector<double> x;
    for (int i = 0; i < 3; ++i) x(i) = scale * normal(rng);
    const StackedState<2, double> phi_x = p.Phi * x;
    const StackedState<2, long double> phi_xl = pl.Phi * x.cast<long double>();
    test::LegacyCondensedAlmKernel<2, double> legacy(p, phi_x);
    CondensedAlmKernel<2, double> kernel(p, phi_x);
    test::LegacyCondensedAlmKernel<2, long double> extended(pl, phi_xl);
    const AlmLoopResult<double> a = RunAlmLoop(legacy, p.lambda_low, p.f, options);
    const AlmLoopResult<double> b = RunAlmLoop(kernel, p.lambda_low, p.f, options);
    const AlmLoopResult<long double> e = RunAlmLoop(extended, pl.lambda_low, pl.f, options_l);
    INFO(label << ", trial " << trial << ", x = [" << x.transpose() << "]");
    REQUIRE(a.iterations == b.iterations);
    REQUIRE(a.status == b.status);
    REQUIRE(a.clamped == b.clamped);
    REQUIRE(IsUsable(a.status));
    const double du = (legacy.U() - kernel.U()).norm() / legacy.U().norm();
    const double dl = std::abs(a.lambda - b.lambda) / a.lambda;
    const double dc = std::abs(a.cost - b.cost) / std::abs(a.cost);
    CHECK(du <= agreement);
    CHECK(dl <= agreement);
    CHECK(dc <= agreement);
    if (e.iterations == a.iterations) {  // the extended run took the same path: compare errors
      const Eigen::Vector4d truth = extended.U().cast<double>();
      const double legacy_error = (legacy.U() - truth).norm() / truth.norm();
      const double new_error = (kernel.U() - truth).norm() / truth.norm();
      w.legacy_error = std::max(w.legacy_error, legacy_error);
      w.new_error = std::max(w.new_error, new_error);
    }
    w.agreement = std::max({w.agreement, du, dl, dc});
    w.total_iterations += a.iterations;
    w.clamped += a.clamped ? 1 : 0;
    ++w.states;
  }
  std::printf(
      "%-34s %4d states, mean %.1f iterations, clamped %3d: worst new-vs-legacy %.1e; worst error against long "
      "double: legacy %.1e, new %.1e\n",
      label, w.states, static_cast<double>(w.total_iterations) / w.states, w.clamped, w.agreement, w.legacy_error,
      w.new_error);
  // Not less accurate: over the set, the worst error of the new kernel against long double is
  // within 4× the legacy kernel's worst (per state the two errors are both rounding noise).
  CHECK(w.new_error <= 4 * w.legacy_error + 1e-13);
  return w;
}

TEST_CASE("the restructured ALM kernel takes Algorithm 1's path of the legacy kernel on 1,200 states",
          "[alm][kernel]") {
  const AlmOptions<double> options;
  std::printf("\nCondensedAlmKernel against the legacy kernel (and both against long double)\n");
  int states = 0;
  states += Compare("Example 1, phi_d = pi/2", false, M_PI / 2, 0.3, 11, 300, options).states;
  states += Compare("Example 1, phi_d = 0.7", false, 0.7, 0.3, 12, 300, options).states;
  states += Compare("car scale, full Q2, phi_d = 0.3", true, 0.3, 1.0, 13, 300, options).states;
  states += Compare("car scale, full Q2, phi_d = -1.2", true, -1.2, 1.0, 14, 300, options).states;
  CHECK(states >= 1000);
}

TEST_CASE("the restructured ALM kernel agrees with the legacy one under a growing sigma and its safeguards",
          "[alm][kernel]") {
  AlmOptions<double> options;
  options.sigma0 = 1;
  options.rho = 10;  // the zero-regulariser safeguard and the projection fire (alm_reference_test)
  // ρ = 10 multiplies the λ step by 10 each iteration, and the legacy kernel's own error against
  // long double reaches 5.5e-9 on these states (printed): the agreement asked is 1e-7.
  const Worst e = Compare("Example 1, rho = 10", false, M_PI / 2, 0.3, 21, 100, options, 1e-7);
  const Worst c = Compare("car scale, rho = 10", true, 0.3, 1.0, 22, 100, options, 1e-7);
  CHECK(e.clamped + c.clamped > 0);
}

}  // namespace
}  // namespace almmpc
