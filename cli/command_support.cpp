#include "cli/command_support.h"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "Example1CircleTable.hpp"
#include "Example2FigureEightTable.hpp"
#include "offline/lmi/lmi_solver.h"
#include "offline/lmi/online_lmi_schedule.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/scenario/scenario.h"
#include "offline/tables/certify.h"
#include "offline/tables/scenario_lmi.h"
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"
#include "online/generated_schedule.h"
#include "sim/simulator.h"

namespace almmpc::cli {

std::map<std::string, std::function<int()>>& Runners() {
  static std::map<std::string, std::function<int()>> runners;
  return runners;
}

void AddConfigOption(CLI::App* sub, std::string* config, const std::string& help) {
  sub->add_option("--config", *config, help)->required();
}

void AddTableOption(CLI::App* sub, std::string* table, const std::string& help) {
  sub->add_option("--table", *table, help)->required();
}

void AddPointOptions(CLI::App* sub, PointFlags* flags, const std::string& defaults) {
  sub->add_option("--phi", flags->phi_rad, "reference heading φ_d in rad (default 0)");
  sub->add_option("--speed", flags->speed_mps, "reference speed v_d in m/s (default: " + defaults + ")");
  sub->add_option("--steer", flags->steer_rad, "reference steering δ_d in rad (default: " + defaults + ")");
}

// Refuses an output file that cannot be written before any work is done (a grid can run for
// minutes): its directory must exist and it must not be a directory itself.
void CheckOutputFile(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent)) {
    throw InputError("--out: " + path + ": directory " + parent.string() + " does not exist");
  }
  if (std::filesystem::is_directory(path)) throw InputError("--out: " + path + " is a directory");
}

nlohmann::json CertificationJson(const TableCertification& c) {
  nlohmann::json j = {
      {"certified", c.certified},
      {"method", ToString(c.method)},
      {"worst_max_eig", c.worst_max_eig},
      {"worst_at",
       {{"phi_rad", c.worst_at.heading_rad}, {"speed_mps", c.worst_at.speed_mps}, {"steer_rad", c.worst_at.steer_rad}}},
      {"subdivisions", c.subdivisions},
      {"interp", ToString(c.interpolation)}};
  if (c.method == CertificationMethod::kSampled) {
    j["checked_points"] = c.checked_points;
  } else {
    j["bound"] = c.worst_max_eig;  // proven: an upper bound on λ_max over every cell
    j["worst_cell"] = c.worst_cell;
    j["max_depth"] = c.max_depth;
    j["undecided_cells"] = c.undecided_cells;
    if (c.counterexample) {
      j["counterexample"] = {{"phi_rad", c.counterexample->heading_rad},
                             {"speed_mps", c.counterexample->speed_mps},
                             {"steer_rad", c.counterexample->steer_rad},
                             {"max_eig", c.counterexample_max_eig}};
    }
  }
  return j;
}

// --subdivisions and --interp (with each command's help) and --method / --max-depth.
void AddCertifyOptions(CLI::App* sub, CertifyFlags* flags, const std::string& subdivisions_help,
                       const std::string& interp_help) {
  sub->add_option("--subdivisions", flags->subdivisions, subdivisions_help);
  sub->add_option("--interp", flags->interp, interp_help);
  sub->add_option("--method", flags->method,
                  "certification: auto (proven for a reduced table with linear interpolation, else sampled) | proven | "
                  "sampled (default auto)");
  sub->add_option("--max-depth", flags->max_depth, "proven: bisection levels per cell axis (default 12)");
}

std::optional<CertificationMethod> ParseCertificationMethod(const std::string& text) {
  if (text == "auto") return std::nullopt;
  if (text == "proven") return CertificationMethod::kProven;
  if (text == "sampled") return CertificationMethod::kSampled;
  throw InputError("--method: \"" + text + "\" is not one of \"auto\", \"proven\", \"sampled\"");
}

CertifyOptions ParseCertifyFlags(const CertifyFlags& flags, int threads) {
  CertifyOptions options;
  options.subdivisions = flags.subdivisions;
  options.interpolation = ParseInterpolation(flags.interp);
  options.threads = threads;
  options.method = ParseCertificationMethod(flags.method);
  options.max_depth = flags.max_depth;
  return options;
}

