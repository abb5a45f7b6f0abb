// almmpc simulate — Closed-loop simulation; writes trace.csv, summary.json, figure.png (the subcommand's options and runner; shared pieces in cli/command_support.h).
#include "cli/command_support.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/tables/table_schedule.h"
#include "sim/plot.h"
#include "sim/run_summary.h"
#include "sim/simulator.h"

namespace almmpc::cli {
namespace {

struct SimulateCommand {
  std::string config;
  ScheduleChoice schedule;
  SolverChoice solver;
  std::optional<std::string> plant;
  std::string controller = "mpc";
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;
  std::string out_dir;
  bool no_plot = false;
  bool allow_outside_table = false;
  bool allow_failure = false;
  std::optional<double> channel_success_probability;
  std::vector<std::string> gains;
  std::optional<std::string> slip_compensation;
  std::optional<double> observer_time_constant_s;
  std::optional<std::string> observer_model;
  std::optional<std::string> reference_input;
  std::optional<std::string> reference_index;
  std::optional<std::string> actuator;
  std::optional<std::string> plant_actuator;
  std::optional<std::string> delay_range;
  std::optional<std::string> dropout_rule;
  PredictionChoice prediction;
  std::string scalar = "double";

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    AddScheduleOptions(sub, &schedule, true);
    AddSolverOptions(sub, &solver);
    sub->add_option("--plant", plant, "linear | kinematic | dynamic (default: scenario's)");
    sub->add_option("--controller", controller,
                    "mpc | pure-pursuit | stanley | lqr (default mpc; the baselines ignore --solver)");
    sub->add_option("--seed", seed, "dropout sequence seed (default: scenario's)");
    sub->add_option("--duration", duration_s, "simulated time in s (default: scenario's)");
    sub->add_option("--out-dir", out_dir, "output directory")->required();
    sub->add_flag("--no-plot", no_plot, "skip the figure (gnuplot)");
    sub->add_flag("--allow-outside-table", allow_outside_table,
                  "run with a table whose domain misses the reference (lookups clamp to its edge; counted in "
                  "clamped_lookups)");
    sub->add_flag("--allow-failure", allow_failure,
                  "exit 0 when the run failed (aborted, or behind the reference at the end); the default exits 6");
    // The channel apart from the design, and the baselines' gains (bench/tracking, bench/tune).
    sub->add_option("--success-probability", channel_success_probability,
                    "the channel's P(measurement arrives) in [0, 1] (1: no dropouts); the table and the controller "
                    "keep the scenario's design value");
    sub->add_option("--slip-compensation", slip_compensation,
                    "none | feedforward | observer | feedforward+observer: the mpc's vehicle.slip_compensation "
                    "(default: scenario's)");
    sub->add_option("--observer-time-constant", observer_time_constant_s,
                    "the slip observer's time constant in s, vehicle.observer_time_constant_s (default: scenario's)");
    sub->add_option("--observer-model", observer_model,
                    "constant | lateral-acceleration: the slip observer's disturbance model, vehicle.observer_model "
                    "(default: scenario's)");
    sub->add_option("--reference-input", reference_input,
                    "sample | interval: the scenario's reference_input (default: scenario's)");
    sub->add_option("--reference-index", reference_index,
                    "time | arc: the scenario's reference_index, the reference at the time or at the vehicle's foot "
                    "on the track (default: scenario's)");
    sub->add_option("--actuator", actuator,
                    "DELAY,TAU: the car's input delay and steering time constant in s, the scenario's "
                    "vehicle.input_delay_s and vehicle.steer_time_constant_s (the mpc compensates them; the plant has "
                    "them unless --plant-actuator)");
    sub->add_option("--plant-actuator", plant_actuator,
                    "DELAY,TAU: the plant's own, simulation.input_delay_s and simulation.steer_time_constant_s (a "
                    "mismatch test)");
    sub->add_option("--delay-range", delay_range,
                    "LOW,HIGH: the range in s the car's input delay is known to lie in, vehicle.input_delay_range_s "
                    "(the mpc identifies the delay within it, starting from the told one; default [0.5, 1.5] x the "
                    "told delay); none: the told delay alone, not identified");
    sub->add_option(
        "--dropout-rule", dropout_rule,
        "zero | predict | plan: the mpc's dropout.rule on a lost measurement (default: scenario's, else zero, "
        "the paper's)");
    AddPredictionOptions(sub, &prediction, "preview runs on 1, 2, " + PreviewHorizonsText());
    sub->add_option("--scalar", scalar,
                    "double | float: the mpc's scalar type (float: as the firmware of codegen --scalar float runs it, "
                    "with the table's float lookup)");
    sub->add_option("--gain", gains, "a baseline gain NAME=VALUE (repeatable; docs/benchmark.md lists the names)");
  }
};

// "D,TAU" of --actuator and --plant-actuator: the input delay and the steering time constant, s.
ActuatorModel<double> ParseActuator(const std::string& flag, const std::string& text, double sample_time_s) {
  ActuatorModel<double> m;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf%c", &m.input_delay_s, &m.steer_time_constant_s, &tail) != 2 ||
      !m.IsValid(sample_time_s) || m.input_delay_s > kMaxInputDelaySeconds) {
    char bounds[160];
    std::snprintf(bounds, sizeof bounds,
                  "the delay in [0, %g] s (at most %d samples) and the steering time constant in [0, %g] s",
                  kMaxInputDelaySeconds, kMaxDelaySamples, kMaxSteerTimeConstantSeconds);
    throw InputError(flag + ": \"" + text + "\" is not DELAY,TAU with " + bounds);
  }
  return m;
}

