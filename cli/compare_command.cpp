// almmpc compare — Closed loop with the table vs LMI (19) solved online, same dropouts (the subcommand's options and runner; shared pieces in cli/command_support.h).
#include "cli/command_support.h"

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "sim/compare.h"
#include "sim/plot.h"

namespace almmpc::cli {
namespace {

struct CompareCommand {
  std::string config;
  std::string table;
  SolverChoice solver;
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;
  std::string out_dir;
  bool no_plot = false;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    AddTableOption(sub, &table, "certified table file");
    AddSolverOptions(sub, &solver);
    sub->add_option("--seed", seed, "dropout sequence seed (default: scenario's)");
    sub->add_option("--duration", duration_s, "simulated time in s (default: scenario's)");
    sub->add_option("--out-dir", out_dir, "output directory")->required();
    sub->add_flag("--no-plot", no_plot, "skip the figures (gnuplot)");
  }
};

int RunCompare(const CompareCommand& cmd) {
  const Scenario scenario = LoadScenarioWith(cmd.config, cmd.solver);
  const SimulationOptions options = OptionsFor(scenario, cmd.solver.solver, std::nullopt, cmd.seed, cmd.duration_s);
  ScheduleChoice table_choice;
  table_choice.table = cmd.table;
  std::string name;
  auto table = MakeSchedule(scenario, table_choice, &name);
  auto online = MakeSchedule(scenario, ScheduleChoice{}, &name);
  MakeOutDir(cmd.out_dir);
  const Comparison c = CompareSchedules(scenario, *table, *online, options);
  nlohmann::json summary = c.summary;
  ReportOnlineLmi(*online, &summary);
  if (!cmd.no_plot) {
    summary["figures"] = PlotComparison(c, cmd.out_dir, scenario.name + ": table vs online LMI");
  }
  WriteFileAtomically((std::filesystem::path(cmd.out_dir) / "comparison.json").string(), summary.dump(2) + "\n");
  std::cout << summary.dump(2) << "\n";
  return kExitOk;
}

}  // namespace

void RegisterCompare(CLI::App& app) {
  AddSubcommand<CompareCommand>(app, "compare", "Closed loop with the table vs LMI (19) solved online, same dropouts",
                                RunCompare);
}

}  // namespace almmpc::cli
