// The slip feedforward (online/slip.h) inside the controller: the car's steady turn is the model's
// equilibrium, the limits are taken about the steering the vehicle applies, bad data are refused.
// The feedforward against the dynamic plant itself is in tests/offline/plant_test.cpp.
#include "online/slip.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "online/controller.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

// The car-scale turn of test_support.h with Rajamani's sedan (m = 1573 kg, l_f = 1.1 m,
// C = 160 000 N/rad per axle).
struct CarTurn : test::CarTurnProblem {
  CarTurn() { config.slip = SlipModel<double>::FromVehicle(1573, 2873, 1.1, 2.7, 160000, 160000); }
};

}  // namespace

TEST_CASE("slip feedforward: the steady-state slip angles of the single-track car", "[slip]") {
  const CarTurn turn;
  const SlipFeedforward<double> ff = SlipFeedforwardAt(turn.config.slip, turn.ref, 2.7);
  // Written out from the forces: a_y = 4, F_r = m a_y l_f / l, F_f = m a_y l_r / l.
  const double a_y = 4.0, f_rear = 1573 * a_y * 1.1 / 2.7, f_front = 1573 * a_y * 1.6 / 2.7;
  const double alpha_r = f_rear / 160000;
  CHECK(ff.heading_rad == Approx(alpha_r).epsilon(1e-12));
  // δ = l κ + α_f − α_r with α_f = F_f / (C_f cos δ): the fixed point, after four passes.
  const double steer = turn.ref.steer_rad + ff.steer_rad;
  CHECK(steer == Approx(2.7 * 0.04 + f_front / (160000 * std::cos(steer)) - alpha_r).epsilon(1e-11));
  // Understeer: the car needs more steering than l κ; the body points into the turn.
  CHECK(ff.steer_rad > 0);
  CHECK(ff.heading_rad > 0);
  // Odd in κ; zero on a straight, with the model disabled, and for a non-finite reference.
  ReferenceSample<double> mirrored = turn.ref;
  mirrored.curvature_per_m = -0.04;
  mirrored.steer_rad = -turn.ref.steer_rad;
  const SlipFeedforward<double> left = SlipFeedforwardAt(turn.config.slip, mirrored, 2.7);
  CHECK(left.heading_rad == Approx(-ff.heading_rad).epsilon(1e-14));
  CHECK(left.steer_rad == Approx(-ff.steer_rad).epsilon(1e-12));
  ReferenceSample<double> straight = turn.ref;
  straight.curvature_per_m = 0;
  straight.steer_rad = 0;
  CHECK(SlipFeedforwardAt(turn.config.slip, straight, 2.7).steer_rad == 0);
  CHECK(SlipFeedforwardAt(SlipModel<double>{}, turn.ref, 2.7).heading_rad == 0);
  ReferenceSample<double> broken = turn.ref;
  broken.speed_mps = std::numeric_limits<double>::infinity();
  const SlipFeedforward<double> none = SlipFeedforwardAt(turn.config.slip, broken, 2.7);
  CHECK(none.heading_rad == 0);
  CHECK(none.steer_rad == 0);
}

TEST_CASE("slip feedforward: the car's steady turn is the controller's equilibrium", "[slip][controller]") {
  CarTurn turn;
  test::StubSchedule schedule(turn.entry);
  const SlipFeedforward<double> ff = SlipFeedforwardAt(turn.config.slip, turn.ref, 2.7);
  for (SolverKind kind : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kNewton}) {
    INFO(SolverName(kind));
    turn.config.solver = kind;
    Controller<2, double> with_slip(turn.config, schedule);
    // On the track, body turned α_r into the curve: nothing to correct.
    const StepResult<2, double> steady = with_slip.Step(turn.ref, StateVector<double>(0, 0, ff.heading_rad), true);
    CHECK(steady.u.norm() < 1e-12);
    CHECK(steady.steer_feedforward_rad == ff.steer_rad);
    // The same error is a heading error to the kinematic controller, which steers out of the turn.
    ControllerConfig<double> kinematic = turn.config;
    kinematic.slip = {};
    Controller<2, double> without(kinematic, schedule);
    const StepResult<2, double> fights = without.Step(turn.ref, StateVector<double>(0, 0, ff.heading_rad), true);
    CHECK(fights.steer_feedforward_rad == 0);
    CHECK(fights.u(1) < -1e-3);
    // A dropout keeps the feedforward: it is part of the reference input.
    const StepResult<2, double> dropped = with_slip.Step(turn.ref, StateVector<double>(0, 0, 0), false);
    CHECK(dropped.status == StepStatus::kMeasurementDropout);
    CHECK(dropped.steer_feedforward_rad == ff.steer_rad);
  }
}

TEST_CASE("slip feedforward: the limits hold for the steering the vehicle applies, δ_d + Δδ + u",
          "[slip][controller]") {
  CarTurn turn;
  test::StubSchedule schedule(turn.entry);
  const SlipFeedforward<double> ff = SlipFeedforwardAt(turn.config.slip, turn.ref, 2.7);
  // A limit just above δ_d + Δδ, and an error that asks for more steering into the turn.
  turn.config.limits.steer_max_rad = turn.ref.steer_rad + ff.steer_rad + 0.01;
  turn.config.limits.steer_rate_max_radps = 10;
  const StateVector<double> outside(0, -0.5, 0);
  for (SolverKind kind : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kNewton}) {
    INFO(SolverName(kind));
    turn.config.solver = kind;
    Controller<2, double> controller(turn.config, schedule);
    const StepResult<2, double> step = controller.Step(turn.ref, outside, true, turn.ref.steer_rad + ff.steer_rad);
    const double transmitted = turn.ref.steer_rad + step.steer_feedforward_rad + step.u_quantized(1);
    CHECK(transmitted <= turn.config.limits.steer_max_rad + 1e-9);
    // The exact multipliers' input meets the limit with equality: it was taken about δ_d + Δδ,
    // not δ_d (Algorithm 1's λ runs away under an active limit and stops short of it, see
    // input_limits_test.cpp).
    if (kind != SolverKind::kAlm)
      CHECK(turn.ref.steer_rad + ff.steer_rad + step.u(1) == Approx(turn.config.limits.steer_max_rad).margin(1e-6));
  }
}

TEST_CASE("slip feedforward: non-finite or negative gains make the configuration invalid", "[slip][controller]") {
  CarTurn turn;
  test::StubSchedule schedule(turn.entry);
  for (double bad : {-1e-3, std::nan(""), std::numeric_limits<double>::infinity()}) {
    INFO("gain " << bad);
    ControllerConfig<double> config = turn.config;
    config.slip.rear_per_accel = bad;
    CHECK_FALSE(config.IsValid());
    Controller<2, double> controller(config, schedule);
    const StepResult<2, double> step = controller.Step(turn.ref, StateVector<double>(0, 0.1, 0), true);
    CHECK(step.status == StepStatus::kInvalidConfig);
    CHECK(step.u.isZero(0));
    CHECK(step.steer_feedforward_rad == 0);
  }
  // Zero data (a mass of 0) are refused by SlipModel::FromVehicle's users, not here: 0 gains are
  // the kinematic car and valid.
  ControllerConfig<double> zero = turn.config;
  zero.slip.rear_per_accel = zero.slip.front_per_accel = 0;
  CHECK(zero.IsValid());
}

}  // namespace almmpc
