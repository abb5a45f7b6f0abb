// The newton solver (online/newton_solver.h): the exact multiplier of SolveExact in a handful of
// evaluations. Checked against SolveExact (the scan), against an independent dense scan of L(λ)
// whose convexity certificate brackets the minimum from both sides, and its analytic curvature
// against differences of the slope.
#include "online/newton_solver.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "online/exact_solver.h"
#include "online/input_limits.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

/// A car-scale instance (l = 2.7 m, T = 0.05 s, v 2…20 m/s, Q1 = I, Q2 = diag(1, 10), W of a few
/// hundred) with random limits, or the paper-scale instances of MakeRandomInstance without limits.
struct Instance {
  Prediction<2, double> prediction;
  StateVector<double> x;
  InputConstraints<2, double> rows;
  bool limited{false};
};

Instance DrawInstance(std::mt19937& rng, std::mt19937_64& rng64, int trial) {
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> normal(0, 1);
  Instance out;
  test::RandomInstance r = test::MakeRandomInstance(rng);
  const int kind = trial % 3;
  if (kind != 0) {  // car scale
    const test::RandomLimits limits = test::DrawLimits(rng64);
    r.vehicle.wheelbase_m = 2.7;
    r.vehicle.sample_time_s = 0.05;
    r.op = {(2 * unit(rng) - 1) * M_PI, limits.speed_mps, limits.steer_rad};
    r.weights.Q1 = StateVector<double>(1, 1, 1).asDiagonal();
    r.weights.Q2 = Eigen::Vector2d(1, 10).asDiagonal();
    r.weights.W = test::RandomSpd(rng, 20.0, 800.0);
    r.weights.gamma_bar = 0.5 + 0.5 * unit(rng);
    r.weights.alpha_u = 0.02 + 0.96 * unit(rng);
    r.weights.error_bound = 1.0;
    for (int i = 0; i < 3; ++i) r.x(i) = std::pow(10.0, -3 + 3 * unit(rng)) * normal(rng);
    if (kind == 2) {
      out.rows = MakeInputConstraints<2, double>(limits.limits, limits.speed_mps, limits.steer_rad, 0.05,
                                                 limits.previous_steer_rad);
      out.limited = !out.rows.Empty();
    }
  }
  out.prediction = test::MakeInstancePrediction<2>(r);
  out.x = r.x;
  return out;
}

bool SameOutcome(SolverStatus a, SolverStatus b) { return a == b; }

/// The most evaluations a cold step takes before its answer, as docs/controller.md states it (the
/// options allow NewtonOptions::max_evaluations; steps past this bound are the hand-overs to the scan).
constexpr int kNewtonBound = 16;

/// min L over a dense log grid of offsets, evaluated by SolveExact's own Lagrangian (a different
/// formulation: the saddle-point Schur form, not the kernel's ratio form), and the number of sign
/// changes of dL/dλ along the grid (unimodality: at most one, from − to +).
struct DenseScan {
  double grid_min{std::numeric_limits<double>::infinity()};
  double grid_argmin{0};
  int sign_changes{0};
};
DenseScan ScanLagrangian(const Instance& in, const StateVector<double>& unit_x,
                         const InputConstraints<2, double>* rows) {
  const StackedState<2, double> phi_x = in.prediction.Phi * unit_x;
  const internal::ExactLagrangian<2, double> lagrangian(in.prediction, phi_x, rows);
  const double low = in.prediction.lambda_low;
  const double scale = low > 0 ? low : 1.0;
  DenseScan scan;
  double previous_slope = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i <= 600; ++i) {
    const double offset = scale * std::pow(10.0, -10 + 26.0 * i / 600);
    const LambdaPoint<double> p = lagrangian(offset, nullptr);
    if (!std::isfinite(p.value)) continue;
    if (p.value < scan.grid_min) scan.grid_min = p.value, scan.grid_argmin = offset;
    // A sign change that rounding cannot explain: both slopes clearly non-zero.
    const double noise = 1e-9 * std::abs(p.value) / offset;
    if (std::isfinite(previous_slope) && std::abs(p.slope) > noise && std::abs(previous_slope) > noise &&
        (p.slope > 0) != (previous_slope > 0))
      ++scan.sign_changes;
    if (std::abs(p.slope) > noise) previous_slope = p.slope;
  }
  const bool zero_feasible = rows == nullptr || rows->AdmitsZero();
  const double limit = zero_feasible ? in.prediction.gamma_bar * in.prediction.QwNormSquared(phi_x)
                                     : std::numeric_limits<double>::infinity();
  scan.grid_min = std::min(scan.grid_min, limit);
  return scan;
}