// The scenario with the command's overrides of its controller, reference input and actuators.
Scenario ScenarioFor(const SimulateCommand& cmd) {
  Scenario s = LoadScenarioWith(cmd.config, cmd.solver);
  if (cmd.slip_compensation) s.slip_compensation = ParseSlipCompensation(*cmd.slip_compensation);
  if (cmd.observer_time_constant_s) {
    const double tau = *cmd.observer_time_constant_s;
    if (!(tau > 0 && tau <= ObserverSettings<double>::kMaxTimeConstantS))
      throw InputError("--observer-time-constant: must be > 0 and <= " +
                       std::to_string(static_cast<int>(ObserverSettings<double>::kMaxTimeConstantS)) + " s");
    s.observer_time_constant_s = tau;
  }
  if (cmd.observer_model) {
    if (*cmd.observer_model != "constant" && *cmd.observer_model != "lateral-acceleration")
      throw InputError("--observer-model: must be constant or lateral-acceleration (got \"" + *cmd.observer_model +
                       "\")");
    s.observer_lateral_accel = *cmd.observer_model == "lateral-acceleration";
  }
  if (cmd.reference_input) s.reference_input = ParseReferenceInput(*cmd.reference_input);
  if (cmd.reference_index) s.reference_index = ParseReferenceIndex(*cmd.reference_index, "--reference-index");
  if (cmd.dropout_rule) s.dropout_rule = ParseDropoutRule(*cmd.dropout_rule, "--dropout-rule");
  ApplyPredictionChoice(cmd.prediction, kMaxHorizon, &s);
  if (cmd.actuator) s.actuator = ParseActuator("--actuator", *cmd.actuator, s.vehicle.sample_time_s);
  if (cmd.delay_range) {
    double low = 0, high = 0;
    char tail = 0;
    if (*cmd.delay_range == "none") {
      // The told delay alone: [d, d] (after --actuator).
      s.input_delay_range_s = std::array<double, 2>{s.actuator.input_delay_s, s.actuator.input_delay_s};
    } else if (std::sscanf(cmd.delay_range->c_str(), "%lf,%lf%c", &low, &high, &tail) != 2 || !(low >= 0) ||
               !(low < high) || !(high <= kMaxInputDelaySeconds)) {
      throw InputError("--delay-range: \"" + *cmd.delay_range + "\" is not LOW,HIGH with 0 <= LOW < HIGH <= " +
                       std::to_string(static_cast<int>(kMaxInputDelaySeconds)) + " s, or none");
    } else {
      s.input_delay_range_s = std::array<double, 2>{low, high};
    }
  }
  if (s.input_delay_range_s && !((*s.input_delay_range_s)[0] <= s.actuator.input_delay_s &&
                                 s.actuator.input_delay_s <= (*s.input_delay_range_s)[1]))
    throw InputError("--delay-range, --actuator: the delay range must hold the told delay (vehicle.input_delay_s)");
  if (cmd.plant_actuator) {
    const ActuatorModel<double> m = ParseActuator("--plant-actuator", *cmd.plant_actuator, s.vehicle.sample_time_s);
    s.simulation.input_delay_s = m.input_delay_s;
    s.simulation.steer_time_constant_s = m.steer_time_constant_s;
  }
  return s;
}

