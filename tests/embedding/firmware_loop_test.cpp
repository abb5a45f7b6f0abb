// The firmware loop of examples/embedded/firmware_loop.h, on the headers `almmpc codegen` emits
// from configs/car-loop.json alone (table, controller configuration, route; float), run on the
// simulator's plant with the simulator's dropout sequence: it must do what `simulate --scalar
// float` does, to float's resolution.
#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "CarLoopFw.hpp"
#include "CarLoopFwController.hpp"
#include "CarLoopFwPath.hpp"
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
FirmwareRun RunFirmware(const Scenario& s, const SimulationOptions& o, long steps) {
  static example::FirmwareLoop<CarLoopFwController, CarLoopFwPath> loop;  // static: the table is large
  const ReferenceSample<double> start = s.Sample(0.0);
  const auto& e = o.initial_error;
  Plant plant(o.plant, s.vehicle, o.plant_params, start.x_m + e[0], start.y_m + e[1], start.heading_rad + e[2],
              start.speed_mps, start.steer_rad);
  FirmwareRun run;
  for (long k = 0; k < steps; ++k) {
    const bool measured = DropoutUniform(o.seed, static_cast<std::uint64_t>(k)) < s.success_probability;
    run.dropouts += measured ? 0 : 1;
    const auto command = loop.Step(k, static_cast<float>(plant.x_m()), static_cast<float>(plant.y_m()),
                                   static_cast<float>(plant.heading_rad()), measured);
    run.steer_rad.push_back(command.steer_rad);
    run.lateral_m.push_back(loop.LateralError(static_cast<float>(plant.x_m()), static_cast<float>(plant.y_m())));
    plant.Advance(command.speed_mps, command.steer_rad);
  }
  return run;
}

}  // namespace

TEST_CASE("the firmware loop on the generated headers does what simulate --scalar float does", "[embedding]") {
  const Scenario s = LoadScenario(ALMMPC_SOURCE_DIR "/configs/car-loop.json");
  const Table table = LoadTable(ALMMPC_FIRMWARE_TABLE);
  TableSchedule schedule(table);
  BasicTableSchedule<float> float_schedule(table);
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.plant = PlantKind::kKinematic;
  o.time_steps = false;
  o.scalar = ControllerScalar::kFloat;
  o.float_schedule = &float_schedule;
  const SimulationResult sim = Simulate(s, schedule, o);
  REQUIRE(sim.summary["end"] == "completed");
  const long steps = static_cast<long>(sim.trace.size());
  const FirmwareRun fw = RunFirmware(s, o, steps);
  CHECK(fw.dropouts > 0);  // γ̄ = 0.9: the predict rule ran
  double steer = 0, lateral = 0, rms_sim = 0, rms_fw = 0;
  for (long k = 0; k < steps; ++k) {
    const TraceRow& row = sim.trace[static_cast<std::size_t>(k)];
    steer = std::max(steer, std::abs(row.steer_rad - fw.steer_rad[static_cast<std::size_t>(k)]));
    lateral = std::max(lateral, std::abs(row.lateral_error_m - fw.lateral_m[static_cast<std::size_t>(k)]));
    rms_sim += row.lateral_error_m * row.lateral_error_m;
    rms_fw += fw.lateral_m[static_cast<std::size_t>(k)] * fw.lateral_m[static_cast<std::size_t>(k)];
  }
  rms_sim = std::sqrt(rms_sim / steps), rms_fw = std::sqrt(rms_fw / steps);
  WARN("firmware vs simulate --scalar float over " << steps << " steps: largest steering difference " << steer
                                                   << " rad, lateral " << lateral << " m; lateral RMS " << rms_fw
                                                   << " m vs " << rms_sim << " m");
  // Stated tolerance (docs/embedding.md): the firmware's reference and errors are computed in
  // float from float route samples (500 m of route: 3e-5 m resolution), the simulator's in double
  // and rounded: 3e-5 m of position times the controller's position gain (~7 rad/m) is 2e-4 rad.
  // Measured: 2.2e-4 rad of steering, 8.3e-5 m of lateral error, the RMS equal to 1e-7 m.
  CHECK(steer < 5e-4);
  CHECK(lateral < 1e-4);
  CHECK(std::abs(rms_fw - rms_sim) < 1e-5);
}

}  // namespace almmpc
