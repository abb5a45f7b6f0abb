// step_bench — per-step control time at p = 2 for each solver with the generated table, the
// table-file schedule and the online-LMI schedule (warm and cold), and the lookup time of the
// generated table and the table file; all measured in this one run, medians and p99.
//
// Usage: step_bench [--config-dir DIR] [--steps N]   (defaults: the source tree's configs/, 2000)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "Example1CircleTable.hpp"
#include "offline/certify.h"
#include "offline/grid_driver.h"
#include "offline/table_schedule.h"
#include "online/controller.h"
#include "online/generated_schedule.h"
#include "sim/simulator.h"

namespace {

using namespace almmpc;
using Clock = std::chrono::steady_clock;

struct Stats {
  double median_s = 0, p99_s = 0;
};

Stats Summarise(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  Stats s;
  s.median_s = v[v.size() / 2];
  s.p99_s = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
  return s;
}


// Times Controller<2>::Step along the reference with seeded errors; `fresh` builds a new
// schedule for every step (a cold online LMI).
template <typename MakeSchedule>
Stats TimeSteps(const Scenario& s, SolverKind solver, int steps, MakeSchedule make, bool fresh) {
  auto schedule = make();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> e(-0.2, 0.2);
  std::vector<double> times;
  double sink = 0;
  for (int k = 0; k < steps; ++k) {
    if (fresh) schedule = make();
    Controller<2, double> controller(ControllerConfigFromScenario(s, solver), *schedule);
    const ReferenceSample<double> ref = s.reference.Sample(0.1 * k, s.vehicle.wheelbase_m);
    const StateVector<double> x(e(rng), e(rng), e(rng));
    const auto t0 = Clock::now();
    const auto r = controller.Step(ref, x, true);
    const auto t1 = Clock::now();
    sink += r.u[0];
    times.push_back(std::chrono::duration<double>(t1 - t0).count());
  }
  if (!std::isfinite(sink)) std::printf("non-finite input\n");
  return Summarise(times);
}

template <typename Lookup>
double LookupNs(Lookup lookup, int calls) {
  double sink = 0;
  const auto t0 = Clock::now();
  for (int i = 0; i < calls; ++i) sink += lookup(6.283185307179586 * (i % 9973) / 9973.0);
  const auto t1 = Clock::now();
  if (!std::isfinite(sink)) std::printf("non-finite lookup\n");
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / calls;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_dir = ALMMPC_SOURCE_DIR "/configs";
  int steps = 2000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--config-dir")) config_dir = argv[i + 1];
    if (!std::strcmp(argv[i], "--steps")) steps = std::max(10, std::atoi(argv[i + 1]));
  }
  const Scenario s = LoadScenario(config_dir + "/example1-circle.json");
  GridOptions grid;
  grid.phi_points = Example1CircleTable::kPhiPoints;
  Table table = SolveGrid(s, grid);
  table.certification = CertifyTable(table, {});
  LmiOptions lmi;
  lmi.margin = s.lmi.margin;
  const LmiParameters params = LmiParameters::FromScenario(s);

  std::printf("step_bench: Example 1, p = 2, one run; medians (p99) per Controller::Step\n");
  std::printf("%-11s %16s %16s %18s %18s %10s %10s\n", "solver", "generated", "table file", "online LMI warm",
              "online LMI cold", "warm/gen", "cold/gen");
  for (SolverKind solver : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured, SolverKind::kNominal}) {
    const Stats gen = TimeSteps(s, solver, steps, [] { return std::make_unique<GeneratedSchedule<Example1CircleTable>>(); }, false);
    const Stats tab = TimeSteps(s, solver, steps, [&] { return std::make_unique<TableSchedule>(table); }, false);
    const Stats warm = TimeSteps(s, solver, std::max(10, steps / 10), [&] { return std::make_unique<OnlineLmiSchedule>(params, lmi); }, false);
    const Stats cold = TimeSteps(s, solver, std::max(10, steps / 100), [&] { return std::make_unique<OnlineLmiSchedule>(params, lmi); }, true);
    std::printf("%-11s %7.2f (%5.2f) us %7.2f (%5.2f) us %8.1f (%6.1f) us %8.1f (%6.1f) ms %9.0fx %9.0fx\n",
                SolverName(solver), gen.median_s * 1e6, gen.p99_s * 1e6, tab.median_s * 1e6, tab.p99_s * 1e6,
                warm.median_s * 1e6, warm.p99_s * 1e6, cold.median_s * 1e3, cold.p99_s * 1e3,
                warm.median_s / gen.median_s, cold.median_s / gen.median_s);
  }
  TableSchedule table_schedule(table);
  const int calls = 1000000;
  const double gen_ns = LookupNs([](double phi) { return Example1CircleTable::Lookup(phi, 0.4, Example1CircleTable::kSteerMin).W[0]; }, calls);
  const double tab_ns = LookupNs([&](double phi) {
    ScheduleEntry<double> e;
    table_schedule.Lookup({phi, 0.4, Example1CircleTable::kSteerMin}, &e);
    return e.W(0, 0);
  }, calls);
  std::printf("lookup: generated %.1f ns, table file %.1f ns (ratio %.2f), %d calls each\n", gen_ns, tab_ns,
              tab_ns / gen_ns, calls);
  return 0;
}