// The run's options: the scenario's, with the command's plant, controller, channel and gains.
SimulationOptions SimulationOptionsFor(const SimulateCommand& cmd, const Scenario& scenario) {
  SimulationOptions o = OptionsFor(scenario, cmd.solver.solver, cmd.plant, cmd.seed, cmd.duration_s);
  o.controller = ParseControllerKind(cmd.controller);
  if (const auto& p = cmd.channel_success_probability) {
    if (!(std::isfinite(*p) && *p >= 0 && *p <= 1)) throw InputError("--success-probability: must be in [0, 1]");
    o.channel_success_probability = *p;
  }
  for (const std::string& g : cmd.gains) SetBaselineGain(g, &o.baseline_gains);
  CheckBaselineGains(o.baseline_gains);
  if (!EnumFromName(cmd.scalar, kControllerScalarNames, &o.scalar))
    throw InputError("--scalar: \"" + cmd.scalar + "\" is not one of " + NamesText(kControllerScalarNames));
  if (!cmd.gains.empty() && o.controller == ControllerKind::kMpc)
    throw InputError("--gain: sets a baseline's gains; the mpc's are the scenario's weights");
  return o;
}

int RunSimulate(const SimulateCommand& cmd) {
  const Scenario scenario = ScenarioFor(cmd);
  const SimulationOptions options = SimulationOptionsFor(cmd, scenario);
  std::string name;
  const CoverageCheck coverage{!cmd.allow_outside_table, options.duration_s};
  auto schedule = MakeSchedule(scenario, cmd.schedule, &name, coverage);
  MakeOutDir(cmd.out_dir);
  // A float run of a table file reads the table's float lookup, the generated float header's.
  std::optional<BasicTableSchedule<float>> float_table;
  SimulationOptions run = options;
  if (const auto* table = dynamic_cast<const TableSchedule*>(schedule.get());
      table != nullptr && options.scalar == ControllerScalar::kFloat) {
    float_table.emplace(table->table(), table->interpolation(), true);
    run.float_schedule = &*float_table;
  }
  const SimulationResult r = Simulate(scenario, *schedule, run);
  nlohmann::json summary = r.summary;
  summary["schedule"] = name;
  summary["scenario"] = scenario.name;
  summary["reference_input"] = ToString(scenario.reference_input);
  summary["reference_index"] = ToString(scenario.reference_index);
  summary["horizon"] = scenario.horizon;
  summary["preview"] = scenario.preview;
  if (scenario.preview) summary["prediction_step"] = scenario.prediction_step;
  summary["quantizer_uncertainty"] = scenario.first_input_uncertainty ? "first" : "sequence";
  if (scenario.join_distance_m > 0) summary["join_distance_m"] = scenario.join_distance_m;
  summary["slip_compensation"] =
      ToString(options.controller == ControllerKind::kMpc ? scenario.slip_compensation : SlipCompensation::kNone);
  const bool compensates = options.controller == ControllerKind::kMpc;
  summary["controller_actuator"] = {
      {"input_delay_s", compensates ? scenario.actuator.input_delay_s : 0.0},
      {"steer_time_constant_s", compensates ? scenario.actuator.steer_time_constant_s : 0.0}};
  if (const auto range = IdentifiedDelayRange(scenario); compensates && range)
    summary["controller_actuator"]["input_delay_range_s"] = *range;
  ReportOnlineLmi(*schedule, &summary);
  WriteFileAtomically((std::filesystem::path(cmd.out_dir) / "trace.csv").string(), TraceCsv(r.trace));
  if (!cmd.no_plot) {
    summary["figures"] = PlotSimulation(
        r, cmd.out_dir,
        scenario.name + " (" + name + ", " +
            (options.controller == ControllerKind::kMpc ? std::string(SolverName(options.solver))
                                                        : std::string(ControllerName(options.controller))) +
            ")",
        scenario.vehicle.wheelbase_m);
  }
  WriteFileAtomically((std::filesystem::path(cmd.out_dir) / "summary.json").string(), summary.dump(2) + "\n");
  std::cout << summary.dump(2) << "\n";
  for (const std::string& w : RunWarnings(summary)) std::cerr << "almmpc: simulate: warning: " << w << "\n";
  if (!summary["failed"].get<bool>()) return kExitOk;
  std::cerr << "almmpc: simulate: the run failed (" << summary["end"].get<std::string>() << "): "
            << (summary["aborted"].is_object()
                    ? summary["aborted"]["reason"].get<std::string>() +
                          " at t = " + std::to_string(summary["aborted"]["t_s"].get<double>()) + " s"
                    : "the vehicle did not reach the track's end or a lap within the run's duration")
            << (cmd.allow_failure ? " (--allow-failure: exit 0)" : "") << "\n";
  return cmd.allow_failure ? kExitOk : kExitRunFailed;
}

}  // namespace

void RegisterSimulate(CLI::App& app) {
  AddSubcommand<SimulateCommand>(app, "simulate", "Closed-loop simulation; writes trace.csv, summary.json, figure.png",
                                 RunSimulate);
}

}  // namespace almmpc::cli
