// The offset-free slip observer (online/observer.h): exact on its own model, offset-free in the
// controller's closed loop, held through dropouts and estimated steps, bounded, refused when invalid.
// With an actuator model its innovation is measured on two measured samples through the commands
// that acted (SlipInnovation). Its effect on the dynamic plant is in tests/offline/tracking_test.cpp.
#include "online/observer.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "online/actuator.h"
#include "online/controller.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

constexpr double kSteerDisturbance = 0.02;     // d_δ, rad: the steering the car needs beyond the model's
constexpr double kHeadingDisturbance = 0.015;  // d_φ, rad: the body's angle to the rear axle's course

// The car-scale turn of test_support.h, its error model (4) and the two constant disturbances of
// online/observer.h.
struct DisturbedTurn : test::CarTurnProblem {
  StateMatrix<double> a;
  InputMatrix<double> b;

  DisturbedTurn() {
    config.observer.enabled = true;
    config.observer.time_constant_s = 0.2;
    a = ErrorModelA(ref.Operating(), config.vehicle);
    b = ErrorModelB(ref.Operating(), config.vehicle);
  }

  // One sample of the disturbed model: z is the course error, `w` the applied input about
  // (v_d, δ_d).
  StateVector<double> Next(const StateVector<double>& z, const InputVector<double>& w) const {
    return a * z + b * (w + InputVector<double>(0, kSteerDisturbance));
  }
  static StateVector<double> Measure(const StateVector<double>& z) {
    return z + StateVector<double>(0, 0, kHeadingDisturbance);
  }
};

double Beta(const DisturbedTurn& turn) {
  return 1 - std::exp(-turn.config.vehicle.sample_time_s / turn.config.observer.time_constant_s);
}

}  // namespace

TEST_CASE("slip observer: on its own model each update closes the fraction beta of the estimate's error",
          "[observer]") {
  DisturbedTurn turn;
  const double beta = Beta(turn);
  // Random inputs wander far: the model is linear here, so the linear region is the whole space.
  turn.config.observer.max_error_m = 1e6;
  turn.config.observer.max_heading_error_rad = 1e6;
  DisturbanceObserver<double> observer;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> draw(-0.05, 0.05);
  StateVector<double> z(0.1, -0.2, 0.03);
  const double centre = turn.ref.steer_rad;  // what the vehicle applies at u = 0 before any estimate
  for (int k = 0; k < 120; ++k) {
    // The controller's view: ẑ = x − e₃ d̂_φ, and the input u about the centre δ_d − d̂_δ.
    const StateVector<double> x = DisturbedTurn::Measure(z);
    StateVector<double> z_hat = x;
    z_hat(2) -= observer.heading_rad();
    const double steer_before = observer.steer_rad(), heading_before = observer.heading_rad();
    const int updates_before = observer.updates();
    if (k > 0) {
      observer.Correct(turn.config.observer, turn.config.vehicle, z_hat, std::numeric_limits<double>::quiet_NaN());
      REQUIRE(observer.updates() == updates_before + 1);
      CHECK(kSteerDisturbance - observer.steer_rad() ==
            Approx((1 - beta) * (kSteerDisturbance - steer_before)).margin(1e-8));
      CHECK(kHeadingDisturbance - observer.heading_rad() ==
            Approx((1 - beta) * (kHeadingDisturbance - heading_before)).margin(1e-8));
      z_hat(2) = x(2) - observer.heading_rad();
    }
    const InputVector<double> u(draw(rng), draw(rng));  // any input: the estimator does not need a controller
    observer.Remember(z_hat, u, turn.ref.Operating(), centre - observer.steer_rad());
    z = turn.Next(z, u - InputVector<double>(0, observer.steer_rad()));
  }
  CHECK(observer.steer_rad() == Approx(kSteerDisturbance).margin(1e-7));
  CHECK(observer.heading_rad() == Approx(kHeadingDisturbance).margin(1e-7));
}

