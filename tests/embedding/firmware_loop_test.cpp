// The firmware loop of examples/embedded/firmware_loop.h, on the headers `almmpc codegen` emits
// from a scenario alone (table, controller configuration, route; float), run on the simulator's
// plant with the simulator's dropout sequence: it must do what `simulate --scalar float` does, to
// float's resolution. configs/car-loop.json steps on the time-indexed reference,
// configs/car-join.json on the arc index (PathClock) from 5 m off the path; car-join at p = 5 with
// preview (codegen --horizon 5 --preview on, in double) as simulate --horizon 5 --preview on does;
// tests/embedding/car-loop-identify.json (vehicle.input_delay_range_s, in double) identifies the
// delay as simulate does.
#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include "CarJoinFw.hpp"
#include "CarJoinFwController.hpp"
#include "CarJoinFwPath.hpp"
#include "CarJoinP5FloatFw.hpp"
#include "CarJoinP5FloatFwController.hpp"
#include "CarJoinP5FloatFwPath.hpp"
#include "CarJoinP5Fw.hpp"
#include "CarJoinP5FwController.hpp"
#include "CarJoinP5FwPath.hpp"
#include "CarLoopFw.hpp"
#include "CarLoopFwController.hpp"
#include "CarLoopFwPath.hpp"
#include "CarLoopIdFw.hpp"
#include "CarLoopIdFwController.hpp"
#include "CarLoopIdFwPath.hpp"
#include "examples/embedded/firmware_loop.h"
#include "offline/scenario/scenario.h"
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"
#include "sim/plant.h"
#include "sim/simulator.h"

