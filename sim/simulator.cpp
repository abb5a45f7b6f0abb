#include "sim/simulator.h"

#include <algorithm>
#include <array>
#include <optional>
#include <string>

#include "horizon/horizon_controller.h"
#include "offline/scenario/input_error.h"
#include "online/actuator.h"
#include "online/actuator_identifier.h"
#include "online/config_fields.h"
#include "online/controller.h"
#include "online/input_limits.h"
#include "sim/baselines.h"
#include "sim/closed_loop.h"

namespace almmpc {

namespace {

using closed_loop::SimulateWith;

// A baseline (sim/baselines.h) in the same loop, channel and limits as the MPC.
// `told`: the scenario the controller is built from (the limits it knows).
SimulationResult SimulateBaseline(const Scenario& s, const Scenario& told, Schedule<double>& schedule,
                                  const SimulationOptions& o) {
  const ControllerKind law = o.controller;
  const double span_s = s.EndTime_s() ? std::min(o.duration_s, *s.EndTime_s()) : o.duration_s;
  const BaselineGains& gains = o.baseline_gains;
  CheckBaselineGains(gains);
  BaselineController controller(law, told, schedule, span_s, gains);
  // The cost column: J of (18) for [u; 0; …] over the scenario's horizon.
  Eigen::VectorXd sequence = Eigen::VectorXd::Zero(kInputDim * std::max(1, s.horizon));
  SimulationResult r = SimulateWith(
      s, o,
      [&](const ReferenceSample<double>& ref, const StateVector<double>& x, bool ok, double previous_steer_rad, bool,
          const ReferenceSample<double>*) {
        const StepResult<2, double> step = controller.Step(ref, x, ok, previous_steer_rad);
        sequence.head<kInputDim>() = step.u;
        return step;
      },
      [&]() -> const Eigen::VectorXd& { return sequence; }, false);
  nlohmann::json g;
  if (law == ControllerKind::kPurePursuit)
    g = {{"lookahead_ratio_s", gains.pure_pursuit.lookahead_ratio_s},
         {"lookahead_min_m", gains.pure_pursuit.lookahead_min_m},
         {"lookahead_max_m", gains.pure_pursuit.lookahead_max_m}};
  if (law == ControllerKind::kStanley)
    g = {{"gain_per_s", gains.stanley.gain_per_s}, {"softening_speed_mps", gains.stanley.softening_speed_mps}};
  if (law == ControllerKind::kLqr) {
    const LqrWeights& w = gains.lqr_weights;
    g = {{"Q", w.Q(s.q1)},
         {"R", w.R(s.q2)},
         {"position_weight_scale", w.position_weight_scale},
         {"input_weight_scale", w.input_weight_scale}};
  }
  r.summary["baseline_gains"] = g;
  r.summary["dropout_rule"] = "hold the last command (v, delta)";
  return r;
}
}  // namespace

SolverKind ParseSolverKind(const std::string& text) {
  SolverKind kind{};
  if (EnumFromName(text, kSolverNames, &kind)) return kind;
  std::string names;  // for the message only
  for (const char* name : kSolverNames) names += (names.empty() ? "" : ", ") + std::string(name);
  throw InputError("--solver: \"" + text + "\" is not one of " + names);
}

SimulationOptions SimulationOptions::FromScenario(const Scenario& s) {
  SimulationOptions o;
  o.plant = s.simulation.plant;
  o.solver = s.solver;
  o.alm_safeguard = s.alm.safeguard;
  o.quantizer = s.simulation.quantizer;
  o.seed = s.simulation.seed;
  o.duration_s = s.DefaultDuration_s();
  o.stop_lateral_error_m = s.simulation.stop_lateral_error_m;
  o.initial_error = s.simulation.initial_error;
  o.plant_params = PlantParams::FromScenario(s);
  return o;
}

std::string PreviewHorizonsText() {
  std::string text;
  for (int h : kPreviewHorizons) text += (text.empty() ? "" : ", ") + std::to_string(h);
  return text;
}

double DropoutUniform(std::uint64_t seed, std::uint64_t k) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + (k + 1) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

SimulationResult Simulate(const Scenario& scenario, Schedule<double>& schedule, const SimulationOptions& options) {
  if (!DurationInRange(options.duration_s)) throw InputError(std::string("simulate: duration ") + kDurationRule + " s");
  // What the controller is told: the scenario, or the scenario without its limits (the actuator
  // and the counters keep them).
  Scenario unconstrained;
  if (!options.controller_knows_limits) {
    unconstrained = scenario;
    unconstrained.limits = InputLimits<double>{};
  }
  const Scenario& told = options.controller_knows_limits ? scenario : unconstrained;
  const ControllerConfig<double> config = ControllerConfigFromScenario(told, options.solver);
  if (!config.IsValid()) throw InputError("simulate: the scenario gives an invalid controller configuration");
  if (options.controller != ControllerKind::kMpc) {
    if (options.scalar != ControllerScalar::kDouble)
      throw InputError("--scalar: float runs the MPC only (the peer controllers run in double)");
    return SimulateBaseline(scenario, told, schedule, options);
  }
  if (!told.actuator.IsValid(told.vehicle.sample_time_s))
    throw InputError("vehicle.input_delay_s: more than " + std::to_string(kMaxDelaySamples) + " samples");
  const std::optional<std::array<double, 2>> delay_range = IdentifiedDelayRange(told);
  const bool has_actuator = told.actuator.Any() || delay_range.has_value();
  if (has_actuator && options.plant == PlantKind::kLinear)
    throw InputError(
        "vehicle.input_delay_s, vehicle.steer_time_constant_s: the controller's actuator model needs a physical "
        "plant (the linear plant is the error model (4), whose input acts at once)");
  if (config.observer.enabled && has_actuator)
    throw InputError("vehicle.slip_compensation: " + ToString(told.slip_compensation) +
                     " does not run with vehicle.input_delay_s or vehicle.steer_time_constant_s (measured: with "
                     "the actuator model it tracks worse than no compensation on the dynamic plant; use "
                     "feedforward, with the vehicle's tyre data, or none)");
  if (config.slip.enabled && options.plant == PlantKind::kLinear)
    throw InputError(
        "vehicle.slip_compensation: feedforward needs a physical plant (the linear plant is the "
        "kinematic error model, which has no slip)");
  // p = 1, 2 (the paper's): Controller<P>, fixed size, every solver. Other horizons:
  // HorizonController (dense below p = 16, sparse from 16), alm and newton, with the limits. Each fixed-size
  // instantiation costs tens of seconds of compile time, so no others are compiled here.
  using closed_loop::SimulateFixedHorizon;
  if (scenario.horizon == 1) return SimulateFixedHorizon<1>(scenario, schedule, options, config);
  if (scenario.horizon == 2) return SimulateFixedHorizon<2>(scenario, schedule, options, config);
  // The horizons of `preview` (Controller<P> in double, every solver and the limits): kPreviewHorizons.
  // The first of them (p = 5, the one a Cortex-M4F runs at 20 Hz: docs/performance.md) in float too, for the
  // float firmware's reference.
  static_assert(kPreviewHorizons.size() == 3, "one line per horizon of kPreviewHorizons");
  if (scenario.horizon == kPreviewHorizons[0])
    return SimulateFixedHorizon<kPreviewHorizons[0]>(scenario, schedule, options, config);
  if (options.scalar == ControllerScalar::kDouble) {
    if (scenario.horizon == kPreviewHorizons[1])
      return SimulateFixedHorizon<kPreviewHorizons[1]>(scenario, schedule, options, config);
    if (scenario.horizon == kPreviewHorizons[2])
      return SimulateFixedHorizon<kPreviewHorizons[2]>(scenario, schedule, options, config);
  }
  if (options.scalar != ControllerScalar::kDouble)
    throw InputError("--scalar: float runs on horizons 1, 2 and " + std::to_string(kPreviewHorizons[0]) +
                     " (the fixed-size controller); horizon is " + std::to_string(scenario.horizon));
  if (options.solver != SolverKind::kAlm && options.solver != SolverKind::kNewton)
    throw InputError("horizon: " + std::to_string(scenario.horizon) +
                     " runs only with the alm and newton solvers (got " + SolverName(options.solver) +
                     "); the other solvers are compiled for horizons 1, 2, " + PreviewHorizonsText());
  if (config.observer.enabled) {  // the observer runs on the fixed-size controller only
    throw InputError("vehicle.slip_compensation: " + ToString(scenario.slip_compensation) + " runs on horizons 1, 2, " +
                     PreviewHorizonsText() + " (the fixed-size controller); horizon is " +
                     std::to_string(scenario.horizon));
  }
  HorizonController controller(config, schedule, scenario.horizon);
  ActuatorPredictor<double> predictor(scenario.actuator, scenario.vehicle);
  if (!controller.ok()) {
    throw InputError("horizon: " + std::to_string(scenario.horizon) + ": the runtime-horizon controller refuses it (" +
                     HorizonControllerStatusName(controller.status()) + ")");
  }
  return SimulateWith(
      scenario, options,
      [&](const auto& ref, const auto& x, bool ok, double previous_steer_rad, bool,
          const ReferenceSample<double>* ahead) { return controller.Step(ref, x, ok, previous_steer_rad, ahead); },
      [&]() -> const Eigen::VectorXd& { return controller.Sequence(); }, true, &predictor, config.slip,
      scenario.dropout_rule);
}

}  // namespace almmpc