TEST_CASE("slip observer: the controller tracks the disturbed model without offset, the kinematic one does not",
          "[observer][controller]") {
  DisturbedTurn turn;
  test::StubSchedule schedule(turn.entry);
  for (SolverKind kind : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kNewton}) {
    INFO(SolverName(kind));
    for (bool observing : {true, false}) {
      INFO("observer " << observing);
      ControllerConfig<double> config = turn.config;
      config.solver = kind;
      config.observer.enabled = observing;
      Controller<2, double> controller(config, schedule);
      StateVector<double> z(0, 0.5, 0);
      double previous = turn.ref.steer_rad;
      for (int k = 0; k < 600; ++k) {
        const StepResult<2, double> step = controller.Step(turn.ref, DisturbedTurn::Measure(z), true, previous);
        REQUIRE(AppliedSolverInput(step.status));
        const InputVector<double> w = step.u_quantized + InputVector<double>(0, step.steer_feedforward_rad);
        previous = turn.ref.steer_rad + w(1);
        z = turn.Next(z, w);
      }
      const double position = std::hypot(z(0), z(1));
      if (observing) {
        CHECK(position < 1e-5);  // from 0.5 m; the closed loop settles at q2 = (1, 10) within ~30 s
        CHECK(controller.observer().steer_rad() == Approx(kSteerDisturbance).margin(1e-6));
        CHECK(controller.observer().heading_rad() == Approx(kHeadingDisturbance).margin(1e-6));
      } else {
        CHECK(position > 1e-2);  // the kinematic model's equilibrium is not the car's
        CHECK(controller.observer().updates() == 0);
      }
    }
  }
}

TEST_CASE("slip observer: dropouts and estimated steps hold the estimate and break the innovation",
          "[observer][controller]") {
  DisturbedTurn turn;
  test::StubSchedule schedule(turn.entry);
  Controller<2, double> controller(turn.config, schedule);
  StateVector<double> z(0, 0.1, 0);  // inside the linear region
  double previous = turn.ref.steer_rad;
  auto step = [&](bool ok, bool measured) {
    const StepResult<2, double> r = controller.Step(turn.ref, DisturbedTurn::Measure(z), ok, previous, measured);
    const InputVector<double> w = r.u_quantized + InputVector<double>(0, r.steer_feedforward_rad);
    previous = turn.ref.steer_rad + w(1);
    z = turn.Next(z, w);
    return r;
  };
  for (int k = 0; k < 5; ++k) step(true, true);
  REQUIRE(controller.observer().updates() == 4);  // the first step has nothing to compare with
  const double held_steer = controller.observer().steer_rad(), held_heading = controller.observer().heading_rad();
  const StepResult<2, double> dropped = step(false, true);
  CHECK(dropped.status == StepStatus::kMeasurementDropout);
  CHECK(dropped.observer_steer_rad == held_steer);
  CHECK(dropped.steer_feedforward_rad == -held_steer);  // the dropout's vehicle applies the centre
  CHECK(dropped.heading_offset_rad == held_heading);
  const StepResult<2, double> estimated = step(true, false);  // a dropout rule's estimate: not a measurement
  CHECK(AppliedSolverInput(estimated.status));
  CHECK(controller.observer().updates() == 4);
  step(true, true);  // measured, but the step before was not: nothing to compare with yet
  CHECK(controller.observer().updates() == 4);
  CHECK(controller.observer().steer_rad() == held_steer);
  step(true, true);
  CHECK(controller.observer().updates() == 5);
  controller.ResetObserver();
  CHECK(controller.observer().updates() == 0);
  CHECK(controller.observer().steer_rad() == 0);
  // A plan that meets a steering limit (here the rate limit, on every step) is a saturated
  // manoeuvre: it is never compared.
  ControllerConfig<double> limited = turn.config;
  limited.limits.steer_rate_max_radps = 1e-3;
  Controller<2, double> saturated(limited, schedule);
  z = StateVector<double>(0, 0.2, 0);
  previous = turn.ref.steer_rad;
  for (int k = 0; k < 20; ++k) {
    const StepResult<2, double> r = saturated.Step(turn.ref, DisturbedTurn::Measure(z), true, previous);
    REQUIRE((r.limits_active & kLimitSteerRate) != 0);
    const InputVector<double> w = r.u_quantized + InputVector<double>(0, r.steer_feedforward_rad);
    previous = turn.ref.steer_rad + w(1);
    z = turn.Next(z, w);
  }
  CHECK(saturated.observer().updates() == 0);
}

