// almmpc step — One controller step at heading phi and error x; prints JSON (the subcommand's options and runner; shared pieces in cli/command_support.h).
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
#include "sim/step_report.h"

namespace almmpc::cli {
namespace {

std::array<double, 3> ParseError(const std::string& text) {
  std::array<double, 3> e{};
  std::istringstream in(text);
  std::string item;
  int i = 0;
  while (std::getline(in, item, ',')) {
    if (i >= 3) throw InputError("--error: expected 3 comma-separated numbers x,y,theta");
    std::size_t used = 0;
    try {
      e[static_cast<std::size_t>(i)] = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || !std::isfinite(e[static_cast<std::size_t>(i)])) {
      throw InputError("--error: \"" + item + "\" is not a finite number");
    }
    ++i;
  }
  if (i != 3) throw InputError("--error: expected 3 comma-separated numbers x,y,theta");
  return e;
}

struct StepCommand {
  std::string config;
  ScheduleChoice schedule;
  double phi_rad = 0;
  std::string error;
  SolverChoice solver;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    AddScheduleOptions(sub, &schedule, true);
    sub->add_option("--phi", phi_rad, "reference heading φ_d (rad)")->required();
    sub->add_option("--error", error, "tracking error x,y,theta (use --error=-0.1,-0.2,0.2 for negatives)")->required();
    AddSolverOptions(sub, &solver);
  }
};

int RunStep(const StepCommand& cmd) {
  const Scenario scenario = LoadScenarioWith(cmd.config, cmd.solver);
  const SolverKind solver = cmd.solver.solver ? ParseSolverKind(*cmd.solver.solver) : scenario.solver;
  const std::array<double, 3> error = ParseError(cmd.error);
  if (!std::isfinite(cmd.phi_rad)) throw InputError("--phi: must be finite");
  std::string name;
  auto schedule = MakeSchedule(scenario, cmd.schedule, &name);
  nlohmann::json j = StepReport(scenario, *schedule, solver, cmd.phi_rad, error);
  j["schedule"] = name;
  ReportOnlineLmi(*schedule, &j);
  std::cout << j.dump(2) << "\n";
  return j["status"] == "ok" ? kExitOk : kExitStepNotOk;
}

}  // namespace

void RegisterStep(CLI::App& app) {
  AddSubcommand<StepCommand>(app, "step", "One controller step at heading phi and error x; prints JSON", RunStep);
}

}  // namespace almmpc::cli