int AllCores() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

void AddScheduleOptions(CLI::App* sub, ScheduleChoice* choice, bool with_generated) {
  auto* t = sub->add_option("--table", choice->table, "certified table file (almmpc grid)");
  if (with_generated) {
    auto* g = sub->add_flag("--generated", choice->generated, "the generated table compiled into almmpc (generated/)");
    g->excludes(t);
  }
  auto* o = sub->add_flag("--online-lmi", choice->online_lmi, "solve LMI (19) at every step (the paper's way)");
  o->excludes(t);
}

namespace {

template <typename Generated>
bool GeneratedMatches(const Scenario& s) {
  return Fnv1a64Hex(LmiParametersJson(s).dump()) == Generated::kScenarioHash;
}

}  // namespace

// A table whose (v_d, δ_d) domain misses the range the reference takes over the run by more than
// the scenario's grid margins is refused: most lookups would be clamped to its edge, where the
// certificate says nothing about the operating point.
void CheckTableCoversReference(const Table& table, const Scenario& scenario, double duration_s,
                               const std::string& path) {
  const ReferenceRange range = scenario.Range(duration_s);
  const double dv = scenario.grid.speed_margin_mps, dd = scenario.grid.steer_margin_rad;
  const bool speed_ok = range.speed_min_mps >= table.speed.min - dv && range.speed_max_mps <= table.speed.max + dv;
  const bool steer_ok = range.steer_min_rad >= table.steer.min - dd && range.steer_max_rad <= table.steer.max + dd;
  if (speed_ok && steer_ok) return;
  char text[512];
  std::snprintf(text, sizeof text,
                "%s: the table's domain (v_d in [%.4g, %.4g] m/s, delta_d in [%.4g, %.4g] rad) misses the reference's "
                "(v_d in [%.4g, %.4g], delta_d in [%.4g, %.4g]) by more than the grid margins (%.3g m/s, %.3g rad); "
                "regrid with \"axes\": \"from-reference\" or pass --allow-outside-table",
                path.c_str(), table.speed.min, table.speed.max, table.steer.min, table.steer.max, range.speed_min_mps,
                range.speed_max_mps, range.steer_min_rad, range.steer_max_rad, dv, dd);
  throw InputError(text);
}

std::unique_ptr<Schedule<double>> MakeSchedule(const Scenario& scenario, const ScheduleChoice& choice,
                                               std::string* name, CoverageCheck coverage) {
  if (choice.table) {
    Table table = LoadTable(*choice.table);
    CheckTableMatchesScenario(table, scenario, *choice.table);
    if (coverage.check) CheckTableCoversReference(table, scenario, coverage.span_s, *choice.table);
    *name = "table";
    return std::make_unique<TableSchedule>(std::move(table));
  }
  if (choice.generated) {
    *name = "generated";
    if (GeneratedMatches<Example1CircleTable>(scenario))
      return std::make_unique<GeneratedSchedule<Example1CircleTable>>();
    if (GeneratedMatches<Example2FigureEightTable>(scenario)) {
      return std::make_unique<GeneratedSchedule<Example2FigureEightTable>>();
    }
    throw InputError("--generated: no generated table in this build was solved for this scenario's LMI parameters");
  }
  *name = "online-lmi";
  LmiOptions options;
  options.objective = scenario.lmi.objective;
  options.margin = scenario.lmi.margin;
  return std::make_unique<OnlineLmiSchedule>(LmiParametersFromScenario(scenario), options);
}

/// The online LMI's failed lookups, if `schedule` is one: `online_lmi` in the summary (lookups,
/// failed_lookups, first_error), and one line on stderr when any failed. Each failed lookup was a
/// step with status schedule-unavailable and a zero correction.
void ReportOnlineLmi(const Schedule<double>& schedule, nlohmann::json* summary) {
  const auto* online = dynamic_cast<const OnlineLmiSchedule*>(&schedule);
  if (!online) return;
  (*summary)["online_lmi"] = {{"lookups", online->lookups()},
                              {"failed_lookups", online->failed_lookups()},
                              {"first_error", online->first_error()}};
  if (online->failed_lookups() > 0) {
    std::cerr << "almmpc: online LMI: " << online->failed_lookups() << " of " << online->lookups()
              << " lookups failed (each such step applied a zero correction, status schedule-unavailable); first: "
              << online->first_error() << "\n";
  }
}

