// almmpc — online-LMI vs offline-table comparison: the same closed loop with both schedules.
// Its figures are in sim/plot.h.
#pragma once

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

}  // namespace almmpc
