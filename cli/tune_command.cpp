// almmpc tune — bench/tune's tuning pass on the user's own scenario: the MPC's weights (a table per
// candidate) and the peers' gains, on the tuning seeds and plants; writes the chosen weights into a
// copy of the scenario (the subcommand's options and runner; the pass itself in cli/tune.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/command_support.h"
#include "cli/exit_codes.h"
#include "cli/tune.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/scenario/json_reader.h"
#include "offline/tables/table_schedule.h"

namespace almmpc::cli {
namespace {

struct TuneCommand {
  std::string config;
  std::string out;
  std::optional<std::string> gains_out;
  std::string seeds = "101,102,103";
  std::string plants = "kinematic,dynamic";
  std::string controllers = "mpc,pure-pursuit,stanley,lqr";
  std::optional<double> duration_s;
  int threads = AllCores();

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    sub->add_option("--out", out, "the tuned copy of the scenario (its weights the MPC's pick; written atomically)")
        ->required();
    sub->add_option("--gains-out", gains_out, "the picks as JSON, in the format of bench/tuned-gains.json");
    sub->add_option("--seeds", seeds, "tuning seeds, comma-separated (default 101,102,103)");
    sub->add_option("--plants", plants,
                    "plants, comma-separated: linear | kinematic | dynamic (default kinematic,dynamic)");
    sub->add_option("--controllers", controllers,
                    "controllers to tune, comma-separated: mpc | pure-pursuit | stanley | lqr (default all)");
    sub->add_option("--duration", duration_s, "simulated time of each run in s (default: the scenario's)");
    sub->add_option("--threads", threads, "worker processes of each table's grid (default: number of cores)");
  }
};

// The items of a comma-separated flag; refuses an empty list or item.
std::vector<std::string> ListItems(const std::string& flag, const std::string& text) {
  std::vector<std::string> items;
  std::istringstream in(text);
  for (std::string item; std::getline(in, item, ',');) items.push_back(item);
  if (items.empty() || (!text.empty() && text.back() == ',') ||
      std::find(items.begin(), items.end(), "") != items.end())
    throw InputError(flag + ": \"" + text + "\" must be a comma-separated list with no empty item");
  return items;
}

std::vector<std::uint64_t> ParseSeeds(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  for (const std::string& item : ListItems("--seeds", text)) {
    if (item.find_first_not_of("0123456789") != std::string::npos || item.size() > 19)
      throw InputError("--seeds: \"" + item + "\" is not a non-negative integer");
    seeds.push_back(std::stoull(item));
  }
  return seeds;
}

std::vector<PlantKind> ParsePlants(const std::string& text) {
  std::vector<PlantKind> plants;
  for (const std::string& item : ListItems("--plants", text)) plants.push_back(ParsePlantKind(item, "--plants"));
  return plants;
}

std::vector<ControllerKind> ParseControllers(const std::string& text) {
  std::vector<ControllerKind> controllers;
  for (const std::string& item : ListItems("--controllers", text))
    controllers.push_back(ParseControllerKind(item, "--controllers"));
  return controllers;
}

// What the pass needs besides the candidates, fixed before any work.
struct TunePass {
  Scenario scenario;
  nlohmann::ordered_json document;  ///< the scenario file as written, key order kept
  TuneRuns runs;
  std::vector<ControllerKind> controllers;
  GridOptions grid;
  CertifyOptions certify;
};

TunePass PassFor(const TuneCommand& cmd) {
  TunePass pass;
  pass.scenario = LoadScenario(cmd.config);
  pass.document = nlohmann::ordered_json::parse(ReadInputFile(cmd.config, "scenario"));
  pass.runs = {ParsePlants(cmd.plants), ParseSeeds(cmd.seeds), cmd.duration_s};
  if (cmd.duration_s && !DurationInRange(*cmd.duration_s))
    throw InputError(std::string("--duration: ") + kDurationRule + " s");
  pass.controllers = ParseControllers(cmd.controllers);
  if (cmd.threads < 1 || cmd.threads > kMaxGridThreads)
    throw InputError("--threads: must be in [1, " + std::to_string(kMaxGridThreads) + "]");
  pass.grid = GridOptionsFor(pass.scenario);
  pass.grid.threads = cmd.threads;
  pass.certify = ParseCertifyFlags(CertifyFlags{}, cmd.threads);
  return pass;
}

// Refuses outputs that cannot be written, or that would overwrite the scenario itself.
void CheckOutputs(const TuneCommand& cmd) {
  const std::pair<const char*, const std::string*> outputs[] = {
      {"--out", &cmd.out}, {"--gains-out", cmd.gains_out ? &*cmd.gains_out : nullptr}};
  for (const auto& [flag, path] : outputs) {
    if (path == nullptr) continue;
    CheckOutputFile(*path);
    std::error_code ec;
    if (std::filesystem::equivalent(*path, cmd.config, ec))
      throw InputError(std::string(flag) + ": " + *path + " is the scenario itself; write elsewhere");
  }
}

void PrintResult(const CandidateResult& r) {
  const char* name = ControllerName(r.candidate.controller);
  if (!r.not_run.empty()) {
    std::printf("%-13s %-48s not run: %s\n", name, CandidateLabel(r.candidate).c_str(), r.not_run.c_str());
  } else {
    std::printf("%-13s %-48s %10.4f %4d/%-4d %6ld\n", name, CandidateLabel(r.candidate).c_str(), r.mean_rms_m,
                r.completed, r.runs, r.violations);
  }
  std::fflush(stdout);
}

// An MPC candidate: its scenario (the copy's weights) and its own table; the default reuses the
// scenario's table.
CandidateResult RunMpcCandidate(const TunePass& pass, const TuneCandidate& candidate, TableSchedule& base,
                                const std::string& config) {
  if (CandidateGain(candidate, kQ1PositionScale) == 1.0 && CandidateGain(candidate, kQ2Scale) == 1.0)
    return RunCandidate(pass.scenario, base, candidate, pass.runs);
  CandidateResult result;
  result.candidate = candidate;
  try {
    const Scenario scaled =
        ParseScenario(nlohmann::json::parse(ScaledWeights(pass.document, candidate).dump()), config);
    std::optional<Table> table = CertifiedTable(scaled, pass.grid, pass.certify, &result.not_run);
    if (!table) return result;
    TableSchedule schedule(std::move(*table));
    return RunCandidate(scaled, schedule, candidate, pass.runs);
  } catch (const InputError& e) {
    result.not_run = e.what();
    return result;
  }
}

// Every candidate of `controller`, printed as it finishes.
std::vector<CandidateResult> TuneController(const TunePass& pass, ControllerKind controller, TableSchedule& base,
                                            const std::string& config) {
  std::vector<CandidateResult> results;
  for (const TuneCandidate& candidate : TuneCandidates(controller)) {
    results.push_back(controller == ControllerKind::kMpc ? RunMpcCandidate(pass, candidate, base, config)
                                                         : RunCandidate(pass.scenario, base, candidate, pass.runs));
    PrintResult(results.back());
  }
  return results;
}

std::string SeedsText(const std::vector<std::uint64_t>& seeds) {
  std::string text;
  for (std::uint64_t s : seeds) text += (text.empty() ? "" : ",") + std::to_string(s);
  return text;
}

// The peers' picks as simulate flags, one line each.
void PrintGainFlags(const std::vector<TuneCandidate>& picks) {
  for (const TuneCandidate& pick : picks) {
    if (pick.controller == ControllerKind::kMpc) continue;
    std::printf("  %-13s --controller %s", ControllerName(pick.controller), ControllerName(pick.controller));
    for (const auto& [name, value] : pick.gains) std::printf(" --gain %s=%g", name.c_str(), value);
    std::printf("\n");
  }
}

// The tuned copy: the MPC's pick in the weights, the reference file found from --out; loaded once
// before it is written, so a copy that would not load is never written.
void WriteTunedScenario(const TunePass& pass, const TuneCandidate& mpc, const TuneCommand& cmd) {
  const nlohmann::ordered_json tuned = RelocatedScenario(ScaledWeights(pass.document, mpc), cmd.config, cmd.out);
  ParseScenario(nlohmann::json::parse(tuned.dump()), cmd.out);
  WriteFileAtomically(cmd.out, tuned.dump(2) + "\n");
}

int RunTune(const TuneCommand& cmd) {
  const auto start = std::chrono::steady_clock::now();
  const TunePass pass = PassFor(cmd);
  CheckOutputs(cmd);
  std::string why;
  bool infeasible = false;
  std::optional<Table> table = CertifiedTable(pass.scenario, pass.grid, pass.certify, &why, &infeasible);
  if (!table) {
    std::cerr << "almmpc: tune: the scenario's own table cannot be used (" << why
              << "); every controller reads its channel from it. Nothing written\n";
    return infeasible ? kExitInfeasible : kExitNotCertified;
  }
  const double span_s = pass.runs.duration_s.value_or(SimulationOptions::FromScenario(pass.scenario).duration_s);
  CheckTableCoversReference(*table, pass.scenario, span_s, "the scenario's table");
  TableSchedule base(std::move(*table));
  std::printf("almmpc tune: %s; seeds %s; %zu plant(s); %zu runs per candidate\n", pass.scenario.name.c_str(),
              SeedsText(pass.runs.seeds).c_str(), pass.runs.plants.size(),
              pass.runs.plants.size() * pass.runs.seeds.size());
  std::printf("%-13s %-48s %10s %9s %6s\n", "controller", "candidate", "mean_rms_m", "done", "viol");
  std::vector<TuneCandidate> picks;
  std::vector<std::string> reasons;
  for (ControllerKind controller : pass.controllers) {
    const std::vector<CandidateResult> results = TuneController(pass, controller, base, cmd.config);
    const std::size_t pick = PickCandidate(results);
    picks.push_back(results[pick].candidate);
    reasons.push_back(PickReason(results, pick));
  }
  std::printf("picks (every run completed, 0 violations, lowest mean whole-run lateral RMS; else the default):\n");
  for (std::size_t i = 0; i < picks.size(); ++i)
    std::printf("  %-13s %-48s %s\n", ControllerName(picks[i].controller), CandidateLabel(picks[i]).c_str(),
                reasons[i].c_str());
  TuneCandidate mpc{ControllerKind::kMpc, {}};
  for (const TuneCandidate& pick : picks)
    if (pick.controller == ControllerKind::kMpc) mpc = pick;
  WriteTunedScenario(pass, mpc, cmd);
  if (cmd.gains_out) WriteFileAtomically(*cmd.gains_out, TunedGainsJson(picks, pass.runs.seeds).dump(2) + "\n");
  std::printf("simulate flags of the peers' picks:\n");
  PrintGainFlags(picks);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string written = cmd.out + (cmd.gains_out ? " and " + *cmd.gains_out : "");
  std::printf("wrote %s; %.0f s\n", written.c_str(), seconds);
  return kExitOk;
}

}  // namespace

void RegisterTune(CLI::App& app) {
  AddSubcommand<TuneCommand>(
      app, "tune",
      "Tune the MPC's weights and the peers' gains on this scenario (bench/tune's pass); write a tuned copy", RunTune);
}

}  // namespace almmpc::cli
