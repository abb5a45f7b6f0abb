// The delay identifier (online/actuator_identifier.h) against the plant it models: on a car whose
// delay differs from the told one it settles on the candidate nearest the plant's, on a straight
// it never moves, and it refuses ranges that do not hold the told delay.
#include "online/actuator_identifier.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "sim/plant.h"

namespace almmpc {
namespace {

const VehicleParams<double> kVehicle{2.7, 0.05};

// Drives a kinematic plant with delay `plant_delay_s` and lag `tau_s` for `samples` samples under
// `steer(k)` at 10 m/s, measuring every sample except those `lost(k)`; returns the identifier.
template <typename Steer, typename Lost>
ActuatorDelayIdentifier<double> Drive(double told_delay_s, double plant_delay_s, double tau_s, double low_s,
                                      double high_s, int samples, Steer steer, Lost lost) {
  PlantParams params;
  params.input_delay_s = plant_delay_s;
  params.steer_time_constant_s = tau_s;
  Plant plant(PlantKind::kKinematic, kVehicle, params, 0, 0, 0, 10, 0);
  ActuatorDelayIdentifier<double> id({told_delay_s, tau_s}, low_s, high_s, kVehicle);
  REQUIRE(id.valid());
  id.Reset(10, 0);
  for (int k = 0; k < samples; ++k) {
    if (lost(k))
      id.Lose();
    else
      id.Measure(plant.x_m(), plant.y_m(), plant.heading_rad());
    const double delta = steer(k);
    id.Commit(10, delta);
    plant.Advance(10, delta);
  }
  return id;
}

double Weave(int k) { return 0.08 * std::sin(0.35 * k) + 0.04 * std::sin(0.13 * k + 1); }

}  // namespace

TEST_CASE("the delay identifier settles on the candidate nearest the plant's delay", "[actuator][identifier]") {
  struct Case {
    double told_s, plant_s, tau_s;
  };
  // The grid over [0.1, 0.4] s has nine points, 0.0375 s apart; the told delay replaces the nearest.
  for (const Case c : {Case{0.25, 0.375, 0.3}, Case{0.25, 0.125, 0.3}, Case{0.25, 0.4, 0.0}, Case{0.2, 0.1, 0.1}}) {
    INFO("told " << c.told_s << " s, plant " << c.plant_s << " s, tau " << c.tau_s << " s");
    const auto id = Drive(c.told_s, c.plant_s, c.tau_s, 0.1, 0.4, 400, Weave, [](int) { return false; });
    REQUIRE(id.identifying());
    REQUIRE(id.candidates() == 9);
    // The candidate nearest the plant's delay, among the grid with the told one in it.
    int nearest = 0;
    for (int i = 0; i < id.candidates(); ++i)
      if (std::abs(id.candidate_delay_s(i) - c.plant_s) < std::abs(id.candidate_delay_s(nearest) - c.plant_s))
        nearest = i;
    CHECK(id.delay_s() == Approx(id.candidate_delay_s(nearest)));
    CHECK(id.switches() >= 1);
    // Its score is the lowest.
    for (int i = 0; i < id.candidates(); ++i) CHECK(id.score(nearest) <= id.score(i));
    // The current predictor is the identified delay's, with the told lag.
    CHECK(id.current().model().steer_time_constant_s == c.tau_s);
    CHECK(id.current().lead_s() == Approx(id.delay_s() + c.tau_s));
  }
}

TEST_CASE("the delay identifier tells the delay through lost measurements", "[actuator][identifier]") {
  // Every third measurement lost: only consecutive pairs score, and they still tell.
  const auto id = Drive(0.25, 0.375, 0.3, 0.125, 0.375, 600, Weave, [](int k) { return k % 3 == 1; });
  CHECK(id.delay_s() == Approx(0.375));
  // Every measurement lost: nothing scores and the told delay stays.
  const auto blind = Drive(0.25, 0.375, 0.3, 0.125, 0.375, 600, Weave, [](int) { return true; });
  CHECK(blind.delay_s() == 0.25);
  CHECK(blind.switches() == 0);
  for (int i = 0; i < blind.candidates(); ++i) CHECK(blind.score(i) == 0);
}

TEST_CASE("the delay identifier does not move on a straight or on a constant turn", "[actuator][identifier]") {
  for (const double steer : {0.0, 0.05}) {
    INFO("steering " << steer);
    // Started at steady state on the command it holds: every candidate predicts the plant exactly.
    PlantParams params;
    params.input_delay_s = 0.375;
    params.steer_time_constant_s = 0.3;
    Plant plant(PlantKind::kKinematic, kVehicle, params, 0, 0, 0, 10, steer);
    ActuatorDelayIdentifier<double> id({0.25, 0.3}, 0.125, 0.375, kVehicle);
    REQUIRE(id.valid());
    id.Reset(10, steer);
    for (int k = 0; k < 400; ++k) {
      id.Measure(plant.x_m(), plant.y_m(), plant.heading_rad());
      id.Commit(10, steer);
      plant.Advance(10, steer);
    }
    CHECK(id.switches() == 0);
    CHECK(id.delay_s() == 0.25);
  }
}

TEST_CASE("the delay identifier does not switch before its warm-up of scored pairs", "[actuator][identifier]") {
  // Told 0.125 s, plant at 0.375 s: the widest mismatch of the range, which a zero warm-up acts on
  // within its first pairs. With the default 1 s (20 pairs at T = 0.05 s) nothing switches before.
  for (const double warmup_s : {0.0, ActuatorDelayIdentifier<double>::kDefaultWarmupS, 2.0}) {
    INFO("warm-up " << warmup_s << " s");
    PlantParams params;
    params.input_delay_s = 0.375;
    Plant plant(PlantKind::kKinematic, kVehicle, params, 0, 0, 0, 10, 0);
    ActuatorDelayIdentifier<double> id({0.125, 0.0}, 0.125, 0.375, kVehicle,
                                       ActuatorDelayIdentifier<double>::kDefaultMemoryS,
                                       ActuatorDelayIdentifier<double>::kDefaultHysteresis, warmup_s);
    REQUIRE(id.valid());
    id.Reset(10, 0);
    const long warmup_pairs = std::lround(warmup_s / kVehicle.sample_time_s);
    long first_switch = -1;
    for (int k = 0; k < 400; ++k) {
      // Every fifth measurement lost: the warm-up counts scored pairs, not samples.
      if (k % 5 == 4)
        id.Lose();
      else
        id.Measure(plant.x_m(), plant.y_m(), plant.heading_rad());
      if (first_switch < 0 && id.switches() > 0) first_switch = id.scored();
      const double delta = Weave(k);
      id.Commit(10, delta);
      plant.Advance(10, delta);
    }
    REQUIRE(first_switch > 0);
    CHECK(first_switch >= std::max(1L, warmup_pairs));
    CHECK(id.delay_s() == Approx(0.375));
    if (warmup_s == 0.0) CHECK(first_switch < 20);  // the mismatch shows within the first second
  }
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 3.0, 0.8, -1.0).valid());
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 3.0, 0.8,
                                         std::numeric_limits<double>::infinity())
             .valid());
  // The warm-up is bounded in samples, whatever the memory: a huge memory does not let through a
  // warm-up whose count of pairs would overflow.
  const double max_warmup_s = ActuatorDelayIdentifier<double>::kMaxWarmupSamples * kVehicle.sample_time_s;
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 1e300, 0.8, 1e299).valid());
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 1e300, 0.8, 2 * max_warmup_s).valid());
  CHECK(ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 1e300, 0.8, max_warmup_s).valid());
  CHECK(ActuatorDelayIdentifier<float>({0.25F, 0.3F}, 0.1F, 0.4F, VehicleParams<float>{2.7F, 0.05F}, 3.0F, 0.8F, 3e38F)
            .valid() == false);
}