TEST_CASE("slip observer: the estimate stays within its bound and finite, and is held at low speed", "[observer]") {
  DisturbedTurn turn;
  ObserverSettings<double> settings = turn.config.observer;
  settings.max_offset_rad = 0.01;  // below both disturbances
  settings.max_error_m = settings.max_heading_error_rad = 1e6;
  DisturbanceObserver<double> observer;
  StateVector<double> z(0, 0, 0);
  for (int k = 0; k < 200; ++k) {
    StateVector<double> z_hat = DisturbedTurn::Measure(z);
    z_hat(2) -= observer.heading_rad();
    observer.Correct(settings, turn.config.vehicle, z_hat, std::numeric_limits<double>::quiet_NaN());
    CHECK(std::abs(observer.steer_rad()) <= settings.max_offset_rad);
    CHECK(std::abs(observer.heading_rad()) <= settings.max_offset_rad);
    observer.Remember(z_hat, InputVector<double>::Zero(), turn.ref.Operating(), turn.ref.steer_rad);
    z = turn.Next(z, InputVector<double>(0, -observer.steer_rad()));
  }
  CHECK(observer.steer_rad() == settings.max_offset_rad);
  // Non-finite numbers change nothing.
  const int updates = observer.updates();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  observer.Correct(settings, turn.config.vehicle, StateVector<double>(nan, 0, 0), nan);
  CHECK(observer.updates() == updates);
  observer.Remember(StateVector<double>(0, std::numeric_limits<double>::infinity(), 0), InputVector<double>::Zero(),
                    turn.ref.Operating(), turn.ref.steer_rad);
  observer.Correct(settings, turn.config.vehicle, StateVector<double>::Zero(), nan);
  CHECK(observer.updates() == updates);
  // Below kMinSpeedMps G loses its rank: the estimate is held.
  OperatingPoint<double> slow = turn.ref.Operating();
  slow.speed_mps = 0.5 * DisturbanceObserver<double>::kMinSpeedMps;
  observer.Remember(StateVector<double>::Zero(), InputVector<double>::Zero(), slow, turn.ref.steer_rad);
  observer.Correct(settings, turn.config.vehicle, StateVector<double>(0.1, 0.1, 0.1), nan);
  CHECK(observer.updates() == updates);
  // Outside the linear region (either end of the step) the estimate is held too.
  ObserverSettings<double> narrow = settings;
  narrow.max_error_m = 0.5;
  narrow.max_heading_error_rad = 0.2;
  observer.Remember(StateVector<double>(0, 0.6, 0), InputVector<double>::Zero(), turn.ref.Operating(),
                    turn.ref.steer_rad);
  observer.Correct(narrow, turn.config.vehicle, StateVector<double>(0, 0.1, 0), nan);
  CHECK(observer.updates() == updates);
  observer.Remember(StateVector<double>(0, 0.1, 0), InputVector<double>::Zero(), turn.ref.Operating(),
                    turn.ref.steer_rad);
  observer.Correct(narrow, turn.config.vehicle, StateVector<double>(0, 0.1, 0.25), nan);
  CHECK(observer.updates() == updates);
  observer.Remember(StateVector<double>(0, 0.1, 0), InputVector<double>::Zero(), turn.ref.Operating(),
                    turn.ref.steer_rad);
  observer.Correct(narrow, turn.config.vehicle, StateVector<double>(0, 0.1, 0.05), nan);
  CHECK(observer.updates() == updates + 1);
}

TEST_CASE("slip observer: invalid settings make the configuration invalid", "[observer][controller]") {
  DisturbedTurn turn;
  test::StubSchedule schedule(turn.entry);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (double tau : {0.0, -1.0, nan, inf, 61.0}) {
    INFO("tau " << tau);
    ControllerConfig<double> config = turn.config;
    config.observer.time_constant_s = tau;
    CHECK_FALSE(config.IsValid());
  }
  ControllerConfig<double> slow = turn.config;
  slow.observer.time_constant_s = 61;
  Controller<2, double> refused(slow, schedule);
  const StepResult<2, double> step = refused.Step(turn.ref, StateVector<double>(0, 0.1, 0), true);
  CHECK(step.status == StepStatus::kInvalidConfig);
  CHECK(step.observer_steer_rad == 0);
  CHECK(refused.observer().updates() == 0);
  for (double bound : {0.0, nan, 2.0}) {
    ControllerConfig<double> config = turn.config;
    config.observer.max_offset_rad = bound;
    CHECK_FALSE(config.IsValid());
  }
  for (double region : {0.0, -1.0, nan, inf}) {
    ControllerConfig<double> config = turn.config;
    config.observer.max_error_m = region;
    CHECK_FALSE(config.IsValid());
    config = turn.config;
    config.observer.max_heading_error_rad = region;
    CHECK_FALSE(config.IsValid());
  }
  ControllerConfig<double> off = turn.config;
  off.observer.enabled = false;
  off.observer.time_constant_s = -1;  // ignored when disabled
  CHECK(off.IsValid());
}

}  // namespace almmpc

