#include "sim/compare.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace almmpc {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

Comparison CompareSchedules(const Scenario& scenario, Schedule<double>& table, Schedule<double>& online,
                            const SimulationOptions& options) {
  Comparison c;
  c.table = Simulate(scenario, table, options);
  c.online = Simulate(scenario, online, options);
  double max_w = 0, max_alpha = 0, max_u = 0;
  std::vector<double> t_table, t_online;
  const std::size_t n = std::min(c.table.trace.size(), c.online.trace.size());
  for (std::size_t k = 0; k < n; ++k) {
    const TraceRow& a = c.table.trace[k];
    const TraceRow& b = c.online.trace[k];
    if (a.alpha_u > 0 && b.alpha_u > 0) {
      double num = 0, den = 0;
      for (int i = 0; i < 9; ++i) {
        num += (a.W[static_cast<std::size_t>(i)] - b.W[static_cast<std::size_t>(i)]) *
               (a.W[static_cast<std::size_t>(i)] - b.W[static_cast<std::size_t>(i)]);
        den += b.W[static_cast<std::size_t>(i)] * b.W[static_cast<std::size_t>(i)];
      }
      max_w = std::max(max_w, std::sqrt(num / den));
      max_alpha = std::max(max_alpha, std::abs(a.alpha_u - b.alpha_u));
    }
    max_u = std::max({max_u, std::abs(a.u[0] - b.u[0]), std::abs(a.u[1] - b.u[1])});
    t_table.push_back(a.step_time_s);
    t_online.push_back(b.step_time_s);
  }
  const double median_table = Median(t_table), median_online = Median(t_online);
  c.summary = {{"max_rel_W_error", max_w},
               {"max_abs_alpha_error", max_alpha},
               {"max_abs_u_error", max_u},
               {"rms_error_table", c.table.summary["rms_error"]},
               {"rms_error_online", c.online.summary["rms_error"]},
               {"final_error_table", c.table.summary["final_error"]},
               {"final_error_online", c.online.summary["final_error"]},
               {"clamped_lookups_table", c.table.summary["clamped_lookups"]},
               {"clamped_lookups_online", c.online.summary["clamped_lookups"]},
               {"lateral_error_table_m", c.table.summary["lateral_error_m"]},
               {"lateral_error_online_m", c.online.summary["lateral_error_m"]},
               {"step_time_median_table_s", median_table},
               {"step_time_median_online_s", median_online},
               {"speedup", median_table > 0 ? median_online / median_table : 0.0},
               {"steps", n},
               {"seed", options.seed},
               {"solver", SolverName(options.solver)}};
  return c;
}

}  // namespace almmpc
