// Physical plants (sim/plant.h): properties of the kinematic and dynamic bicycles, the
// steering lag and the input delay, checked against closed-form results.
#include "sim/plant.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "offline/scenario/input_error.h"
#include "online/actuator.h"
#include "online/slip.h"

namespace almmpc {
namespace {

// A mid-size sedan: Rajamani's wheelbase 2.68 m, T = 0.1 s.
VehicleParams<double> Sedan() { return {2.68, 0.1}; }

struct Pose {
  double x, y, heading;
};
Pose PoseOf(const Plant& p) { return {p.x_m(), p.y_m(), p.heading_rad()}; }

// The radius of the circle through three points.
double Circumradius(const Pose& a, const Pose& b, const Pose& c) {
  const double ab = std::hypot(a.x - b.x, a.y - b.y), bc = std::hypot(b.x - c.x, b.y - c.y),
               ca = std::hypot(c.x - a.x, c.y - a.y);
  const double area2 = std::abs((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y));
  return ab * bc * ca / (2 * area2);
}

}  // namespace

TEST_CASE("kinematic RK4 at constant steering drives the circle of radius l / tan δ and closes it", "[plant]") {
  const VehicleParams<double> vehicle = Sedan();
  const double delta = 0.3, radius = vehicle.wheelbase_m / std::tan(delta);
  constexpr int kSamplesPerLap = 100;
  const double speed = 2 * M_PI * radius / (kSamplesPerLap * vehicle.sample_time_s);
  Plant plant(PlantKind::kKinematic, vehicle, PlantParams{}, 0, 0, 0, speed, delta);
  // Counter-clockwise from the origin heading along x: the centre is (0, R).
  double worst_radius_error = 0;
  for (int k = 0; k < kSamplesPerLap; ++k) {
    plant.Advance(speed, delta);
    worst_radius_error = std::max(worst_radius_error, std::abs(std::hypot(plant.x_m(), plant.y_m() - radius) - radius));
  }
  std::cout << "kinematic circle R = " << radius << " m, one lap: closure " << std::hypot(plant.x_m(), plant.y_m())
            << " m, worst |distance to centre − R| " << worst_radius_error << " m\n";
  CHECK(std::hypot(plant.x_m(), plant.y_m()) < 1e-9);
  CHECK(plant.heading_rad() == Approx(2 * M_PI).margin(1e-12));  // unwrapped
  CHECK(worst_radius_error < 1e-9);
}

TEST_CASE("kinematic plant at δ = 0 drives a straight line", "[plant]") {
  Plant plant(PlantKind::kKinematic, Sedan(), PlantParams{}, 1.0, 2.0, 0.7, 5.0, 0.0);
  for (int k = 0; k < 50; ++k) plant.Advance(5.0, 0.0);
  CHECK(plant.heading_rad() == 0.7);
  CHECK(plant.x_m() == Approx(1.0 + 25 * std::cos(0.7)).margin(1e-12));
  CHECK(plant.y_m() == Approx(2.0 + 25 * std::sin(0.7)).margin(1e-12));
  CHECK(plant.yaw_rate_radps() == 0.0);
}

TEST_CASE("RK4 at 10 sub-steps agrees with RK4 at 1000 sub-steps", "[plant]") {
  // A slalom with lag and delay: steering 0.05 sin(1.3 t), speed 15 → 20 m/s, 8 s.
  for (PlantKind kind : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    PlantParams coarse;
    coarse.steer_time_constant_s = 0.1;
    coarse.input_delay_s = 0.05;
    PlantParams fine = coarse;
    fine.substeps = 1000;
    Plant a(kind, Sedan(), coarse, 0, 0, 0, 15, 0), b(kind, Sedan(), fine, 0, 0, 0, 15, 0);
    double worst_m = 0, worst_rad = 0;
    for (int k = 0; k < 80; ++k) {
      const double t = 0.1 * k, v = 15 + 5 * t / 8, delta = 0.05 * std::sin(1.3 * t);
      a.Advance(v, delta);
      b.Advance(v, delta);
      worst_m = std::max(worst_m, std::hypot(a.x_m() - b.x_m(), a.y_m() - b.y_m()));
      worst_rad = std::max(
          {worst_rad, std::abs(a.heading_rad() - b.heading_rad()), std::abs(a.yaw_rate_radps() - b.yaw_rate_radps())});
    }
    std::cout << "RK4 10 vs 1000 sub-steps, " << ToString(kind) << ", 8 s slalom at 15-20 m/s: max position " << worst_m
              << " m, max heading/yaw-rate " << worst_rad << "\n";
    // Measured: 2.9e-8 m, 1.2e-9 rad (kinematic); 2.5e-8 m, 1.0e-8 rad/s (dynamic).
    CHECK(worst_m < 1e-7);
    CHECK(worst_rad < 1e-7);
  }
}

TEST_CASE("dynamic plant: steady-state yaw rate r = v δ / (l + K_us v²) of the understeering car", "[plant]") {
  const VehicleParams<double> vehicle = Sedan();
  const PlantParams params;
  const double delta = 0.01;
  for (double v : {5.0, 15.0, 30.0}) {
    Plant plant(PlantKind::kDynamic, vehicle, params, 0, 0, 0, v, delta);
    REQUIRE(plant.UndersteerGradient() > 0);
    // The start is the kinematic steady state; the tyre modes settle within a second or two.
    for (int k = 0; k < 200; ++k) plant.Advance(v, delta);
    const double k_us = plant.UndersteerGradient();
    const double expected = v * delta / (vehicle.wheelbase_m + k_us * v * v);
    const double lateral_acceleration = v * plant.yaw_rate_radps();
    INFO("v = " << v << ", K_us = " << k_us << ", a_y = " << lateral_acceleration);
    std::cout << "dynamic steady state v = " << v << " m/s, δ = " << delta << ": r = " << plant.yaw_rate_radps()
              << " rad/s, formula " << expected << ", relative error "
              << std::abs(plant.yaw_rate_radps() / expected - 1) << " (kinematic "
              << v * std::tan(delta) / vehicle.wheelbase_m << ", a_y " << lateral_acceleration << " m/s², K_us " << k_us
              << ")\n";
    // cos δ in the front force changes K_us by a factor 1/cos δ on its l_r/C_f part: ~5e-5 here.
    CHECK(plant.yaw_rate_radps() / expected == Approx(1).epsilon(2e-4));
    // With that factor kept, the steady state is exact: v δ = r (l + m v² (l_r/(C_f cos δ) − l_f/C_r)/l).
    const double k_exact = params.dynamics.mass_kg *
                           (plant.rear_axle_m() / (params.dynamics.cornering_stiffness_front_npr * std::cos(delta)) -
                            plant.front_axle_m() / params.dynamics.cornering_stiffness_rear_npr) /
                           vehicle.wheelbase_m;
    CHECK(plant.yaw_rate_radps() / (v * delta / (vehicle.wheelbase_m + k_exact * v * v)) == Approx(1).epsilon(1e-9));
    CHECK(plant.yaw_rate_radps() < v * std::tan(delta) / vehicle.wheelbase_m);  // understeer
    // The rear axle drives a circle of radius |v_rear| / r, v_rear = (v_x, v_y − l_r r).
    const Pose p0 = PoseOf(plant);
    plant.Advance(v, delta);
    const Pose p1 = PoseOf(plant);
    plant.Advance(v, delta);
    const Pose p2 = PoseOf(plant);
    const double rear_lateral = plant.lateral_velocity_mps() - plant.rear_axle_m() * plant.yaw_rate_radps();
    CHECK(Circumradius(p0, p1, p2) == Approx(std::hypot(v, rear_lateral) / plant.yaw_rate_radps()).epsilon(1e-6));
  }
}

TEST_CASE("slip feedforward: the dynamic plant's steady turn on δ_d + Δδ has curvature κ, body α_r into it",
          "[plant][slip]") {
  // online/slip.h derives Δδ and α_r from the single-track model's forces; here the plant itself,
  // held at v and δ_d + Δδ until steady, drives the rear axle on a circle of curvature κ (to
  // α_r²/2, the rear axle's speed being v √(1 + α_r²)) with the body at α_r (to α_r³/3) from the
  // circle's tangent. Without Δδ the understeering car's curvature misses by percent.
  const VehicleParams<double> vehicle = Sedan();
  const PlantParams params;
  const VehicleDynamics& d = params.dynamics;
  const double l = vehicle.wheelbase_m;
  const SlipModel<double> slip =
      SlipModel<double>::FromVehicle(d.mass_kg, d.yaw_inertia_kgm2, d.FrontAxle(l), l, d.cornering_stiffness_front_npr,
                                     d.cornering_stiffness_rear_npr);
  struct Turn {
    double v, kappa;
  };
  for (const Turn turn : {Turn{5, 0.1}, Turn{10, 0.05}, Turn{20, -0.015}, Turn{28, 0.004}}) {
    ReferenceSample<double> ref;
    ref.speed_mps = turn.v;
    ref.curvature_per_m = turn.kappa;
    ref.steer_rad = std::atan(l * turn.kappa);
    const SlipFeedforward<double> ff = SlipFeedforwardAt(slip, ref, l);
    auto steady_turn = [&](double steer, double* curvature, double* body_angle) {
      Plant plant(PlantKind::kDynamic, vehicle, params, 0, 0, 0, turn.v, steer);
      for (int k = 0; k < 100; ++k) plant.Advance(turn.v, steer);
      const Pose p0 = PoseOf(plant);
      plant.Advance(turn.v, steer);
      const Pose p1 = PoseOf(plant);
      plant.Advance(turn.v, steer);
      const Pose p2 = PoseOf(plant);
      *curvature = std::copysign(1 / Circumradius(p0, p1, p2), turn.kappa);
      // On a circle the chord p0 → p2 is parallel to the tangent at p1.
      *body_angle = WrapAngle(p1.heading - std::atan2(p2.y - p0.y, p2.x - p0.x));
    };
    double curvature = 0, body = 0, curvature_kinematic = 0, body_kinematic = 0;
    steady_turn(ref.steer_rad + ff.steer_rad, &curvature, &body);
    steady_turn(ref.steer_rad, &curvature_kinematic, &body_kinematic);
    const double a_y = turn.v * turn.v * turn.kappa;
    std::cout << "slip feedforward at v = " << turn.v << " m/s, κ = " << turn.kappa << " (a_y " << a_y
              << " m/s²): Δδ = " << ff.steer_rad << " rad, α_r = " << ff.heading_rad << " rad; plant's curvature "
              << curvature << " (δ_d alone " << curvature_kinematic << "), body angle " << body << "\n";
    INFO("v = " << turn.v << ", κ = " << turn.kappa);
    CHECK(curvature / turn.kappa == Approx(1).margin(ff.heading_rad * ff.heading_rad / 2 + 1e-6));
    CHECK(body == Approx(ff.heading_rad).margin(std::abs(ff.heading_rad) * 1e-3 + 1e-9));
    CHECK(std::abs(curvature_kinematic / turn.kappa - 1) > 0.01);
  }
}

TEST_CASE("slip feedforward's transient terms: the dynamic plant's yaw rate follows a slalom's", "[plant][slip]") {
  // Open loop at 12 m/s on κ(t) = 0.03 sin(0.8 t) (a_y up to 4.3 m/s², κ̇ up to 0.024 /(m s)): the
  // command of each 0.02 s sample is δ_d + Δδ at the sample's middle, with v̇_d = 0 and φ̈_d = v κ̇.
  // The yaw rate the feedforward predicts is r = φ̇_d + α̇_r; with the transient terms the plant's
  // yaw rate meets it far closer than with the steady-state terms alone (φ̈_d set to 0).
  VehicleParams<double> vehicle{2.68, 0.02};
  const PlantParams params;
  const VehicleDynamics& d = params.dynamics;
  const double l = vehicle.wheelbase_m, v = 12, amplitude = 0.03, omega = 0.8;
  const SlipModel<double> slip =
      SlipModel<double>::FromVehicle(d.mass_kg, d.yaw_inertia_kgm2, d.FrontAxle(l), l, d.cornering_stiffness_front_npr,
                                     d.cornering_stiffness_rear_npr);
  auto sample = [&](double t, bool transient) {
    ReferenceSample<double> r;
    r.speed_mps = v;
    r.curvature_per_m = amplitude * std::sin(omega * t);
    r.steer_rad = std::atan(l * r.curvature_per_m);
    r.heading_rate_radps = v * r.curvature_per_m;
    r.heading_accel_radps2 = transient ? v * amplitude * omega * std::cos(omega * t) : 0.0;
    return r;
  };
  auto worst_yaw_error = [&](bool transient) {
    Plant plant(PlantKind::kDynamic, vehicle, params, 0, 0, 0, v, 0.0);
    double worst = 0;
    for (int k = 0; k < 1000; ++k) {  // 20 s, two and a half periods
      const double t = k * vehicle.sample_time_s, mid = t + vehicle.sample_time_s / 2;
      const ReferenceSample<double> r = sample(mid, transient);
      plant.Advance(v, r.steer_rad + SlipFeedforwardAt(slip, r, l).steer_rad);
      const double t_next = t + vehicle.sample_time_s;
      // The yaw rate r = φ̇_d + α̇_r with α_r = (α_r / a_y) v φ̇_d: its derivative at t_next.
      const double expected = v * amplitude * std::sin(omega * t_next) +
                              slip.rear_per_accel * v * v * amplitude * omega * std::cos(omega * t_next);
      if (t_next > 2.0) worst = std::max(worst, std::abs(plant.yaw_rate_radps() - expected));
    }
    return worst;
  };
  const double with_transient = worst_yaw_error(true), steady_only = worst_yaw_error(false);
  std::cout << "slip feedforward on a slalom at 12 m/s: worst yaw-rate error " << with_transient
            << " rad/s with the transient terms, " << steady_only << " rad/s with the steady-state terms alone\n";
  CHECK(with_transient < 0.2 * steady_only);
}

TEST_CASE("dynamic plant: the transient of a steering step is the linear bicycle's exponential", "[plant]") {
  // The single-track model with linear tyres at constant v_x (Rajamani, ch. 2), for ξ = (v_y, r):
  //   ξ̇ = A ξ + B δ,  A = [−(C_f + C_r)/(m v),  −v − (l_f C_f − l_r C_r)/(m v);
  //                       −(l_f C_f − l_r C_r)/(I_z v),  −(l_f² C_f + l_r² C_r)/(I_z v)],
  //   B = [C_f/m; l_f C_f/I_z].
  // From ξ = 0 under a held step δ: ξ(t) = A⁻¹(e^{At} − I) B δ, with e^{At} from A's eigenvectors.
  // The plant's cos δ on the front force is 1 − 2·10⁻⁶ at δ = 0.002; RK4 at 10 sub-steps adds
  // far less. A wrong mass, inertia or axle distance moves the transient by percent.
  const VehicleParams<double> vehicle = Sedan();
  const PlantParams params;
  const VehicleDynamics& d = params.dynamics;
  const double delta = 0.002, m = d.mass_kg, iz = d.yaw_inertia_kgm2;
  const double cf = d.cornering_stiffness_front_npr, cr = d.cornering_stiffness_rear_npr;
  for (double v : {8.0, 20.0}) {
    INFO("v = " << v);
    Plant plant(PlantKind::kDynamic, vehicle, params, 0, 0, 0, v, 0.0);
    const double lf = plant.front_axle_m(), lr = plant.rear_axle_m();
    Eigen::Matrix2d a;
    a << -(cf + cr) / (m * v), -v - (lf * cf - lr * cr) / (m * v), -(lf * cf - lr * cr) / (iz * v),
        -(lf * lf * cf + lr * lr * cr) / (iz * v);
    const Eigen::Vector2d b(cf / m, lf * cf / iz);
    const Eigen::EigenSolver<Eigen::Matrix2d> eig(a);
    const Eigen::Matrix2cd vectors = eig.eigenvectors(), inverse = vectors.inverse();
    const Eigen::Vector2d steady = a.inverse() * b * delta;  // −ξ(∞)
    Eigen::Vector2d largest = Eigen::Vector2d::Zero(), error = Eigen::Vector2d::Zero();
    for (int k = 1; k <= 30; ++k) {  // 3 s at T = 0.1 s: the whole transient
      plant.Advance(v, delta);
      const double t = k * vehicle.sample_time_s;
      const Eigen::Vector2cd exp_diag = (eig.eigenvalues() * t).array().exp();
      const Eigen::Matrix2d exp_at = (vectors * exp_diag.asDiagonal() * inverse).real();
      const Eigen::Vector2d expected = (exp_at - Eigen::Matrix2d::Identity()) * steady;
      const Eigen::Vector2d actual(plant.lateral_velocity_mps(), plant.yaw_rate_radps());
      largest = largest.cwiseMax(expected.cwiseAbs());
      error = error.cwiseMax((actual - expected).cwiseAbs());
    }
    // Each component's worst error relative to its largest value over the transient (v_y's
    // steady state nearly vanishes at some speeds, so it is not the scale).
    const double worst = error.cwiseQuotient(largest).maxCoeff();
    std::cout << "dynamic plant step response at v = " << v << " m/s: worst error relative to the largest value "
              << worst << "\n";
    CHECK(worst < 1e-4);
  }
}

TEST_CASE("dynamic plant reports the rear axle: its velocity's body angle is that of v_y − l_r r", "[plant]") {
  const double v = 15, delta = 0.02;
  Plant plant(PlantKind::kDynamic, Sedan(), PlantParams{}, 0, 0, 0, v, delta);
  for (int k = 0; k < 200; ++k) plant.Advance(v, delta);
  const Pose p0 = PoseOf(plant);
  plant.Advance(v, delta);
  const Pose p1 = PoseOf(plant);
  // On a steady circle the chord of one sample is parallel to the velocity at the mid heading.
  const double chord = std::atan2(p1.y - p0.y, p1.x - p0.x), mid = 0.5 * (p0.heading + p1.heading);
  const double slip_reported = WrapAngle(chord - mid);
  const double rear = std::atan2(plant.lateral_velocity_mps() - plant.rear_axle_m() * plant.yaw_rate_radps(), v);
  const double cg = std::atan2(plant.lateral_velocity_mps(), v);
  INFO("reported point's slip " << slip_reported << ", rear axle " << rear << ", CG " << cg);
  CHECK(slip_reported == Approx(rear).margin(1e-9));
  CHECK(std::abs(rear - cg) > 5e-3);  // the two points are distinguishable here
}

TEST_CASE("first-order steering lag reaches 63.2 % of a step after τ", "[plant]") {
  for (PlantKind kind : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    PlantParams params;
    params.steer_time_constant_s = 0.5;
    Plant plant(kind, Sedan(), params, 0, 0, 0, 10, 0);
    for (int k = 0; k < 5; ++k) plant.Advance(10, 0.1);  // 5 T = τ
    CHECK(plant.steer_rad() / 0.1 == Approx(1 - std::exp(-1.0)).margin(1e-12));
    CHECK(plant.steer_rad() / 0.1 == Approx(0.632).margin(5e-4));
    for (int k = 0; k < 5; ++k) plant.Advance(10, 0.1);  // 2 τ
    CHECK(plant.steer_rad() / 0.1 == Approx(1 - std::exp(-2.0)).margin(1e-12));
  }
  Plant no_lag(PlantKind::kKinematic, Sedan(), PlantParams{}, 0, 0, 0, 10, 0);
  no_lag.Advance(10, 0.1);
  CHECK(no_lag.steer_rad() == 0.1);
}

TEST_CASE("input delay shifts the response by the delay, rounded to whole sub-steps", "[plant]") {
  const VehicleParams<double> vehicle = Sedan();
  PlantParams lagged;
  lagged.steer_time_constant_s = 0.3;
  // A whole number of samples: the delayed plant at sample k + 3 is the undelayed one at k,
  // shifted by the straight 0.3 s it drove first (initial command: δ = 0).
  for (PlantKind kind : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    PlantParams delayed = lagged;
    delayed.input_delay_s = 0.3;
    Plant now(kind, vehicle, lagged, 0, 0, 0, 12, 0), later(kind, vehicle, delayed, 0, 0, 0, 12, 0);
    CHECK(later.delay_substeps() == 30);
    std::vector<Pose> reference;
    std::vector<double> steer;
    for (int k = 0; k < 60; ++k) {
      const double delta = 0.04 * std::sin(0.9 * k * vehicle.sample_time_s);
      now.Advance(12, delta);
      later.Advance(12, delta);
      reference.push_back(PoseOf(now));
      steer.push_back(now.steer_rad());
      if (k < 3) {
        CHECK(later.steer_rad() == 0.0);
        continue;
      }
      const Pose& r = reference[static_cast<std::size_t>(k - 3)];
      CHECK(later.steer_rad() == Approx(steer[static_cast<std::size_t>(k - 3)]).margin(1e-15));
      CHECK(later.x_m() == Approx(r.x + 12 * 0.3).margin(1e-9));
      CHECK(later.y_m() == Approx(r.y).margin(1e-9));
      CHECK(later.heading_rad() == Approx(r.heading).margin(1e-12));
    }
  }
  // A fraction of a sample: 0.25 s = 25 sub-steps; the lagged step starts at t = d exactly.
  PlantParams fraction = lagged;
  fraction.input_delay_s = 0.25;
  Plant plant(PlantKind::kKinematic, vehicle, fraction, 0, 0, 0, 12, 0);
  CHECK(plant.delay_substeps() == 25);
  for (int k = 1; k <= 20; ++k) {
    plant.Advance(12, 0.1);
    const double t = k * vehicle.sample_time_s;
    const double expected = t < 0.25 ? 0.0 : 0.1 * (1 - std::exp(-(t - 0.25) / 0.3));
    CHECK(plant.steer_rad() == Approx(expected).margin(1e-14));
  }
  // Rounding to the nearest sub-step (h = 0.01 s).
  fraction.input_delay_s = 0.0049;
  CHECK(Plant(PlantKind::kKinematic, vehicle, fraction, 0, 0, 0, 1, 0).delay_substeps() == 0);
  fraction.input_delay_s = 0.0051;
  CHECK(Plant(PlantKind::kKinematic, vehicle, fraction, 0, 0, 0, 1, 0).delay_substeps() == 1);
}

// The actuator predictor (online/actuator.h) against the plant it models: after any command
// history, its pose at t + d + τ is the kinematic plant's when the car goes on receiving the lead's
// hold over [t + d, t + d + τ] (the last speed; with a lag the mean of the last two steering
// commands, else the last), and its wheel angle now is the plant's.
TEST_CASE("the actuator predictor's pose at t + d + tau is the kinematic plant's", "[plant][actuator]") {
  const VehicleParams<double> vehicle{2.7, 0.05};
  struct Case {
    double delay_s, tau_s;
  };
  // d + τ a whole number of samples; d a whole number of the plant's sub-steps (T/10).
  for (const Case c : {Case{0.25, 0.3}, Case{0.12, 0.18}, Case{0.3, 0.0}, Case{0.0, 0.2}, Case{0.0, 0.0}}) {
    INFO("delay " << c.delay_s << " s, tau " << c.tau_s << " s");
    PlantParams params;
    params.input_delay_s = c.delay_s;
    params.steer_time_constant_s = c.tau_s;
    const ActuatorModel<double> model{c.delay_s, c.tau_s};
    ActuatorPredictor<double> predictor(model, vehicle);
    REQUIRE(predictor.valid());
    CHECK(predictor.active() == model.Any());
    CHECK(predictor.lead_s() == Approx(c.delay_s + c.tau_s));
    const int ahead = static_cast<int>(std::lround(predictor.lead_s() / vehicle.sample_time_s));
    Plant plant(PlantKind::kKinematic, vehicle, params, 3, -2, 0.4, 11, 0.02);
    predictor.Reset(11, 0.02);
    double last_speed = 11, last_steer = 0.02, before_steer = 0.02;
    Pose before = PoseOf(plant);
    for (int k = 0; k < 40; ++k) {
      CHECK(predictor.wheel_rad() == Approx(plant.steer_rad()).margin(1e-12));
      if (k > 0) {
        // One sample on from the pose a sample ago (the `predict` dropout rule's step).
        const PredictedPose<double> on = predictor.PropagateSample(before.x, before.y, before.heading);
        CHECK(on.x_m == Approx(plant.x_m()).margin(1e-7));
        CHECK(on.y_m == Approx(plant.y_m()).margin(1e-7));
        CHECK(on.heading_rad == Approx(plant.heading_rad()).margin(1e-8));
        CHECK(on.steer_rad == Approx(plant.steer_rad()).margin(1e-12));
      }
      before = PoseOf(plant);
      if (k % 7 == 3) {
        // Predict from the measured pose, then drive the plant on with the lead's hold.
        const double hold = c.tau_s > 0 ? (last_steer + before_steer) / 2 : last_steer;
        CHECK(predictor.LeadHoldSteer() == hold);
        const PredictedPose<double> p = predictor.Predict(plant.x_m(), plant.y_m(), plant.heading_rad());
        Plant future = plant;
        for (int j = 0; j < ahead; ++j) future.Advance(last_speed, hold);
        CHECK(p.x_m == Approx(future.x_m()).margin(1e-6));
        CHECK(p.y_m == Approx(future.y_m()).margin(1e-6));
        CHECK(p.heading_rad == Approx(future.heading_rad()).margin(1e-7));
        CHECK(p.steer_rad == Approx(future.steer_rad()).margin(1e-12));
      }
      last_speed = 11 + 2 * std::sin(0.7 * k);
      before_steer = last_steer;
      last_steer = 0.15 * std::sin(0.45 * k) + 0.05 * std::cos(1.3 * k);
      predictor.Commit(last_speed, last_steer);
      plant.Advance(last_speed, last_steer);
    }
  }
  // None: the predictor is the identity, and it refuses what its buffer cannot hold.
  const ActuatorPredictor<double> none({0.0, 0.0}, vehicle);
  CHECK(!none.active());
  const PredictedPose<double> p = none.Predict(1, 2, 3);
  CHECK((p.x_m == 1 && p.y_m == 2 && p.heading_rad == 3));
  CHECK(!ActuatorPredictor<double>({0.05 * (kMaxDelaySamples + 1), 0.0}, vehicle).valid());
  CHECK(ActuatorPredictor<double>({0.05 * kMaxDelaySamples, 0.0}, vehicle).valid());
  CHECK(!ActuatorPredictor<double>({0.1, std::nan("")}, vehicle).valid());
  CHECK(!ActuatorPredictor<double>({-0.1, 0.0}, vehicle).valid());
  // A non-finite command is held as the last one: the estimate stays finite.
  ActuatorPredictor<double> held({0.1, 0.2}, vehicle);
  held.Reset(10, 0.05);
  held.Commit(std::nan(""), 0.1);
  held.Commit(10, std::numeric_limits<double>::infinity());
  CHECK(held.wheel_rad() == Approx(0.05).margin(1e-15));
  const PredictedPose<double> q = held.Predict(0, 0, 0);
  CHECK((std::isfinite(q.x_m) && std::isfinite(q.y_m) && std::isfinite(q.heading_rad)));
  CHECK(q.steer_rad == Approx(0.05).margin(1e-15));
}

TEST_CASE("physical plants stay finite near v = 0, in reverse and across the kinematic switch", "[plant]") {
  for (PlantKind kind : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    PlantParams params;
    params.steer_time_constant_s = 0.2;
    params.input_delay_s = 0.1;
    Plant plant(kind, Sedan(), params, 0, 0, 0, 0.0, 0.5);
    for (double v : {0.0, 1e-12, -1e-9, 1e-300, 0.5, 0.999999, 1.0, 1.000001, 2.0, 0.0, -0.5, 1e-3, 8.0, 1e-9}) {
      for (int k = 0; k < 5; ++k) plant.Advance(v, 0.5);
      INFO(ToString(kind) << " at v = " << v);
      REQUIRE(std::isfinite(plant.x_m()));
      REQUIRE(std::isfinite(plant.y_m()));
      REQUIRE(std::isfinite(plant.heading_rad()));
      REQUIRE(std::isfinite(plant.lateral_velocity_mps()));
      REQUIRE(std::isfinite(plant.yaw_rate_radps()));
      REQUIRE(std::isfinite(plant.steer_rad()));
      REQUIRE(std::abs(plant.yaw_rate_radps()) < 10);
    }
  }
  // At rest nothing moves.
  Plant rest(PlantKind::kDynamic, Sedan(), PlantParams{}, 3, 4, 1, 0, 0.3);
  for (int k = 0; k < 10; ++k) rest.Advance(0, 0.3);
  CHECK(rest.x_m() == 3.0);
  CHECK(rest.y_m() == 4.0);
  CHECK(rest.heading_rad() == 1.0);
}

TEST_CASE("the dynamic plant at low speed is the kinematic one: bad parameters are refused", "[plant]") {
  Plant dynamic(PlantKind::kDynamic, Sedan(), PlantParams{}, 0, 0, 0, 0.8, 0.2);
  Plant kinematic(PlantKind::kKinematic, Sedan(), PlantParams{}, 0, 0, 0, 0.8, 0.2);
  for (int k = 0; k < 30; ++k) {
    dynamic.Advance(0.8, 0.2);
    kinematic.Advance(0.8, 0.2);
  }
  CHECK(dynamic.x_m() == kinematic.x_m());
  CHECK(dynamic.heading_rad() == kinematic.heading_rad());
  CHECK(dynamic.yaw_rate_radps() == Approx(0.8 * std::tan(0.2) / 2.68));
  CHECK(dynamic.lateral_velocity_mps() == Approx(dynamic.rear_axle_m() * dynamic.yaw_rate_radps()));

  PlantParams bad;
  bad.dynamics.front_axle_m = 3.0;  // beyond the wheelbase
  CHECK_THROWS_AS(Plant(PlantKind::kDynamic, Sedan(), bad, 0, 0, 0, 1, 0), InputError);
  bad = PlantParams{};
  bad.substeps = 0;
  CHECK_THROWS_AS(Plant(PlantKind::kKinematic, Sedan(), bad, 0, 0, 0, 1, 0), InputError);
  CHECK_THROWS_AS(Plant(PlantKind::kLinear, Sedan(), PlantParams{}, 0, 0, 0, 1, 0), InputError);
}

}  // namespace almmpc
