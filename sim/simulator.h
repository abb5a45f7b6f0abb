// almmpc — closed-loop simulation: reference, plant (linear error model (4), or a physical
// plant: the kinematic bicycle (1) or a dynamic bicycle, sim/plant.h), measurement dropouts
// γ(k), quantiser, any schedule and any solver.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/scenario/scenario.h"
#include "online/controller.h"
#include "online/schedule.h"
#include "online/solver_result.h"
#include "sim/baselines.h"
#include "sim/plant.h"
#include "sim/trace.h"

namespace almmpc {

/// The solver of a name in kSolverNames (online/solver_result.h); throws InputError for --solver.
SolverKind ParseSolverKind(const std::string& text);

/// The scalar type the MPC runs in: double (the default), or float as firmware runs it.
enum class ControllerScalar : std::uint8_t { kDouble = 0, kFloat = 1 };
inline constexpr std::array<const char*, 2> kControllerScalarNames{"double", "float"};

struct SimulationOptions {
  ControllerKind controller = ControllerKind::kMpc;
  SolverKind solver = SolverKind::kAlm;  ///< the MPC's solver (ignored by the baselines)
  /// The scenario's alm.safeguard, as reported in the summary (the controller reads the scenario's).
  AlmSafeguard alm_safeguard = AlmSafeguard::kNone;
  PlantKind plant = PlantKind::kLinear;
  PlantParams plant_params;  ///< lag, delay, sub-steps, dynamic data (kinematic and dynamic plants)
  QuantizerKind quantizer = QuantizerKind::kSynthetic;
  std::uint64_t seed = 1;
  double duration_s = 15.0;
  std::array<double, 3> initial_error{-0.1, -0.2, 0.2};
  /// Settling: the error stays within these from some time on.
  double settle_position_m = 0.01;
  double settle_heading_rad = 0.02;
  /// Stop condition (as path trackers have): the run ends, aborted, when the lateral error to the
  /// track exceeds this (the scenario's simulation.stop_lateral_error_m) or the state is no
  /// longer finite.
  double stop_lateral_error_m = 5.0;
  bool time_steps = true;  ///< measure each Step's wall time (off for bit-reproducibility tests)
  /// The channel's P(γ(k) = 1) when it differs from the design's γ̄ (the scenario's, which the
  /// table and the controller use); in [0, 1], 1: no dropouts. Unset: the scenario's γ̄.
  std::optional<double> channel_success_probability;
  BaselineGains baseline_gains;  ///< the baselines' gains (defaults and sources: docs/benchmark.md)
  /// The controller is built with the scenario's limits (true), or without them (false: it runs
  /// unconstrained while the actuator keeps the box; what the violation counters then see).
  bool controller_knows_limits = true;
  /// The MPC's scalar (`simulate --scalar`). In float, Controller<P, float> steps on the samples
  /// and errors rounded to float, with the scenario's configuration rounded field by field
  /// (CastConfig), and its result is widened for the plant; the plant, the reference and the
  /// actuator predictor stay in double. Horizons 1 and 2 only.
  ControllerScalar scalar = ControllerScalar::kDouble;
  /// The float run's schedule: the float lookup of the same table (BasicTableSchedule<float>, what
  /// the generated float header computes). Null: the double schedule's entries rounded to float.
  Schedule<float>* float_schedule = nullptr;

  static SimulationOptions FromScenario(const Scenario& scenario);
};

/// The horizons besides 1 and 2 compiled for Controller<P> (double): the scenario's `preview`
/// runs on these (and on 1 and 2), with every solver and the limits. Each fixed-size
/// instantiation costs tens of seconds of compile time.
inline constexpr std::array<int, 3> kPreviewHorizons{5, 10, 20};
/// "5, 10, 20": kPreviewHorizons for messages and docs.
std::string PreviewHorizonsText();

/// The summary's `end`: "completed" (a lap of a closed track, an open path's end), "aborted" (a
/// stop condition), "behind" (the duration covered the track but the vehicle did not reach its
/// end or a lap) or "duration" (the run was shorter than the track); `failed` is aborted or behind.
/// Runs the closed loop for the scenario's horizon: 1, 2 and kPreviewHorizons on Controller<P>
/// (every solver, input limits, `preview`; float on 1 and 2 only); any other horizon in
/// [1, kMaxHorizon] on HorizonController (the alm solver only, no input limits, no preview).
/// Throws InputError for another solver, limits or preview at such a horizon, and for a duration
/// outside (0, kMaxDurationS]. Deterministic for a given seed.
SimulationResult Simulate(const Scenario& scenario, Schedule<double>& schedule, const SimulationOptions& options);

/// The uniform [0, 1) variate of the dropout sequence: splitmix64, portable across compilers.
double DropoutUniform(std::uint64_t seed, std::uint64_t k);

}  // namespace almmpc