void AddSolverOptions(CLI::App* sub, SolverChoice* choice) {
  sub->add_option("--solver", choice->solver, NamesText(kSolverNames) + " (default: the scenario's solver, else alm)");
  sub->add_option("--alm-safeguard", choice->alm_safeguard,
                  NamesText(kAlmSafeguardNames) +
                      ": Algorithm 1's multiplier safeguard (default: the scenario's "
                      "alm.safeguard, else none, the paper's)");
}

/// The scenario of --config with --alm-safeguard applied.
Scenario LoadScenarioWith(const std::string& config, const SolverChoice& choice) {
  Scenario scenario = LoadScenario(config);
  if (choice.alm_safeguard && !EnumFromName(*choice.alm_safeguard, kAlmSafeguardNames, &scenario.alm.safeguard))
    throw InputError("--alm-safeguard: \"" + *choice.alm_safeguard + "\" is not one of " +
                     NamesText(kAlmSafeguardNames));
  return scenario;
}

void AddPredictionOptions(CLI::App* sub, PredictionChoice* choice, const std::string& horizon_rule) {
  sub->add_option("--horizon", choice->horizon,
                  "the mpc's horizon p in steps, the scenario's horizon (default: scenario's; " + horizon_rule + ")");
  sub->add_option("--preview", choice->preview,
                  "on | off: the scenario's preview, the prediction along the path (on) or at the held operating "
                  "point (off, the paper's) (default: scenario's)");
  sub->add_option("--quantizer-uncertainty", choice->uncertainty,
                  "sequence | first: the scenario's quantizer.uncertainty, the min-max against every input's "
                  "quantisation (sequence, the paper's (26)) or the transmitted first input's (default: scenario's)");
  sub->add_option("--prediction-step", choice->prediction_step,
                  "m: with preview, the stages after the first last m samples (the scenario's prediction_step; "
                  "default: scenario's)");
}

void ApplyPredictionChoice(const PredictionChoice& choice, int max_horizon, Scenario* scenario) {
  if (choice.horizon) {
    if (*choice.horizon < 1 || *choice.horizon > max_horizon)
      throw InputError("--horizon: must be in [1, " + std::to_string(max_horizon) + "]");
    scenario->horizon = *choice.horizon;
  }
  if (choice.preview) {
    if (*choice.preview != "on" && *choice.preview != "off")
      throw InputError("--preview: \"" + *choice.preview + "\" is not on or off");
    scenario->preview = *choice.preview == "on";
  }
  if (choice.uncertainty) {
    if (*choice.uncertainty != "sequence" && *choice.uncertainty != "first")
      throw InputError("--quantizer-uncertainty: \"" + *choice.uncertainty + "\" is not sequence or first");
    scenario->first_input_uncertainty = *choice.uncertainty == "first";
  }
  if (choice.prediction_step) {
    if (*choice.prediction_step < 1 || *choice.prediction_step > kMaxPredictionStep)
      throw InputError("--prediction-step: must be in [1, " + std::to_string(kMaxPredictionStep) + "]");
    scenario->prediction_step = *choice.prediction_step;
  }
  if (scenario->prediction_step > 1 && !scenario->preview)
    throw InputError((choice.prediction_step ? "--prediction-step: " : "prediction_step: ") +
                     std::to_string(scenario->prediction_step) + " needs preview on");
}

SimulationOptions OptionsFor(const Scenario& scenario, const std::optional<std::string>& solver,
                             const std::optional<std::string>& plant, const std::optional<std::uint64_t>& seed,
                             const std::optional<double>& duration) {
  SimulationOptions o = SimulationOptions::FromScenario(scenario);
  if (solver) o.solver = ParseSolverKind(*solver);
  if (plant) o.plant = ParsePlantKind(*plant, "--plant");
  if (seed) o.seed = *seed;
  if (duration) {
    if (!DurationInRange(*duration)) throw InputError(std::string("--duration: ") + kDurationRule + " s");
    o.duration_s = *duration;
  }
  return o;
}

void MakeOutDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) throw InputError("--out-dir: cannot create " + dir);
}

}  // namespace almmpc::cli
