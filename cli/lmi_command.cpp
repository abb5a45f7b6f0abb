// almmpc lmi — Solve LMI (19) at one operating point and print the solution as JSON (the subcommand's options and runner; shared pieces in cli/command_support.h).
#include "cli/command_support.h"

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "offline/lmi/lmi_solver.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/tables/scenario_lmi.h"

namespace almmpc::cli {
namespace {

struct LmiCommand {
  std::string config;
  PointFlags at;
  std::optional<std::string> objective;
  std::optional<std::string> multiplier;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    AddPointOptions(sub, &at, "the reference's at φ_d");
    sub->add_option("--objective", objective, "analytic-center | max-margin | min-alpha (default: scenario's)");
    sub->add_option("--multiplier", multiplier, "identity | scalar (default: scenario's)");
  }
};

nlohmann::json LmiSolutionJson(const LmiSolution& s) {
  nlohmann::json j;
  j["status"] = ToString(s.status);
  j["W"] = MatrixToJson(s.W);
  j["Wbar"] = MatrixToJson(s.variables.Wbar);
  j["Sbar"] = MatrixToJson(s.variables.Sbar);
  j["K"] = MatrixToJson(s.K);
  j["nu"] = s.variables.nu;
  j["multiplier_m"] = s.variables.m;
  j["alpha_u"] = s.alpha_u;
  j["tau"] = s.tau;
  j["max_eig"] = s.max_eig;
  j["objective_value"] = s.objective_value;
  j["iterations"] = s.iterations;
  j["stages"] = s.stages;
  j["solve_time_s"] = s.solve_time_s;
  if (!s.detail.empty()) j["detail"] = s.detail;
  return j;
}

int RunLmi(const LmiCommand& cmd) {
  Scenario scenario = LoadScenario(cmd.config);
  if (cmd.objective) scenario.lmi.objective = ParseLmiObjective(*cmd.objective);
  if (cmd.multiplier) scenario.lmi.multiplier = ParseMultiplier(*cmd.multiplier);
  if (!std::isfinite(cmd.at.phi_rad)) throw InputError("--phi: must be finite");
  OperatingPoint<double> op = scenario.DefaultOperatingPoint(cmd.at.phi_rad);
  if (cmd.at.speed_mps) {
    if (!(std::isfinite(*cmd.at.speed_mps) && *cmd.at.speed_mps > 0)) throw InputError("--speed: must be > 0");
    op.speed_mps = *cmd.at.speed_mps;
  }
  if (cmd.at.steer_rad) {
    if (!(std::isfinite(*cmd.at.steer_rad) && std::abs(*cmd.at.steer_rad) < 1.5)) {
      throw InputError("--steer: |δ_d| must be below 1.5 rad");
    }
    op.steer_rad = *cmd.at.steer_rad;
  }
  BarrierSolver solver;
  const LmiSolution s = SolveLmiAt(scenario, op, solver);
  nlohmann::json j = LmiSolutionJson(s);
  j["phi_rad"] = op.heading_rad;
  j["speed_mps"] = op.speed_mps;
  j["steer_rad"] = op.steer_rad;
  j["objective"] = ToString(scenario.lmi.objective);
  j["multiplier"] = ToString(scenario.lmi.multiplier);
  std::cout << j.dump(2) << "\n";
  return s.status == LmiStatus::kFeasible ? kExitOk : kExitInfeasible;
}

}  // namespace

void RegisterLmi(CLI::App& app) {
  AddSubcommand<LmiCommand>(app, "lmi", "Solve LMI (19) at one operating point and print the solution as JSON", RunLmi);
}

}  // namespace almmpc::cli
