// almmpc — what the subcommands share: the registry that RunSelected dispatches through, and the
// option groups and helpers of more than one subcommand (operating points, certification, schedules,
// solvers, simulation options, output files). Each subcommand is its own file, cli/<name>_command.cpp.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "offline/scenario/scenario.h"
#include "offline/tables/certify.h"
#include "offline/tables/table.h"
#include "online/schedule.h"
#include "sim/simulator.h"

namespace almmpc::cli {

/// The runner of each registered subcommand, by name (filled by the Register* functions).
std::map<std::string, std::function<int()>>& Runners();

/// Adds subcommand `name` to `app`: one `Command`, whose Bind(sub) binds its fields to the
/// subcommand's options, handed to `run` (registered in Runners() under the same name) once they
/// are parsed.
template <typename Command>
void AddSubcommand(CLI::App& app, const std::string& name, const std::string& about, int (*run)(const Command&)) {
  auto cmd = std::make_shared<Command>();
  cmd->Bind(app.add_subcommand(name, about));
  Runners()[name] = [cmd, run]() { return run(*cmd); };
}

/// The required input files, named alike by every subcommand: --config, a scenario, and --table.
void AddConfigOption(CLI::App* sub, std::string* config, const std::string& help = "scenario file (JSON)");
void AddTableOption(CLI::App* sub, std::string* table, const std::string& help = "table file");

/// Registration of each subcommand (one file each).
void RegisterLmi(CLI::App& app);
void RegisterGrid(CLI::App& app);
void RegisterMerge(CLI::App& app);
void RegisterCertify(CLI::App& app);
void RegisterCodegen(CLI::App& app);
void RegisterLookup(CLI::App& app);
void RegisterStep(CLI::App& app);
void RegisterSimulate(CLI::App& app);
void RegisterCompare(CLI::App& app);
void RegisterTune(CLI::App& app);

// --phi, --speed and --steer of lmi and lookup: an operating point, speed and steering defaulted.
struct PointFlags {
  double phi_rad = 0;
  std::optional<double> speed_mps;
  std::optional<double> steer_rad;
};

void AddPointOptions(CLI::App* sub, PointFlags* flags, const std::string& defaults);

/// Refuses an output file that cannot be written before any work is done (a grid can run for
/// minutes): its directory must exist and it must not be a directory itself.
void CheckOutputFile(const std::string& path);
/// The certification of a table as the commands print it.
nlohmann::json CertificationJson(const TableCertification& c);

// The certification options of grid, merge and certify.
struct CertifyFlags {
  int subdivisions = 4;
  std::string interp = "linear";
  std::string method = "auto";
  int max_depth = 12;
};

/// --subdivisions and --interp (with each command's help) and --method / --max-depth.
void AddCertifyOptions(CLI::App* sub, CertifyFlags* flags, const std::string& subdivisions_help,
                       const std::string& interp_help);
/// "auto" (nullopt), "proven" or "sampled"; throws InputError for --method.
std::optional<CertificationMethod> ParseCertificationMethod(const std::string& text);
CertifyOptions ParseCertifyFlags(const CertifyFlags& flags, int threads);
/// The hardware's thread count, at least 1.
int AllCores();

/// The schedule of step, simulate and compare: a table file, the generated table, or LMI (19)
/// solved online.
struct ScheduleChoice {
  std::optional<std::string> table;
  bool generated = false;
  bool online_lmi = false;
};
void AddScheduleOptions(CLI::App* sub, ScheduleChoice* choice, bool with_generated);
// Whether a table must cover the reference over [0, span_s] (CheckTableCoversReference). Plain
// fields, both always set: no optional for the compiler to think uninitialised.
struct CoverageCheck {
  bool check = false;
  double span_s = 0;
};
/// Throws InputError (naming `path`) when the table's (v_d, δ_d) domain misses the range the
/// reference takes over [0, duration_s] by more than the scenario's grid margins.
void CheckTableCoversReference(const Table& table, const Scenario& scenario, double duration_s,
                               const std::string& path);
/// The schedule of `choice` ("table", "generated" or "online-lmi" in *name); a table is checked
/// against the scenario, and against the reference's range when `coverage.check`.
std::unique_ptr<Schedule<double>> MakeSchedule(const Scenario& scenario, const ScheduleChoice& choice,
                                               std::string* name, CoverageCheck coverage = {});
/// The online LMI's failed lookups, if `schedule` is one: `online_lmi` in the summary (lookups,
/// failed_lookups, first_error), and one line on stderr when any failed. Each failed lookup was a
/// step with status schedule-unavailable and a zero correction.
void ReportOnlineLmi(const Schedule<double>& schedule, nlohmann::json* summary);

/// The solver choice on the command line: --solver and --alm-safeguard, each overriding the
/// scenario's `solver` and `alm.safeguard` when given.
struct SolverChoice {
  std::optional<std::string> solver;
  std::optional<std::string> alm_safeguard;
};

/// "a | b | c" of an enum's names.
template <std::size_t N>
std::string NamesText(const std::array<const char*, N>& names) {
  std::string text;
  for (const char* name : names) text += (text.empty() ? "" : " | ") + std::string(name);
  return text;
}
void AddSolverOptions(CLI::App* sub, SolverChoice* choice);
/// The scenario of --config with --alm-safeguard applied.
Scenario LoadScenarioWith(const std::string& config, const SolverChoice& choice);

/// The prediction on the command line (simulate, codegen): --horizon, --preview,
/// --quantizer-uncertainty and --prediction-step, each overriding the scenario's `horizon`,
/// `preview`, `quantizer.uncertainty` and `prediction_step` when given.
struct PredictionChoice {
  std::optional<int> horizon;
  std::optional<std::string> preview;
  std::optional<std::string> uncertainty;
  std::optional<int> prediction_step;
};
/// `horizon_rule`: what --horizon's help says about the horizons that run (simulate, codegen).
void AddPredictionOptions(CLI::App* sub, PredictionChoice* choice, const std::string& horizon_rule);
/// The choice applied to *scenario; --horizon within [1, max_horizon], else an InputError.
void ApplyPredictionChoice(const PredictionChoice& choice, int max_horizon, Scenario* scenario);

/// The simulation options of the scenario with --solver, --plant, --seed and --duration applied.
SimulationOptions OptionsFor(const Scenario& scenario, const std::optional<std::string>& solver,
                             const std::optional<std::string>& plant, const std::optional<std::uint64_t>& seed,
                             const std::optional<double>& duration);
/// Creates --out-dir (and its parents); throws InputError when it cannot.
void MakeOutDir(const std::string& dir);

}  // namespace almmpc::cli
