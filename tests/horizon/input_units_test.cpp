// almmpc tests — input units (ControllerConfig::input_units, the scenario's quantizer.input_units):
// u = D u′, the solvers see B D and D Q2 D and the limits' rows on U′, the quantiser (15) acts on
// u′. Properties, not stored numbers:
//  - the reparametrisation is exact: where the quantiser plays no part (the nominal solver), the
//    input u does not depend on D, with the limits active, with and without preview;
//  - HorizonController maps U′ back as Controller<P> does (the same u and U at the same p);
//  - the quantiser's bound (16) holds in the metric of u′, and a steering correction that one μ
//    rounds to zero in the paper's units reaches the wheels in units of the weights.
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "../online/test_support.h"
#include "horizon/horizon_controller.h"
#include "online/controller.h"
#include "online/quantizer.h"
#include "online/reference.h"

namespace almmpc {
namespace {

// A car-scale circle (l = 2.7 m, T = 0.05 s, r = 25 m at 10 m/s) with the car configs' weights and
// limits tight enough to be met from the error below.
struct CarCircle {
  ControllerConfig<double> config;
  Reference<double> circle;
  ScheduleEntry<double> entry;  // an SPD W and α_u (the solvers read only these)

  CarCircle() {
    config.vehicle = {2.7, 0.05};
    config.q1_diag = StateVector<double>(1, 1, 1);
    config.q2_diag = InputVector<double>(1, 10);
    config.limits.steer_max_rad = 0.5;
    config.limits.steer_rate_max_radps = 0.4;
    config.limits.speed_min_mps = 0.0;
    config.limits.speed_max_mps = 10.3;
    circle.radius_m = 25;
    circle.speed_mps = 10;
    entry.W = StateVector<double>(40, 40, 60).asDiagonal();
    entry.W(0, 2) = entry.W(2, 0) = 5;
    entry.K.setZero();
    entry.alpha_u = 0.5;
  }
  ReferenceSample<double> At(double t) const { return circle.Sample(t, config.vehicle.wheelbase_m); }
  // The preview of 5 samples after t.
  std::array<ReferenceSample<double>, 5> Ahead(double t) const {
    std::array<ReferenceSample<double>, 5> ahead{};
    for (int i = 0; i < 5; ++i) ahead[i] = At(t + (i + 1) * config.vehicle.sample_time_s);
    return ahead;
  }
};

const std::vector<InputVector<double>>& Units() {
  static const std::vector<InputVector<double>> units{{1.0, 0.316}, {3.0, 0.5}, {0.2, 2.0}};
  return units;
}

bool Near(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tolerance) {
  return (a - b).norm() <= tolerance * (1.0 + b.norm());
}

TEST_CASE("input units: the nominal solver's input does not depend on D, limits active, with and without preview",
          "[units][controller]") {
  CarCircle car;
  car.config.solver = SolverKind::kNominal;
  REQUIRE(car.config.IsValid());
  test::StubSchedule schedule(car.entry);
  const ReferenceSample<double> ref = car.At(3.0);
  const std::array<ReferenceSample<double>, 5> ahead = car.Ahead(3.0);
  const double previous_steer = ref.steer_rad + 0.01;
  int active = 0;
  for (const StateVector<double>& x : {StateVector<double>(0.3, -1.2, 0.1), StateVector<double>(-0.6, 0.4, -0.05),
                                       StateVector<double>(0.02, 0.05, 0)}) {
    Controller<2, double> paper2(car.config, schedule);
    Controller<5, double> paper5(car.config, schedule);
    const StepResult<2, double> e2 = paper2.Step(ref, x, true, previous_steer);
    const StepResult<5, double> e5 = paper5.Step(ref, x, true, previous_steer, true, ahead.data());
    REQUIRE(e2.status == StepStatus::kOk);
    REQUIRE(e5.status == StepStatus::kOk);
    active += e2.limits_active != kLimitNone;
    active += e5.limits_active != kLimitNone;
    for (const InputVector<double>& d : Units()) {
      INFO("x = " << x.transpose() << ", D = diag(" << d.transpose() << ")");
      ControllerConfig<double> scaled = car.config;
      scaled.input_units = d;
      REQUIRE(scaled.IsValid());
      Controller<2, double> units2(scaled, schedule);
      Controller<5, double> units5(scaled, schedule);
      const StepResult<2, double> r2 = units2.Step(ref, x, true, previous_steer);
      const StepResult<5, double> r5 = units5.Step(ref, x, true, previous_steer, true, ahead.data());
      REQUIRE(r2.status == StepStatus::kOk);
      REQUIRE(r5.status == StepStatus::kOk);
      CHECK(Near(r2.U, e2.U, 1e-8));
      CHECK(Near(r5.U, e5.U, 1e-8));
      CHECK(Near(r2.u, e2.u, 1e-8));
      // Which rows count as met with equality is decided to rounding, and the solutions here sit on
      // vertices where a rate row and a bound meet: whether any row is active is the property.
      CHECK((r2.limits_active != kLimitNone) == (e2.limits_active != kLimitNone));
      CHECK((r5.limits_active != kLimitNone) == (e5.limits_active != kLimitNone));
      CHECK(r2.solver.cost == Approx(e2.solver.cost).epsilon(1e-8));  // uᵀQ2u = u′ᵀ(D Q2 D)u′
    }
  }
  CHECK(active >= 2);  // the rows' scaling is exercised, not only the unconstrained solve
}

TEST_CASE("input units: HorizonController maps U' back to U as Controller<P> does", "[units][horizon]") {
  CarCircle car;
  car.config.solver = SolverKind::kNewton;
  car.config.input_units = InputVector<double>(1.0, 0.316);
  REQUIRE(car.config.IsValid());
  test::StubSchedule schedule(car.entry);
  const ReferenceSample<double> ref = car.At(2.0);
  const std::array<ReferenceSample<double>, 5> ahead = car.Ahead(2.0);
  const StateVector<double> x(0.3, -1.2, 0.1);
  const double previous_steer = ref.steer_rad;
  Controller<5, double> fixed(car.config, schedule);
  const StepResult<5, double> expected = fixed.Step(ref, x, true, previous_steer, true, ahead.data());
  REQUIRE(expected.status == StepStatus::kOk);
  REQUIRE(expected.limits_active != kLimitNone);
  for (HorizonPath path : {HorizonPath::kDense, HorizonPath::kSparse, HorizonPath::kRiccati}) {
    INFO("path " << static_cast<int>(path));
    HorizonController horizon(car.config, schedule, 5, path);
    REQUIRE(horizon.ok());
    const HorizonStepResult r = horizon.Step(ref, x, true, previous_steer, ahead.data());
    REQUIRE(r.status == StepStatus::kOk);
    CHECK(Near(r.u, expected.u, 1e-6));
    CHECK(Near(horizon.Sequence(), expected.U, 1e-6));
    CHECK(r.limits_active == expected.limits_active);
    CHECK(Near(r.u_quantized, expected.u_quantized, 1e-6));
  }
}

TEST_CASE("input units: the quantiser's bound holds in u', and the join's steering reaches the wheels",
          "[units][quantizer]") {
  const double alpha_u = 0.77, error_bound = 1.0, range = 10.0;
  const InputVector<double> d(1.0, 0.316);
  ControllerConfig<double> config;
  config.input_units = d;
  config.quantizer_error_bound = error_bound;
  config.quantizer_range = range;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    StepResult<2, double> r;
    r.entry.alpha_u = alpha_u;
    r.u = InputVector<double>(unit(rng), 0.1 * unit(rng));
    internal::QuantizeStep(config, &r);
    const InputVector<double> u_prime = r.u.cwiseQuotient(d);
    const double mu = u_prime.norm() / (std::sqrt(alpha_u) * range);
    CHECK(r.mu == Approx(mu).epsilon(1e-12));
    // (16) in u′: ‖D⁻¹(q − u)‖ ≤ Δ_u μ.
    CHECK((r.u_quantized - r.u).cwiseQuotient(d).norm() <= error_bound * mu * (1 + 1e-12));
  }
  // car-loop's first step (docs/benchmark.md): u = (−0.60 m/s, −0.035 rad). In the paper's units
  // its steering is sent as zero; in units of the weights, D = diag(1, √(q_v/q_δ)), it is sent.
  StepResult<2, double> paper, units;
  paper.entry.alpha_u = units.entry.alpha_u = alpha_u;
  paper.u = units.u = InputVector<double>(-0.60, -0.035);
  ControllerConfig<double> paper_config = config;
  paper_config.input_units = InputVector<double>(1.0, 1.0);
  internal::QuantizeStep(paper_config, &paper);
  internal::QuantizeStep(config, &units);
  CHECK(paper.u_quantized(1) == 0.0);
  CHECK(units.u_quantized(1) < 0.0);
  // Out of the scenario's range [1e-6, 1e6], or not finite: an invalid configuration.
  for (double bad : {0.0, -1.0, 1e-7, 2e6, std::nan(""), HUGE_VAL}) {
    ControllerConfig<double> c;
    c.input_units(1) = bad;
    CHECK_FALSE(c.IsValid());
  }
}

}  // namespace
}  // namespace almmpc