namespace almmpc {
namespace {

// A car with an input delay and a steering lag whose error is the kinematic bicycle's plus the
// observer's two constant disturbances: its wheel angle follows the steering command sent
// `delay_samples` earlier with the lag τ, its course turns with the wheel angle plus d_δ, and its
// body points d_φ from the course. Integrated finely (RK4, 20 substeps), independently of the
// predictor's own integration.
struct DelayedDisturbedCar {
  static constexpr double kWheelbase = 2.7, kSpeed = 10, kT = 0.05, kTau = 0.2;
  static constexpr int kDelaySamples = 2;  // d = 0.1 s
  double d_steer, d_heading;
  double x = 0, y = 0.05, course = 0, wheel = 0;
  std::vector<double> sent = std::vector<double>(kDelaySamples, 0.0);  // the commands in flight

  // One sample T with the steering command `command` sent now.
  void Advance(double command) {
    sent.push_back(command);
    const double acting = sent.front();
    sent.erase(sent.begin());
    const int n = 20;
    const double h = kT / n;
    auto wheel_at = [&](double w0, double s) { return acting + (w0 - acting) * std::exp(-s / kTau); };
    auto rate = [&](double w) { return kSpeed * std::tan(w + d_steer) / kWheelbase; };
    for (int i = 0; i < n; ++i) {
      const double w0 = wheel, wm = wheel_at(w0, h / 2), w1 = wheel_at(w0, h);
      const double c0 = course, r1 = rate(w0), r2 = rate(wm), r4 = rate(w1);
      const double c2 = c0 + h / 2 * r1, c3 = c0 + h / 2 * r2, c4 = c0 + h * r2;
      x += h / 6 * kSpeed * (std::cos(c0) + 2 * std::cos(c2) + 2 * std::cos(c3) + std::cos(c4));
      y += h / 6 * kSpeed * (std::sin(c0) + 2 * std::sin(c2) + 2 * std::sin(c3) + std::sin(c4));
      course += h / 6 * (r1 + 4 * r2 + r4);
      wheel = w1;
    }
  }
  // The measured error against the straight reference y = 0 at t (heading 0, speed kSpeed).
  StateVector<double> Error(const ReferenceSample<double>& ref) const {
    return StateVector<double>(x - ref.x_m, y - ref.y_m, course + d_heading - ref.heading_rad);
  }
};

ReferenceSample<double> StraightAt(double t) {
  ReferenceSample<double> r;
  r.time_s = t;
  r.x_m = DelayedDisturbedCar::kSpeed * t;
  r.speed_mps = DelayedDisturbedCar::kSpeed;
  return r;
}

// The innovations over `samples` samples of a sine steering, with the estimate (steer, heading)
// the controller would use: the predictor is given the kinematic-equivalent command (the command
// plus d̂_δ) and the heading less d̂_φ. Returns the largest |r − G (d − d̂)| over the largest |G (d − d̂)|.
double WorstInnovationError(double d_steer, double d_heading, double estimate_steer, double estimate_heading,
                            int samples, int* compared) {
  DelayedDisturbedCar car{d_steer, d_heading};
  VehicleParams<double> vehicle{DelayedDisturbedCar::kWheelbase, DelayedDisturbedCar::kT,
                                Discretization::kZeroOrderHold};
  ActuatorModel<double> model{DelayedDisturbedCar::kDelaySamples * DelayedDisturbedCar::kT, DelayedDisturbedCar::kTau};
  ActuatorPredictor<double> predictor(model, vehicle);
  REQUIRE(predictor.valid());
  predictor.Reset(DelayedDisturbedCar::kSpeed, estimate_steer);
  SlipInnovation<double> innovation;
  double worst_miss = 0, largest = 0;
  *compared = 0;
  for (int k = 0; k < samples; ++k) {
    const ReferenceSample<double> now = StraightAt(k * DelayedDisturbedCar::kT);
    const StateVector<double> error = car.Error(now);
    SlipInnovationSample<double> sample;
    if (innovation.Compare(predictor, now, error, estimate_heading, &sample)) {
      ++*compared;
      const StateMatrix<double> a = ErrorModelA(sample.op, vehicle);
      const InputMatrix<double> b = ErrorModelB(sample.op, vehicle);
      Eigen::Matrix<double, 3, 2> g;
      g.col(0) = b.col(1);
      g.col(1) = -a.col(2);
      g(2, 1) += 1;
      const StateVector<double> expected = g * Eigen::Vector2d(d_steer - estimate_steer, d_heading - estimate_heading);
      worst_miss = std::max(worst_miss, (sample.residual - expected).norm());
      largest = std::max(largest, expected.norm());
    }
    innovation.Measure(now, error, estimate_heading);
    const double command = 0.002 * std::sin(0.7 * k * DelayedDisturbedCar::kT);
    car.Advance(command);
    predictor.Commit(DelayedDisturbedCar::kSpeed, command + estimate_steer);
  }
  return largest > 0 ? worst_miss / largest : worst_miss;
}

}  // namespace

TEST_CASE(
    "slip observer with an actuator model: the innovation measured through the delay and the lag is G (d - d^) to "
    "first order, and zero at d^ = d",
    "[observer][actuator]") {
  int compared = 0;
  // Without an estimate: the residual of each sample is the two disturbances' one-sample effect.
  // Over 2 s the car's course stays within about 0.02 rad of the reference's, where G is taken.
  const double relative = WorstInnovationError(0.002, 0.01, 0, 0, 40, &compared);
  CHECK(compared == 39);
  CHECK(relative < 0.05);
  // Half the estimate: half the effect.
  CHECK(WorstInnovationError(0.002, 0.01, 0.001, 0.005, 40, &compared) < 0.05);
  // At the true disturbances the predictor carries the car exactly: the residual is the two
  // integrations' difference only (absolute, m and rad).
  CHECK(WorstInnovationError(0.002, 0.01, 0.002, 0.01, 40, &compared) < 1e-6);
}

TEST_CASE("slip observer with an actuator model: no innovation across a lost sample, and the controller's update",
          "[observer][actuator]") {
  VehicleParams<double> vehicle{2.7, 0.05, Discretization::kZeroOrderHold};
  ActuatorPredictor<double> predictor(ActuatorModel<double>{0.1, 0.2}, vehicle);
  predictor.Reset(10, 0);
  SlipInnovation<double> innovation;
  SlipInnovationSample<double> sample;
  const StateVector<double> error(0, 0.05, 0.01);
  CHECK_FALSE(innovation.Compare(predictor, StraightAt(0), error, 0, &sample));  // nothing measured yet
  innovation.Measure(StraightAt(0), error, 0);
  predictor.Commit(10, 0);
  CHECK(innovation.Compare(predictor, StraightAt(0.05), error, 0, &sample));
  innovation.Forget();
  CHECK_FALSE(innovation.Compare(predictor, StraightAt(0.05), error, 0, &sample));
  // A non-finite measurement starts nothing.
  innovation.Measure(StraightAt(0.05), StateVector<double>(std::nan(""), 0, 0), 0);
  CHECK_FALSE(innovation.Compare(predictor, StraightAt(0.1), error, 0, &sample));

  // The controller's update: the fraction beta of the least-squares step, within the bound; none
  // without the observer.
  test::CarTurnProblem turn;
  turn.config.observer.enabled = true;
  turn.config.observer.time_constant_s = 0.2;
  test::StubSchedule schedule(turn.entry);
  Controller<2, double> controller(turn.config, schedule);
  REQUIRE(controller.config_valid());
  SlipInnovationSample<double> r;
  r.op = turn.ref.Operating();
  const StateMatrix<double> a = ErrorModelA(r.op, turn.config.vehicle);
  const InputMatrix<double> b = ErrorModelB(r.op, turn.config.vehicle);
  r.residual = b.col(1) * 0.01 + (StateVector<double>(0, 0, 1) - a.col(2)) * 0.02;  // G (0.01, 0.02)
  controller.CorrectObserver(r);
  const double beta = 1 - std::exp(-turn.config.vehicle.sample_time_s / 0.2);
  CHECK(controller.observer().steer_rad() == Approx(beta * 0.01).margin(1e-9));
  CHECK(controller.observer().heading_rad() == Approx(beta * 0.02).margin(1e-9));
  CHECK(controller.observer().updates() == 1);
  // Outside the linear region nothing moves.
  r.after = StateVector<double>(0, 1.0, 0);
  controller.CorrectObserver(r);
  CHECK(controller.observer().updates() == 1);
  turn.config.observer.enabled = false;
  Controller<2, double> plain(turn.config, schedule);
  r.after.setZero();
  plain.CorrectObserver(r);
  CHECK(plain.observer().updates() == 0);
}

}  // namespace almmpc
