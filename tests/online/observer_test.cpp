// The offset-free slip observer (online/observer.h): exact on its own model, offset-free in the
// controller's closed loop, held through dropouts and estimated steps, bounded, refused when invalid.
// Its effect on the dynamic plant is in tests/offline/tracking_test.cpp.
#include "online/observer.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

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

TEST_CASE("slip observer, lateral-acceleration model: it learns theta at one a_y and predicts d at another",
          "[observer]") {
  // d = θ a_y: the steady-state slip of linear tyres grows with the lateral acceleration. The
  // synthetic model keeps the turn's A and B and draws the disturbance from θ and the a_y given.
  DisturbedTurn turn;
  turn.config.observer.lateral_accel = true;
  turn.config.observer.max_error_m = 1e6;
  turn.config.observer.max_heading_error_rad = 1e6;
  const double beta = Beta(turn), soft = DisturbanceObserver<double>::kAccelSoftening;
  const double theta_steer = 0.004, theta_heading = 0.003;  // rad per m/s²
  DisturbanceObserver<double> observer, constant;
  ObserverSettings<double> constant_settings = turn.config.observer;
  constant_settings.lateral_accel = false;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> draw(-0.05, 0.05);
  StateVector<double> z(0.1, -0.2, 0.03);
  const double accel = 2.0;  // m/s²
  for (int k = 0; k < 400; ++k) {
    for (DisturbanceObserver<double>* o : {&observer, &constant}) {
      const ObserverSettings<double>& settings = o == &observer ? turn.config.observer : constant_settings;
      o->At(settings, accel);
    }
    const StateVector<double> x = z + StateVector<double>(0, 0, theta_heading * accel);
    const double steer_before = observer.steer_rad(), heading_before = observer.heading_rad();
    for (DisturbanceObserver<double>* o : {&observer, &constant}) {
      const ObserverSettings<double>& settings = o == &observer ? turn.config.observer : constant_settings;
      StateVector<double> z_hat = x;
      z_hat(2) -= o->heading_rad();
      if (k > 0) o->Correct(settings, turn.config.vehicle, z_hat, std::numeric_limits<double>::quiet_NaN());
    }
    if (k > 0) {
      // On its own model each update closes β a²/(a² + a₀²) of d̂'s error.
      const double closes = beta * accel * accel / (accel * accel + soft * soft);
      CHECK(theta_steer * accel - observer.steer_rad() ==
            Approx((1 - closes) * (theta_steer * accel - steer_before)).margin(1e-8));
      CHECK(theta_heading * accel - observer.heading_rad() ==
            Approx((1 - closes) * (theta_heading * accel - heading_before)).margin(1e-8));
    }
    const InputVector<double> u(draw(rng), draw(rng));
    for (DisturbanceObserver<double>* o : {&observer, &constant}) {
      StateVector<double> z_hat = x;
      z_hat(2) -= o->heading_rad();
      // The vehicle applies u about δ_d − (the lateral model's d̂_δ); about each observer's own
      // centre δ_d − d̂_δ that is u plus the difference of the two estimates.
      const InputVector<double> about(u(0), u(1) + o->steer_rad() - observer.steer_rad());
      o->Remember(z_hat, about, turn.ref.Operating(), turn.ref.steer_rad - o->steer_rad());
    }
    z = turn.a * z +
        turn.b * (u - InputVector<double>(0, observer.steer_rad()) + InputVector<double>(0, theta_steer * accel));
  }
  // Both have learnt d at a_y = 2 m/s².
  CHECK(observer.steer_rad() == Approx(theta_steer * accel).margin(1e-7));
  CHECK(constant.steer_rad() == Approx(theta_steer * accel).margin(1e-7));
  // At a turn the other way only the lateral-acceleration model has the slip right at once.
  observer.At(turn.config.observer, -1.0);
  constant.At(constant_settings, -1.0);
  CHECK(observer.steer_rad() == Approx(-theta_steer).margin(1e-7));
  CHECK(observer.heading_rad() == Approx(-theta_heading).margin(1e-7));
  CHECK(constant.steer_rad() == Approx(theta_steer * accel).margin(1e-7));
  // On a straight (a_y = 0) d̂ is 0, and an innovation there leaves θ̂ as it was.
  observer.At(turn.config.observer, 0.0);
  CHECK(observer.steer_rad() == 0.0);
  CHECK(observer.heading_rad() == 0.0);
  observer.Remember(StateVector<double>(0.01, 0.02, 0.0), InputVector<double>(0.01, 0.01), turn.ref.Operating(),
                    turn.ref.steer_rad);
  observer.Correct(turn.config.observer, turn.config.vehicle, StateVector<double>(0.5, -0.5, 0.05),
                   std::numeric_limits<double>::quiet_NaN());
  observer.At(turn.config.observer, 1.0);
  CHECK(observer.steer_rad() == Approx(theta_steer).margin(1e-7));
  CHECK(observer.heading_rad() == Approx(theta_heading).margin(1e-7));
  // d̂ = θ̂ a_y is bounded by max_offset_rad however large a_y is.
  observer.At(turn.config.observer, 1e6);
  CHECK(observer.steer_rad() == turn.config.observer.max_offset_rad);
  observer.At(turn.config.observer, std::numeric_limits<double>::quiet_NaN());
  CHECK(observer.steer_rad() == 0.0);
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
