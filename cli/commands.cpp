#include "cli/commands.h"

#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "offline/input_error.h"
#include "offline/json_output.h"
#include "offline/lmi_solver.h"
#include "offline/scenario.h"

namespace almmpc::cli {
namespace {

std::map<std::string, std::function<int()>>& Runners() {
  static std::map<std::string, std::function<int()>> runners;
  return runners;
}

// ---- almmpc lmi ---------------------------------------------------------------------------

struct LmiCommand {
  std::string config;
  double phi_rad = 0;
  std::optional<double> speed_mps;
  std::optional<double> steer_rad;
  std::optional<std::string> objective;
  std::optional<std::string> multiplier;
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

void RegisterLmi(CLI::App& app) {
  auto cmd = std::make_shared<LmiCommand>();
  CLI::App* sub = app.add_subcommand("lmi", "Solve LMI (19) at one operating point and print the solution as JSON");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  sub->add_option("--phi", cmd->phi_rad, "reference heading φ_d in rad (default 0)");
  sub->add_option("--speed", cmd->speed_mps, "reference speed v_d in m/s (default: the reference's at φ_d)");
  sub->add_option("--steer", cmd->steer_rad, "reference steering δ_d in rad (default: the reference's at φ_d)");
  sub->add_option("--objective", cmd->objective, "analytic-center | max-margin | min-alpha (default: scenario's)");
  sub->add_option("--multiplier", cmd->multiplier, "identity | scalar (default: scenario's)");
  Runners()["lmi"] = [cmd]() {
    Scenario scenario = LoadScenario(cmd->config);
    if (cmd->objective) scenario.lmi.objective = ParseLmiObjective(*cmd->objective);
    if (cmd->multiplier) scenario.lmi.multiplier = ParseMultiplier(*cmd->multiplier);
    if (!std::isfinite(cmd->phi_rad)) throw InputError("--phi: must be finite");
    OperatingPoint<double> op = scenario.DefaultOperatingPoint(cmd->phi_rad);
    if (cmd->speed_mps) {
      if (!(std::isfinite(*cmd->speed_mps) && *cmd->speed_mps > 0)) throw InputError("--speed: must be > 0");
      op.speed_mps = *cmd->speed_mps;
    }
    if (cmd->steer_rad) {
      if (!(std::isfinite(*cmd->steer_rad) && std::abs(*cmd->steer_rad) < 1.5)) {
        throw InputError("--steer: |δ_d| must be below 1.5 rad");
      }
      op.steer_rad = *cmd->steer_rad;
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
  };
}

}  // namespace

void RegisterCommands(CLI::App& app) { RegisterLmi(app); }

int RunSelected(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands()) {
    auto it = Runners().find(sub->get_name());
    if (it != Runners().end()) return it->second();
  }
  throw InputError("no subcommand given (see --help)");
}

}  // namespace almmpc::cli