TEST_CASE("the delay identifier refuses ranges that do not hold the told delay", "[actuator][identifier]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.3, 0.4, kVehicle).valid());   // told below the range
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.2, kVehicle).valid());   // told above it
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, nan, 0.4, kVehicle).valid());   // not finite
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, -0.1, 0.4, kVehicle).valid());  // negative
  // A range whose top the predictor's buffer cannot hold (more than kMaxDelaySamples samples).
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.05 * (kMaxDelaySamples + 1), kVehicle).valid());
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 0.0).valid());       // no memory
  CHECK(!ActuatorDelayIdentifier<double>({0.25, 0.3}, 0.1, 0.4, kVehicle, 3.0, 1.5).valid());  // hysteresis > 1
  // A degenerate range: one candidate, the told predictor, which never identifies.
  const ActuatorDelayIdentifier<double> one({0.25, 0.3}, 0.25, 0.25, kVehicle);
  CHECK(one.valid());
  CHECK(!one.identifying());
  CHECK(one.candidates() == 1);
  CHECK(one.delay_s() == 0.25);
  // Non-finite poses and commands leave every score finite.
  ActuatorDelayIdentifier<double> id({0.25, 0.3}, 0.1, 0.4, kVehicle);
  id.Reset(10, 0);
  id.Measure(0, 0, 0);
  id.Commit(nan, 0.1);
  id.Measure(0.5, 0, nan);
  id.Commit(10, std::numeric_limits<double>::infinity());
  id.Measure(1, 0, 0.01);
  id.Commit(10, 0.02);
  id.Measure(1.5, 0, 0.02);
  for (int i = 0; i < id.candidates(); ++i) CHECK(std::isfinite(id.score(i)));
}

}  // namespace almmpc
