// lmi_bench — per-point solve time of LMI (19), max-margin objective: the Ipopt barrier
// backend cold (from SolveLmi's default start) and warm (started from the analytic center at
// the neighbouring heading φ − 1°; the table spacing 2π/72 = 5° is too far, see Run()),
// beside CSDP on the same LMIs.
// All times are wall-clock times of one solve, measured in this run; the summary gives the
// medians over the points and their ratios.
//
// Usage: lmi_bench [--config-dir DIR] [--points1 N] [--points2 N]
//   (defaults: the source tree's configs/, 24 headings of Example 1, 8 of Example 2; about
//   30 s on one core — every point costs five Ipopt solves, most of them untimed set-up)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "offline/barrier_solver.h"
#include "offline/csdp_backend.h"
#include "offline/lmi_problem.h"
#include "offline/lmi_solver.h"
#include "offline/scenario.h"

namespace {

using namespace almmpc;

constexpr double kTableStep = 2 * M_PI / 72;  // the scenarios' phi_points
constexpr double kWarmStep = 2 * M_PI / 360;  // 1°

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Row {
  OperatingPoint<double> op;
  double cold_s = 0, warm_s = 0, csdp_s = 0;
  int cold_iterations = 0, warm_iterations = 0;
  bool warm_used = false;
  bool far_accepted = false;
  double t_ipopt = 0, t_csdp = 0;
  std::string cold_status, warm_status;
  int csdp_return = -1;
};

struct Summary {
  std::string name;
  std::vector<Row> rows;
};

Summary Run(const std::string& name, const Scenario& scenario, int points, BarrierSolver& solver) {
  Summary summary{name, {}};
  const LmiParameters params = LmiParameters::FromScenario(scenario);
  LmiOptions options;
  options.objective = LmiObjective::kMaxMargin;
  options.margin = scenario.lmi.margin;
  std::printf("\n%s (multiplier %s, max-margin), %d points\n", name.c_str(), ToString(params.multiplier).c_str(), points);
  std::printf("%7s %6s %7s | %13s %9s %4s | %9s %4s %4s %3s | %9s %3s | %9s\n", "phi", "v", "delta", "t (Ipopt)",
              "cold ms", "it", "warm ms", "it", "used", "5°", "CSDP ms", "ret", "rel.diff");
  for (int i = 0; i < points; ++i) {
    const double phi = 2 * M_PI * i / points;
    Row row;
    row.op = scenario.DefaultOperatingPoint(phi);
    const LmiProblem problem = AssembleLmi(params, row.op);
    // The neighbour's solution (solved first, not timed): its analytic center, the table's
    // default objective, i.e. what the grid driver has at hand. SolveLmi uses a warm start
    // only when it is strictly feasible at this point. At the table's spacing 2π/72 it never
    // is for these scenarios (the feasible sets are thin: the max-margin optimum is ~1e-4),
    // so the warm solve starts from a neighbour at 2π/360 (1°), where it is accepted; the
    // 2π/72 neighbour is only checked for acceptance (column "5°").
    LmiOptions center = options;
    center.objective = LmiObjective::kAnalyticCenter;
    const LmiSolution far = SolveLmi(AssembleLmi(params, scenario.DefaultOperatingPoint(phi - kTableStep)), center, solver);
    row.far_accepted = far.status == LmiStatus::kFeasible &&
                       LmiMaxEigenvalue(params, row.op, far.variables) <= -options.margin &&
                       ScalarBoundSlack(params, far.variables) > 0;
    const LmiSolution start = SolveLmi(AssembleLmi(params, scenario.DefaultOperatingPoint(phi - kWarmStep)), center, solver);

    const LmiSolution cold = SolveLmi(problem, options, solver);
    const LmiSolution warm = SolveLmi(problem, options, solver, &start.variables);
    const CsdpResult csdp = SolveMaxMarginCsdp(problem);

    row.cold_s = cold.solve_time_s;
    row.warm_s = warm.solve_time_s;
    row.csdp_s = csdp.solve_time_s;
    row.cold_iterations = cold.iterations;
    row.warm_iterations = warm.iterations;
    row.warm_used = warm.warm_started;
    row.t_ipopt = cold.objective_value;
    row.t_csdp = csdp.value;
    row.cold_status = ToString(cold.status);
    row.warm_status = ToString(warm.status);
    row.csdp_return = csdp.return_code;
    const double rel = std::abs(row.t_ipopt - row.t_csdp) / std::max(std::abs(row.t_ipopt), std::abs(row.t_csdp));
    std::printf("%7.4f %6.4f %7.4f | %13.6e %9.2f %4d | %9.2f %4d %4s %3s | %9.3f %3d | %9.2e%s\n", phi,
                row.op.speed_mps, row.op.steer_rad, row.t_ipopt, 1e3 * row.cold_s, row.cold_iterations,
                1e3 * row.warm_s, row.warm_iterations, row.warm_used ? "yes" : "no", row.far_accepted ? "yes" : "no",
                1e3 * row.csdp_s, row.csdp_return, rel,
                cold.status == LmiStatus::kFeasible ? "" : ("  Ipopt: " + row.cold_status).c_str());
    summary.rows.push_back(row);
  }
  return summary;
}

void PrintSummary(const Summary& s) {
  std::vector<double> cold, warm, csdp, cold_it, warm_it;
  int used = 0, far = 0;
  for (const Row& r : s.rows) {
    cold.push_back(r.cold_s);
    warm.push_back(r.warm_s);
    csdp.push_back(r.csdp_s);
    cold_it.push_back(r.cold_iterations);
    warm_it.push_back(r.warm_iterations);
    used += r.warm_used;
    far += r.far_accepted;
  }
  const double mc = Median(cold), mw = Median(warm), ms = Median(csdp);
  std::printf("%-22s %4zu %10.2f %10.2f %10.3f %8.1f %8.1f %5d/%-3zu %5d/%-3zu %9.1f %9.1f %9.2f\n", s.name.c_str(),
              s.rows.size(), 1e3 * mc, 1e3 * mw, 1e3 * ms, Median(cold_it), Median(warm_it), used, s.rows.size(), far,
              s.rows.size(), mc / ms, mw / ms, mc / mw);
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(ALMMPC_SOURCE_DIR) + "/configs";
  int points1 = 24, points2 = 8;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--config-dir") == 0) dir = argv[i + 1];
    if (std::strcmp(argv[i], "--points1") == 0) points1 = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--points2") == 0) points2 = std::max(1, std::atoi(argv[i + 1]));
  }
  const auto start = std::chrono::steady_clock::now();
  BarrierSolver solver;
  std::vector<Summary> all;
  all.push_back(Run("example1-circle", LoadScenario(dir + "/example1-circle.json"), points1, solver));
  all.push_back(Run("example2-figure-eight", LoadScenario(dir + "/example2-figure-eight.json"), points2, solver));
  std::printf("\nmedians per point (ms), one run; ratios are Ipopt time / CSDP time and cold / warm\n");
  std::printf("%-22s %4s %10s %10s %10s %8s %8s %9s %9s %9s %9s %9s\n", "scenario", "pts", "Ipopt cold", "Ipopt warm",
              "CSDP", "it cold", "it warm", "warm used", "5° ok", "cold/CSDP", "warm/CSDP", "cold/warm");
  for (const Summary& s : all) PrintSummary(s);
  std::printf("\ntotal bench time %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}