TEST_CASE("newton equals the exact scan and an independent dense scan on 12,000 random states, with and without limits",
          "[newton]") {
  std::mt19937 rng(20261216);
  std::mt19937_64 rng64(61216);
  constexpr int kStates = 12000;
  int compared = 0, limited = 0, limit_active = 0, interior = 0, at_infinity = 0, at_lower = 0;
  int max_cold = 0, worst_fallback = 0, scanned = 0, delegated = 0;
  double worst_u = 0, worst_cost = 0;
  for (int trial = 0; trial < kStates; ++trial) {
    const Instance in = DrawInstance(rng, rng64, trial);
    if (!in.prediction.valid) continue;
    const InputConstraints<2, double>* rows = in.limited ? &in.rows : nullptr;
    const SolverResult<2, double> exact = SolveExact(in.prediction, in.x, {}, rows);
    const SolverResult<2, double> newton = SolveNewton(in.prediction, in.x, {}, rows);
    INFO("trial " << trial << " exact " << SolverStatusName(exact.status) << " λ " << exact.lambda << " newton "
                  << SolverStatusName(newton.status) << " λ " << newton.lambda << " evaluations " << newton.iterations);
    REQUIRE(IsUsable(exact.status));
    REQUIRE(IsUsable(newton.status));
    ++compared;
    limited += in.limited;
    limit_active += newton.limits_active != 0;
    interior += newton.status == SolverStatus::kOk;
    at_infinity += newton.status == SolverStatus::kLambdaAtInfinity;
    at_lower += newton.status == SolverStatus::kLambdaAtLowerBound;
    // A step past kNewtonBound evaluations was handed to SolveExact: only allowed for a minimiser
    // below the kernel's precise range (offset < precise_offset_ratio · λ_low, the hard case).
    const double low = in.prediction.lambda_low;
    const bool near_pole = exact.lambda - low <= 2 * NewtonOptions<double>{}.precise_offset_ratio * low;
    if (newton.iterations > kNewtonBound) {
      ++delegated;
      worst_fallback += !near_pole;
    } else {
      max_cold = std::max(max_cold, newton.iterations);
    }
    CHECK(SameOutcome(newton.status, exact.status));
    const double u_scale = std::max(exact.U.norm(), 1e-12 * in.x.norm());
    const double u_gap = (newton.U - exact.U).norm() / u_scale;
    const double cost_gap = std::abs(newton.cost - exact.cost) / std::max(std::abs(exact.cost), 1e-300);
    worst_u = std::max(worst_u, u_gap);
    worst_cost = std::max(worst_cost, cost_gap);
    CHECK(u_gap <= 1e-9);
    CHECK(cost_gap <= 1e-9);
    if (trial % 12 == 0) {  // the dense scan costs 600 evaluations: every twelfth state
      internal::UnitProblem<2, double> unit;
      SolverResult<2, double> ignored;
      REQUIRE(internal::PrepareUnitProblem(in.prediction, in.x, true, rows, &unit, &ignored));
      const DenseScan scan = ScanLagrangian(in, unit.unit, unit.rows());
      const double s2 = unit.s * unit.s;
      const double rest = (1 - in.prediction.gamma_bar) * in.prediction.QwNormSquared(in.prediction.Phi * unit.unit);
      const double newton_l = newton.cost / s2 - rest;
      const double tol = 1e-9 * std::abs(scan.grid_min) + 1e-14;
      CHECK(newton_l <= scan.grid_min + tol);  // no grid point is better than newton's minimum
      CHECK(scan.sign_changes <= 1);           // L is unimodal: the bracket from the slope's sign is valid
      ++scanned;
    }
  }
  WARN("newton vs exact: " << compared << " states (" << limited << " with limits, " << limit_active
                           << " with a limit active at the answer): interior " << interior << ", at infinity "
                           << at_infinity << ", at the lower bound " << at_lower << "; worst U gap " << worst_u
                           << ", worst cost gap " << worst_cost << "; most evaluations (cold) " << max_cold
                           << ", handed to the scan near the pole " << delegated << ", elsewhere " << worst_fallback);
  CHECK(compared >= 10000);
  CHECK(scanned >= 800);
  CHECK(limit_active >= 500);  // the limits were active on many states, so the constrained path was tested
  CHECK(interior >= 1000);
  CHECK(at_infinity >= 100);
  CHECK(worst_fallback == 0);
  CHECK(max_cold <= kNewtonBound);
  CHECK(delegated <= compared / 20);
}