namespace almmpc {
namespace {

struct FirmwareRun {
  std::vector<double> steer_rad;
  std::vector<double> lateral_m;
  int dropouts = 0;
};

// The closed loop of the firmware: the plant starts where the simulator starts it, each sample
// is measured unless the dropout sequence loses it, and the command goes to the plant.
template <typename Loop>
FirmwareRun RunFirmware(Loop& loop, const Scenario& s, const SimulationOptions& o, long steps) {
  const ReferenceSample<double> start = s.Sample(0.0);
  const auto& e = o.initial_error;
  Plant plant(o.plant, s.vehicle, o.plant_params, start.x_m + e[0], start.y_m + e[1], start.heading_rad + e[2],
              start.speed_mps, start.steer_rad);
  FirmwareRun run;
  for (long k = 0; k < steps; ++k) {
    const bool measured = DropoutUniform(o.seed, static_cast<std::uint64_t>(k)) < s.success_probability;
    run.dropouts += measured ? 0 : 1;
    using Scalar = typename Loop::Scalar;
    const auto command = loop.Step(k, static_cast<Scalar>(plant.x_m()), static_cast<Scalar>(plant.y_m()),
                                   static_cast<Scalar>(plant.heading_rad()), measured);
    run.steer_rad.push_back(command.steer_rad);
    run.lateral_m.push_back(loop.LateralError(static_cast<Scalar>(plant.x_m()), static_cast<Scalar>(plant.y_m())));
    plant.Advance(command.speed_mps, command.steer_rad);
  }
  return run;
}

struct Agreement {
  double steer_rad = 0, lateral_m = 0, rms_sim_m = 0, rms_fw_m = 0;
};

// `loop` on `config`'s kinematic plant against simulate on the same table, with the loop's horizon and
// preview when given (simulate --horizon P --preview on): --scalar float for a float loop. `config`
// names a file of configs/, or with `directory` one of that directory of the source tree.
template <typename Loop>
Agreement CompareWithSimulate(Loop& loop, const std::string& config, int horizon = 0, bool preview = false,
                              const std::string& directory = "configs", SimulationResult* simulated = nullptr) {
  Scenario s = LoadScenario(std::string(ALMMPC_SOURCE_DIR "/") + directory + "/" + config + ".json");
  if (horizon > 0) s.horizon = horizon, s.preview = preview;
  const Table table = LoadTable(std::string(ALMMPC_FIRMWARE_DIR "/") + config + ".json");
  TableSchedule schedule(table);
  BasicTableSchedule<float> float_schedule(table);
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.plant = PlantKind::kKinematic;
  o.time_steps = false;
  if constexpr (std::is_same_v<typename Loop::Scalar, float>) {
    o.scalar = ControllerScalar::kFloat;
    o.float_schedule = &float_schedule;
  }
  const SimulationResult sim = Simulate(s, schedule, o);
  REQUIRE(sim.summary["end"] == "completed");
  if (simulated != nullptr) *simulated = sim;
  const long steps = static_cast<long>(sim.trace.size());
  const FirmwareRun fw = RunFirmware(loop, s, o, steps);
  CHECK(fw.dropouts > 0);  // γ̄ = 0.9: the predict rule ran
  Agreement a;
  for (long k = 0; k < steps; ++k) {
    const TraceRow& row = sim.trace[static_cast<std::size_t>(k)];
    const std::size_t i = static_cast<std::size_t>(k);
    a.steer_rad = std::max(a.steer_rad, std::abs(row.steer_rad - fw.steer_rad[i]));
    a.lateral_m = std::max(a.lateral_m, std::abs(row.lateral_error_m - fw.lateral_m[i]));
    a.rms_sim_m += row.lateral_error_m * row.lateral_error_m;
    a.rms_fw_m += fw.lateral_m[i] * fw.lateral_m[i];
  }
  a.rms_sim_m = std::sqrt(a.rms_sim_m / steps), a.rms_fw_m = std::sqrt(a.rms_fw_m / steps);
  WARN(config << " (p = " << s.horizon << (s.preview ? ", preview" : "") << "): firmware vs simulate over " << steps
              << " steps: largest steering difference " << a.steer_rad << " rad, lateral " << a.lateral_m
              << " m; lateral RMS " << a.rms_fw_m << " m vs " << a.rms_sim_m << " m");
  return a;
}

// car-join at p = 5 with preview on the generated headers `Fw`, `Path`, against simulate in the
// loop's scalar.
template <typename Fw, typename Path>
Agreement JoinAtP5() {
  static example::FirmwareLoop<Fw, Path> loop;  // static: the table is large
  STATIC_REQUIRE(Fw::kHorizon == 5);
  STATIC_REQUIRE(Fw::kPreview);
  return CompareWithSimulate(loop, "car-join", 5, true);
}

}  // namespace

TEST_CASE("the firmware loop on the generated headers does what simulate --scalar float does", "[embedding]") {
  static example::FirmwareLoop<CarLoopFwController, CarLoopFwPath> loop;  // static: the table is large
  STATIC_REQUIRE_FALSE(CarLoopFwPath::kArcIndex);
  const Agreement a = CompareWithSimulate(loop, "car-loop");
  // Stated tolerance (docs/embedding.md): the firmware's reference and errors are computed in
  // float from float route samples (500 m of route: 3e-5 m resolution), the simulator's in double
  // and rounded: 3e-5 m of position times the controller's position gain (~7 rad/m) is 2e-4 rad.
  CHECK(a.steer_rad < 5e-4);
  CHECK(a.lateral_m < 1e-4);
  CHECK(std::abs(a.rms_fw_m - a.rms_sim_m) < 1e-5);
}

TEST_CASE("the firmware loop with the arc index joins from 5 m off as simulate --scalar float does", "[embedding]") {
  static example::FirmwareLoop<CarJoinFwController, CarJoinFwPath> loop;
  STATIC_REQUIRE(CarJoinFwPath::kArcIndex);
  const Agreement a = CompareWithSimulate(loop, "car-join");
  CHECK(a.steer_rad < 5e-4);
  CHECK(a.lateral_m < 1e-4);
  CHECK(std::abs(a.rms_fw_m - a.rms_sim_m) < 1e-5);
}

TEST_CASE("the generated firmware at p = 5 with preview joins as simulate --horizon 5 --preview on does",
          "[embedding]") {
  STATIC_REQUIRE(std::is_same_v<CarJoinP5FwController::Scalar, double>);
  const Agreement a = JoinAtP5<CarJoinP5FwController, CarJoinP5FwPath>();
  // In double the firmware's route samples and the simulator's differ by the route table's own
  // rounding only (the same samples, the same arithmetic).
  CHECK(a.steer_rad < 1e-9);
  CHECK(a.lateral_m < 1e-9);
  CHECK(std::abs(a.rms_fw_m - a.rms_sim_m) < 1e-10);
}

TEST_CASE("the float firmware at p = 5 with preview joins as simulate --scalar float --horizon 5 does", "[embedding]") {
  STATIC_REQUIRE(std::is_same_v<CarJoinP5FloatFwController::Scalar, float>);
  const Agreement a = JoinAtP5<CarJoinP5FloatFwController, CarJoinP5FloatFwPath>();
  // The tolerance of the float loops at p = 2 above: the firmware forms its errors and its preview
  // samples in float from float route samples, the simulator in double, rounded.
  CHECK(a.steer_rad < 5e-4);
  CHECK(a.lateral_m < 1e-4);
  CHECK(std::abs(a.rms_fw_m - a.rms_sim_m) < 1e-5);
}

TEST_CASE("the generated firmware identifies the delay within vehicle.input_delay_range_s as simulate does",
          "[embedding]") {
  STATIC_REQUIRE(CarLoopIdFwController::kIdentifyDelay);
  STATIC_REQUIRE(CarLoopIdFwController::kInputDelayLowS == 0.125 && CarLoopIdFwController::kInputDelayHighS == 0.375);
  STATIC_REQUIRE_FALSE(CarLoopFwController::kIdentifyDelay);
  static example::FirmwareLoop<CarLoopIdFwController, CarLoopIdFwPath> loop;
  SimulationResult sim;
  const Agreement a = CompareWithSimulate(loop, "car-loop-identify", 0, false, "tests/embedding", &sim);
  // The scenario's plant is at 0.375 s, the controller told 0.25 s: simulate's identifier moves
  // off the told delay, and the firmware's ends on the same delay.
  REQUIRE(sim.summary["identifier_switches"].get<int>() > 0);
  const double identified = sim.summary["identified_input_delay_s"].get<double>();
  CHECK(identified > 0.25);
  CHECK(loop.input_delay_s() == identified);
  // In double: the same samples and the same arithmetic, so the same switches (to rounding).
  CHECK(a.steer_rad < 1e-9);
  CHECK(a.lateral_m < 1e-9);
  CHECK(std::abs(a.rms_fw_m - a.rms_sim_m) < 1e-10);
}

}  // namespace almmpc
