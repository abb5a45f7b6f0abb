// almmpc — online-LMI vs offline-table comparison, one-step reports and figures.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/simulator.h"

namespace almmpc {

/// Runs the closed loop twice on the same dropout sequence: with `table` and with LMI (19)
/// solved online at every step. Summary keys: max_rel_W_error, max_abs_alpha_error,
/// max_abs_u_error, rms_error_table, rms_error_online, step_time_median_table_s,
/// step_time_median_online_s, speedup.
struct Comparison {
  SimulationResult table;
  SimulationResult online;
  nlohmann::json summary;
};
Comparison CompareSchedules(const Scenario& scenario, Schedule<double>& table, Schedule<double>& online,
                            const SimulationOptions& options);

/// One controller step at heading φ (the reference's speed and steering there) and error x,
/// as the JSON of `almmpc step`.
nlohmann::json StepReport(const Scenario& scenario, Schedule<double>& schedule, SolverKind solver, double phi_rad,
                          const std::array<double, 3>& error);

/// Writes data files and a gnuplot script into `dir` and runs gnuplot: the four panels of the
/// paper's Figures 3/4 (trajectory, errors, velocities, cost). Returns the PNG paths.
/// Throws std::runtime_error if gnuplot fails.
std::vector<std::string> PlotSimulation(const SimulationResult& result, const std::string& dir,
                                        const std::string& title, double wheelbase_m);
/// Comparison figures: W and u differences over time, step-time distributions.
std::vector<std::string> PlotComparison(const Comparison& comparison, const std::string& dir, const std::string& title);

SolverKind ParseSolverKind(const std::string& text);  ///< throws InputError

}  // namespace almmpc