TEST_CASE("newton's analytic curvature equals central differences of the slope, with and without active limits",
          "[newton]") {
  std::mt19937 rng(7);
  std::mt19937_64 rng64(8);
  int checked = 0, constrained = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const Instance in = DrawInstance(rng, rng64, trial);
    if (!in.prediction.valid || !(in.prediction.f > 0)) continue;
    const InputConstraints<2, double>* rows = in.limited ? &in.rows : nullptr;
    const StackedState<2, double> phi_x = in.prediction.Phi * in.x;
    CondensedAlmKernel<2, double> kernel(in.prediction, phi_x, rows);
    const double f2 = in.prediction.f * in.prediction.f;
    const double t =
        in.prediction.lambda_low * std::pow(10.0, -2 + 4 * std::uniform_real_distribution<double>(0, 1)(rng));
    const double h = 1e-6 * t;
    const auto slope_at = [&](double offset, std::uint8_t* flags) {
      const internal::NewtonPoint<double> p = internal::EvaluateNewton(kernel, in.prediction.lambda_low, f2, offset);
      if (flags != nullptr) *flags = kernel.LimitsActive();
      return p.slope;
    };
    std::uint8_t flags_minus = 0, flags_plus = 0, flags = 0;
    const double minus = slope_at(t - h, &flags_minus), plus = slope_at(t + h, &flags_plus);
    slope_at(t, &flags);
    if (flags_minus != flags || flags_plus != flags) continue;  // the active set changes inside the difference
    double curvature = 0, u2_rate = 0;
    REQUIRE(kernel.Derivatives(f2, t, &curvature, &u2_rate));
    const double difference = (plus - minus) / (2 * h);
    INFO("trial " << trial << " analytic " << curvature << " difference " << difference);
    CHECK(std::abs(curvature - difference) <= 1e-4 * std::abs(curvature) + 1e-12);
    ++checked;
    constrained += flags != 0;
  }
  CHECK(checked >= 300);
  CHECK(constrained >= 50);
}

TEST_CASE("newton warm-started from the last λ* along a closed loop takes fewer evaluations and the same answer",
          "[newton]") {
  std::mt19937 rng(99);
  std::mt19937_64 rng64(100);
  int total_cold = 0, total_warm = 0, steps = 0, max_warm = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Instance in = DrawInstance(rng, rng64, 3 * trial + 2);  // car scale with limits
    if (!in.prediction.valid) continue;
    const InputConstraints<2, double>* rows = in.limited ? &in.rows : nullptr;
    NewtonWarmStart<double> warm;
    StateVector<double> x = in.x;
    for (int k = 0; k < 10; ++k) {  // a slowly moving state, as along a closed loop
      const SolverResult<2, double> cold = SolveNewton(in.prediction, x, {}, rows);
      const SolverResult<2, double> hot = SolveNewton(in.prediction, x, {}, rows, &warm);
      REQUIRE(IsUsable(hot.status));
      CHECK(hot.status == cold.status);
      CHECK((hot.U - cold.U).norm() <= 1e-9 * std::max(cold.U.norm(), 1e-12 * x.norm()));
      if (k > 0) {
        total_cold += cold.iterations;
        total_warm += hot.iterations;
        max_warm = std::max(max_warm, hot.iterations);
        ++steps;
      }
      x = 0.97 * x + 0.01 * StateVector<double>(std::sin(k), std::cos(k), 0.1) * x.norm();
    }
  }
  WARN("newton: " << steps << " warm steps, mean evaluations cold " << double(total_cold) / steps << ", warm "
                  << double(total_warm) / steps << ", most warm " << max_warm);
  CHECK(total_warm < total_cold);
}

TEST_CASE("newton: x = 0, f = 0, huge x and invalid options", "[newton]") {
  std::mt19937 rng(5);
  test::RandomInstance instance = test::MakeRandomInstance(rng);
  const Prediction<2, double> prediction = test::MakeInstancePrediction<2>(instance);
  CHECK(SolveNewton(prediction, StateVector<double>(StateVector<double>::Zero())).status == SolverStatus::kZeroState);
  const SolverResult<2, double> small = SolveNewton(prediction, instance.x);
  const SolverResult<2, double> huge = SolveNewton(prediction, StateVector<double>(instance.x * 1e150));
  REQUIRE(IsUsable(huge.status));
  CHECK((huge.U / 1e150 - small.U).norm() <= 1e-9 * std::max(small.U.norm(), 1e-12));
  NewtonOptions<double> bad;
  bad.max_evaluations = 1;
  CHECK(SolveNewton(prediction, instance.x, bad).status == SolverStatus::kInvalidProblem);
  instance.weights.error_bound = 0;  // f = 0: the nominal problem, λ* = ∞
  const Prediction<2, double> nominal = test::MakeInstancePrediction<2>(instance);
  CHECK(SolveNewton(nominal, instance.x).status == SolverStatus::kLambdaAtInfinity);
}

}  // namespace
}  // namespace almmpc
