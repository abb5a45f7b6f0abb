// almmpc_bench — every figure of docs/performance.md, measured in one run on one machine and
// printed as one table (bench/run builds and runs it):
//   - per-step control time at p = 2 (Controller<2>, ALM) with the generated table, the table
//     file and the online-LMI schedule (warm and cold), and the ratios;
//   - lookup time of the generated table and of the table file;
//   - per-point LMI (19) time: Ipopt warm-started against CSDP on the same problems;
//   - per-step time against the horizon p = 1…128 on the dense and the sparse path;
//   - wall time and peak memory of a 360-point Example 1 grid run with certification.
// Micro benchmarks run under Google Benchmark with a fixed number of iterations; each iteration's
// time is also taken with steady_clock so that the median and the 99th percentile per step are
// reported (not only the mean).
//
// Usage: almmpc_bench [--cli PATH] [--quick] [Google Benchmark flags]
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "Example1CircleTable.hpp"
#include "horizon/horizon_controller.h"
#include "offline/csdp/csdp_backend.h"
#include "offline/lmi/lmi_solver.h"
#include "offline/lmi/online_lmi_schedule.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "offline/tables/scenario_lmi.h"
#include "offline/tables/table_schedule.h"
#include "online/controller.h"
#include "online/generated_schedule.h"
#include "sim/simulator.h"
#include "tests/online/legacy_alm_kernel.h"

namespace {

using namespace almmpc;
using Clock = std::chrono::steady_clock;

bool quick = false;

struct Percentiles {
  double median_ns = 0, p99_ns = 0;
  long samples = 0;
};
std::map<std::string, Percentiles> results;  // by benchmark name
std::vector<int> alm_iterations;             // per step of step_p2/generated

Percentiles Summarise(std::vector<double>& v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.median_ns = v[v.size() / 2];
  p.p99_ns = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
  p.samples = static_cast<long>(v.size());
  return p;
}

// The scenario, the table solved from it and the step inputs, shared by the benchmarks.
struct Fixture {
  Scenario scenario;
  Table table;
  LmiParameters params;
  LmiOptions lmi;
  std::vector<ReferenceSample<double>> refs;
  std::vector<StateVector<double>> errors;
  // States met in the closed loop: Example 1 simulated with the generated table (its trace).
  std::vector<ReferenceSample<double>> loop_refs;
  std::vector<StateVector<double>> loop_errors;
};
Fixture* fixture = nullptr;

constexpr int kSamples = 1000;

// Times `step(i)` once per iteration (i cycles over the fixture's samples).
template <typename Step>
void TimedLoop(benchmark::State& state, const std::string& key, Step&& step) {
  std::vector<double> times;
  times.reserve(static_cast<std::size_t>(state.max_iterations));
  int i = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(step(i));
    const auto t1 = Clock::now();
    times.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    i = (i + 1) % kSamples;
  }
  results[key] = Summarise(times);
}

template <typename MakeSchedule>
void StepP2(benchmark::State& state, const std::string& key, MakeSchedule make, bool fresh) {
  const ControllerConfig<double> config = ControllerConfigFromScenario(fixture->scenario, SolverKind::kAlm);
  std::unique_ptr<Schedule<double>> schedule = make();
  auto controller = std::make_unique<Controller<2, double>>(config, *schedule);
  TimedLoop(state, key, [&](int i) {
    if (fresh) {  // a cold online LMI: no previous solution to start from
      schedule = make();
      controller = std::make_unique<Controller<2, double>>(config, *schedule);
    }
    const StepResult<2, double> r = controller->Step(fixture->refs[i], fixture->errors[i], true);
    if (key == "step_p2/generated") alm_iterations.push_back(r.solver.iterations);
    return r.u_quantized(0);
  });
}

std::vector<int> loop_iterations;  // per step of step_p2/closed_loop

// The closed-loop distribution: the states of a simulated run, in order, through one controller.
void BM_StepClosedLoop(benchmark::State& state, const std::string& key) {
  const ControllerConfig<double> config = ControllerConfigFromScenario(fixture->scenario, SolverKind::kAlm);
  GeneratedSchedule<Example1CircleTable> schedule;
  Controller<2, double> controller(config, schedule);
  const int n = static_cast<int>(fixture->loop_errors.size());
  int k = 0;
  TimedLoop(state, key, [&](int) {
    const StepResult<2, double> r = controller.Step(fixture->loop_refs[k], fixture->loop_errors[k], true);
    loop_iterations.push_back(r.solver.iterations);
    k = (k + 1) % n;
    return r.u_quantized(0);
  });
}

// --- car scale: configs/car-loop.json with its limits, the states of its own closed loop ------

// The car-loop scenario, its table, and the states of a simulated run (kinematic plant, the
// scenario's solver): reference, measured error and the previously applied steering, so that the
// steering-rate rows are those the controller met.
struct CarFixture {
  Scenario scenario;
  std::unique_ptr<TableSchedule> schedule;
  std::vector<ReferenceSample<double>> refs;
  std::vector<StateVector<double>> errors;
  std::vector<double> previous_steer;
};
CarFixture* car = nullptr;
std::map<std::string, std::vector<int>> car_evaluations;  // per benchmark: evaluations/iterations per step
std::map<std::string, int> car_limited_steps;             // per benchmark: steps with a limit active

void BM_CarStep(benchmark::State& state, const std::string& key, SolverKind solver, AlmSafeguard safeguard) {
  Scenario s = car->scenario;
  s.alm.safeguard = safeguard;
  const ControllerConfig<double> config = ControllerConfigFromScenario(s, solver);
  Controller<2, double> controller(config, *car->schedule);
  const int n = static_cast<int>(car->errors.size());
  std::vector<int>& evaluations = car_evaluations[key];
  int& limited = car_limited_steps[key];
  int k = 0;
  TimedLoop(state, key, [&](int) {
    const StepResult<2, double> r = controller.Step(car->refs[k], car->errors[k], true, car->previous_steer[k]);
    evaluations.push_back(r.solver.iterations);
    limited += r.limits_active != 0;
    k = (k + 1) % n;
    return r.u_quantized(0);
  });
}

// The step at a long horizon with the limits on every stage: HorizonController (alm with the
// bracket, or newton: the bracketed Newton iteration on psi; without the slip observer, which runs on Controller<P> only) on car-loop's
// states, as the closed loop met them (`offset` 0) or pushed off the path by up to `offset` m and
// offset/2 rad (the limits active on most steps).
std::map<std::string, int> car_qp_changes;  // per benchmark: the QP's active-set changes, summed
void BM_CarHorizon(benchmark::State& state, const std::string& key, double offset, SolverKind solver,
                   HorizonPath path) {
  const int p = static_cast<int>(state.range(0));
  Scenario s = car->scenario;
  s.alm.safeguard = AlmSafeguard::kBracket;
  s.slip_compensation = SlipCompensation::kNone;  // the observer runs on Controller<P> only
  const ControllerConfig<double> config = ControllerConfigFromScenario(s, solver);
  HorizonController controller(config, *car->schedule, p, path);
  if (!controller.ok()) {
    state.SkipWithError(("HorizonController refuses car-loop's configuration: " +
                         std::string(HorizonControllerStatusName(controller.status())))
                            .c_str());
    return;
  }
  const int n = static_cast<int>(car->errors.size());
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<StateVector<double>> errors = car->errors;
  for (StateVector<double>& e : errors)
    e += StateVector<double>(offset * unit(rng), offset * unit(rng), 0.5 * offset * unit(rng));
  std::vector<int>& evaluations = car_evaluations[key];
  int& limited = car_limited_steps[key];
  int& changes = car_qp_changes[key];
  int k = 0;
  TimedLoop(state, key, [&](int) {
    const HorizonStepResult r = controller.Step(car->refs[k], errors[k], true, car->previous_steer[k]);
    evaluations.push_back(r.solver.iterations);
    limited += r.limits_active != 0;
    if (controller.limits() != nullptr) changes += controller.limits()->step_changes();
    k = (k + 1) % n;
    return r.u_quantized(0);
  });
}

// The step's shared part, without a solve: the table lookup alone, and the lookup with A_k, B_k,
// the prediction (18) and the limit rows (every solver pays these).
void BM_CarLookup(benchmark::State& state, const std::string& key) {
  const int n = static_cast<int>(car->errors.size());
  int k = 0;
  ScheduleEntry<double> e;
  TimedLoop(state, key, [&](int) {
    car->schedule->Lookup(car->refs[k].Operating(), &e);
    k = (k + 1) % n;
    return e.W(0, 0);
  });
}
void BM_CarPrediction(benchmark::State& state, const std::string& key) {
  const ControllerConfig<double> config = ControllerConfigFromScenario(car->scenario, SolverKind::kNewton);
  const int n = static_cast<int>(car->errors.size());
  int k = 0;
  TimedLoop(state, key, [&](int) {
    StepResult<2, double> result;
    internal::StepFrame<double> frame;
    internal::BeginStep(config, true, *car->schedule, car->refs[k], car->errors[k], true, &result, &frame);
    const Prediction<2, double> prediction = MakePrediction<2, double>(frame.A, frame.B, frame.weights);
    const InputConstraints<2, double> rows = MakeInputConstraints<2, double>(
        config.limits, frame.op.speed_mps, frame.op.steer_rad, config.vehicle.sample_time_s, car->previous_steer[k]);
    k = (k + 1) % n;
    return prediction.f + rows.Empty();
  });
}

// --- one ALM iteration, and the step forced to H iterations -----------------------------------
// RunAlmLoop with η = −∞ runs exactly H iterations (Algorithm 1 with its stop test never met):
// the time of one call over H is the time of one iteration, without the per-step work (lookup,
// prediction, the kernel's per-step data). The kernels are built outside the timed region.
constexpr int kForcedIterations = 100;
constexpr int kIterationStates = 200;
std::map<std::string, int> forced_short;  // calls that stopped before H (non-finite), by key

template <typename Scalar>
Prediction<2, Scalar> PredictionAt(int i) {
  const ControllerConfig<double> config = ControllerConfigFromScenario(fixture->scenario, SolverKind::kAlm);
  GeneratedSchedule<Example1CircleTable> schedule;
  StepResult<2, double> result;
  internal::StepFrame<double> frame;
  internal::BeginStep(config, true, schedule, fixture->refs[i], fixture->errors[i], true, &result, &frame);
  PredictionWeights<Scalar> w;
  w.Q1 = frame.weights.Q1.cast<Scalar>();
  w.Q2 = frame.weights.Q2.cast<Scalar>();
  w.W = frame.weights.W.cast<Scalar>();
  w.gamma_bar = Scalar(frame.weights.gamma_bar);
  w.error_bound = Scalar(frame.weights.error_bound);
  w.range = Scalar(frame.weights.range);
  w.alpha_u = Scalar(frame.weights.alpha_u);
  return MakePrediction<2, Scalar>(frame.A.cast<Scalar>(), frame.B.cast<Scalar>(), w);
}

template <typename Scalar, typename Kernel>
void BM_AlmIteration(benchmark::State& state, const std::string& key) {
  std::vector<Prediction<2, Scalar>> predictions;
  std::vector<Kernel> kernels;
  predictions.reserve(kIterationStates);
  kernels.reserve(kIterationStates);
  for (int i = 0; i < kIterationStates; ++i) {
    predictions.push_back(PredictionAt<Scalar>(i));
    const StackedState<2, Scalar> phi_x = predictions.back().Phi * fixture->errors[i].cast<Scalar>();
    kernels.emplace_back(predictions.back(), phi_x);
  }
  AlmOptions<Scalar> options;
  options.max_iterations = kForcedIterations;
  options.eta = -std::numeric_limits<Scalar>::infinity();
  int k = 0;
  TimedLoop(state, key, [&](int) {
    const AlmLoopResult<Scalar> r = RunAlmLoop(kernels[k], predictions[k].lambda_low, predictions[k].f, options);
    if (r.iterations != kForcedIterations) ++forced_short[key];
    k = (k + 1) % kIterationStates;
    return r.cost;
  });
}

// The worst step: the whole ALM step (checks, lookup, A_k, B_k, prediction, kernel) with H
// iterations forced as above.
void BM_StepForcedH(benchmark::State& state, const std::string& key) {
  const ControllerConfig<double> config = ControllerConfigFromScenario(fixture->scenario, SolverKind::kAlm);
  GeneratedSchedule<Example1CircleTable> schedule;
  AlmOptions<double> options;
  options.max_iterations = kForcedIterations;
  options.eta = -std::numeric_limits<double>::infinity();
  TimedLoop(state, key, [&](int i) {
    StepResult<2, double> result;
    internal::StepFrame<double> frame;
    internal::BeginStep(config, true, schedule, fixture->refs[i], fixture->errors[i], true, &result, &frame);
    const Prediction<2, double> prediction = MakePrediction<2, double>(frame.A, frame.B, frame.weights);
    const StackedState<2, double> phi_x = prediction.Phi * fixture->errors[i];
    CondensedAlmKernel<2, double> kernel(prediction, phi_x);
    const AlmLoopResult<double> r = RunAlmLoop(kernel, prediction.lambda_low, prediction.f, options);
    if (r.iterations != kForcedIterations) ++forced_short[key];
    return kernel.U()(0);
  });
}

void BM_StepGenerated(benchmark::State& state, const std::string& key) {
  StepP2(
      state, key, [] { return std::make_unique<GeneratedSchedule<Example1CircleTable>>(); }, false);
}
void BM_StepTableFile(benchmark::State& state, const std::string& key) {
  StepP2(
      state, key, [] { return std::make_unique<TableSchedule>(fixture->table); }, false);
}
void BM_StepOnlineLmiWarm(benchmark::State& state, const std::string& key) {
  StepP2(
      state, key, [] { return std::make_unique<OnlineLmiSchedule>(fixture->params, fixture->lmi); }, false);
}
void BM_StepOnlineLmiCold(benchmark::State& state, const std::string& key) {
  StepP2(
      state, key, [] { return std::make_unique<OnlineLmiSchedule>(fixture->params, fixture->lmi); }, true);
}

// 1000 lookups per iteration (one lookup is ~50 ns, below the clock's resolution for p99).
constexpr int kLookupBatch = 1000;
void BM_LookupGenerated(benchmark::State& state, const std::string& key) {
  TimedLoop(state, key, [](int i) {
    double sink = 0;
    for (int k = 0; k < kLookupBatch; ++k)
      sink += Example1CircleTable::Lookup(0.00628 * (i + k), 0.4, Example1CircleTable::kSteerMin).W[0];
    return sink;
  });
}
void BM_LookupTableFile(benchmark::State& state, const std::string& key) {
  TableSchedule schedule(fixture->table);
  TimedLoop(state, key, [&](int i) {
    double sink = 0;
    ScheduleEntry<double> e;
    for (int k = 0; k < kLookupBatch; ++k) {
      schedule.Lookup({0.00628 * (i + k), 0.4, Example1CircleTable::kSteerMin}, &e);
      sink += e.W(0, 0);
    }
    return sink;
  });
}

void BM_Horizon(benchmark::State& state, const std::string& key, HorizonPath path) {
  const int p = static_cast<int>(state.range(0));
  const ControllerConfig<double> config = ControllerConfigFromScenario(fixture->scenario, SolverKind::kAlm);
  GeneratedSchedule<Example1CircleTable> schedule;
  HorizonController controller(config, schedule, p, path);
  TimedLoop(state, key,
            [&](int i) { return controller.Step(fixture->refs[i], fixture->errors[i], true).u_quantized(0); });
}

const std::vector<int> kHorizons = {1, 2, 4, 8, 16, 32, 64, 128};
const std::vector<int> kLimitedHorizons = {10, 20, 40, 60};  // the N sweep with limits (car-loop)

// Registers `fn` under `name`; the function receives the name as the key of its figures.
template <typename Function, typename... Args>
benchmark::internal::Benchmark* Add(const std::string& name, Function fn, Args... args) {
  return benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) { fn(state, name, args...); });
}

void Register() {
  const int steps = quick ? 2000 : 20000;
  Add("step_p2/generated", BM_StepGenerated)->Iterations(steps);
  Add("step_p2/closed_loop", BM_StepClosedLoop)->Iterations(steps);
  if (car != nullptr) {
    const int car_steps = static_cast<int>(car->errors.size()) * (quick ? 1 : 4);
    Add("car_step/newton", BM_CarStep, SolverKind::kNewton, AlmSafeguard::kNone)->Iterations(car_steps);
    Add("car_step/alm", BM_CarStep, SolverKind::kAlm, AlmSafeguard::kNone)->Iterations(car_steps);
    Add("car_step/alm_bracket", BM_CarStep, SolverKind::kAlm, AlmSafeguard::kBracket)->Iterations(car_steps);
    Add("car_step/exact", BM_CarStep, SolverKind::kExact, AlmSafeguard::kNone)->Iterations(car_steps);
    Add("car_part/lookup", BM_CarLookup)->Iterations(car_steps);
    Add("car_part/prediction", BM_CarPrediction)->Iterations(car_steps);
    for (int p : kLimitedHorizons) {
      const int steps = static_cast<int>(car->errors.size()) * (quick ? 1 : 2);
      for (SolverKind solver : {SolverKind::kAlm, SolverKind::kNewton}) {
        const std::string name = std::string("car_horizon/") + SolverName(solver) + "/";
        for (const char* states : {"loop", "off"}) {
          const double offset = states == std::string("off") ? 0.5 : 0.0;
          const std::string key = name + states + "/" + std::to_string(p);
          Add(key, BM_CarHorizon, offset, solver, HorizonPath::kAuto)->Arg(p)->Iterations(steps);
          // The sparse KKT path beside the Riccati path that kAuto takes there, in the same run.
          if (p >= HorizonController::kRiccatiFrom)
            Add(key + "/sparse", BM_CarHorizon, offset, solver, HorizonPath::kSparse)->Arg(p)->Iterations(steps);
        }
      }
    }
  }
  Add("step_p2/forced_h", BM_StepForcedH)->Iterations(quick ? 500 : 3000);
  Add("alm_iteration/double", BM_AlmIteration<double, CondensedAlmKernel<2, double>>)->Iterations(quick ? 500 : 3000);
  Add("alm_iteration/float", BM_AlmIteration<float, CondensedAlmKernel<2, float>>)->Iterations(quick ? 500 : 3000);
  Add("alm_iteration/legacy_double", BM_AlmIteration<double, test::LegacyCondensedAlmKernel<2, double>>)
      ->Iterations(quick ? 500 : 3000);
  Add("step_p2/table_file", BM_StepTableFile)->Iterations(steps);
  Add("step_p2/online_lmi_warm", BM_StepOnlineLmiWarm)->Iterations(quick ? 50 : 300);
  Add("step_p2/online_lmi_cold", BM_StepOnlineLmiCold)->Iterations(quick ? 10 : 40);
  Add("lookup/generated", BM_LookupGenerated)->Iterations(quick ? 200 : 2000);
  Add("lookup/table_file", BM_LookupTableFile)->Iterations(quick ? 200 : 2000);
  for (int p : kHorizons) {
    // Dense costs O(p³) per iteration: fewer steps for long horizons.
    const int dense_steps = p >= 64 ? (quick ? 5 : 20) : p >= 16 ? (quick ? 50 : 300) : (quick ? 500 : 3000);
    const int sparse_steps = p >= 64 ? (quick ? 50 : 300) : (quick ? 200 : 2000);
    Add("horizon/dense/" + std::to_string(p), BM_Horizon, HorizonPath::kDense)->Arg(p)->Iterations(dense_steps);
    Add("horizon/sparse/" + std::to_string(p), BM_Horizon, HorizonPath::kSparse)->Arg(p)->Iterations(sparse_steps);
    Add("horizon/riccati/" + std::to_string(p), BM_Horizon, HorizonPath::kRiccati)->Arg(p)->Iterations(sparse_steps);
  }
}

// --- per-point LMI: Ipopt (cold and warm) against CSDP on the same problems ------------------
// At each of `points` headings of Example 1, on the same LmiProblem:
//   - cold: SolveLmi with no warm start. For the analytic center that is phase I (the max-margin
//     path until a strictly feasible point) plus the centring: the whole solve from nothing;
//   - warm: SolveLmi warm-started from the analytic center of the heading 1° away (what the grid
//     driver has at hand, not rotated onto this heading);
//   - CSDP: SolveMaxMarginCsdp, which always starts cold.
// Times are the solvers' own wall times (LmiSolution/CsdpResult::solve_time_s); the figures are
// medians over the points, and the ratios are of those medians.
struct LmiFigures {
  double center_cold_ms = 0, center_warm_ms = 0;          // analytic center
  double max_margin_cold_ms = 0, max_margin_warm_ms = 0;  // max-margin
  double csdp_ms = 0;                                     // CSDP max-margin
  int center_cold_iterations = 0, center_warm_iterations = 0, max_margin_cold_iterations = 0,
      max_margin_warm_iterations = 0;  // medians, Ipopt iterations of all stages
  int points = 0, warm_used = 0, certified = 0;
  double worst_relative_difference = 0;  // of the max-margin optima, Ipopt (cold and warm) against CSDP
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

LmiFigures MeasureLmi(const Scenario& s, int points) {
  BarrierSolver solver;
  LmiOptions max_margin;
  max_margin.objective = LmiObjective::kMaxMargin;
  max_margin.margin = s.lmi.margin;
  LmiOptions center = max_margin;
  center.objective = LmiObjective::kAnalyticCenter;
  const LmiParameters params = LmiParametersFromScenario(s);
  const double neighbour = 2 * kPi / 360;  // the warm start: the solution 1° away
  std::vector<double> center_cold, center_warm, mm_cold, mm_warm, csdp;
  std::vector<double> it_center_cold, it_center_warm, it_mm_cold, it_mm_warm;
  LmiFigures f;
  for (int i = 0; i < points; ++i) {
    const double phi = 2 * kPi * i / points;
    const LmiProblem problem = AssembleLmi(params, s.DefaultOperatingPoint(phi));
    const LmiProblem previous = AssembleLmi(params, s.DefaultOperatingPoint(phi - neighbour));
    // The warm start is the neighbour's analytic center (a max-margin optimum sits on the
    // boundary and is not strictly feasible 1° away).
    const LmiSolution start_center = SolveLmi(previous, center, solver);
    const LmiSolution cc = SolveLmi(problem, center, solver);
    const LmiSolution wc = SolveLmi(problem, center, solver, &start_center.variables);
    const LmiSolution cm = SolveLmi(problem, max_margin, solver);
    const LmiSolution wm = SolveLmi(problem, max_margin, solver, &start_center.variables);
    const CsdpResult d = SolveMaxMarginCsdp(problem);
    center_cold.push_back(cc.solve_time_s * 1e3);
    center_warm.push_back(wc.solve_time_s * 1e3);
    mm_cold.push_back(cm.solve_time_s * 1e3);
    mm_warm.push_back(wm.solve_time_s * 1e3);
    csdp.push_back(d.solve_time_s * 1e3);
    it_center_cold.push_back(cc.iterations);
    it_center_warm.push_back(wc.iterations);
    it_mm_cold.push_back(cm.iterations);
    it_mm_warm.push_back(wm.iterations);
    f.warm_used += (wc.warm_started ? 1 : 0) + (wm.warm_started ? 1 : 0);
    for (const LmiSolution* x : {&cc, &wc, &cm, &wm}) f.certified += x->status == LmiStatus::kFeasible ? 1 : 0;
    for (const LmiSolution* m : {&cm, &wm})
      f.worst_relative_difference =
          std::max(f.worst_relative_difference,
                   std::abs(m->objective_value - d.value) / std::max(std::abs(m->objective_value), std::abs(d.value)));
  }
  f.points = points;
  f.center_cold_ms = Median(center_cold);
  f.center_warm_ms = Median(center_warm);
  f.max_margin_cold_ms = Median(mm_cold);
  f.max_margin_warm_ms = Median(mm_warm);
  f.csdp_ms = Median(csdp);
  f.center_cold_iterations = static_cast<int>(Median(it_center_cold));
  f.center_warm_iterations = static_cast<int>(Median(it_center_warm));
  f.max_margin_cold_iterations = static_cast<int>(Median(it_mm_cold));
  f.max_margin_warm_iterations = static_cast<int>(Median(it_mm_warm));
  return f;
}

// --- a 360-point grid with certification, as a user runs it -----------------------------------
struct GridFigures {
  double wall_s = 0;
  long peak_rss_kib = 0;
  int exit_code = -1;
};

GridFigures MeasureGrid(const std::string& cli, const std::string& config, const std::string& out) {
  GridFigures g;
  const auto t0 = Clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, 1);
    execl(cli.c_str(), cli.c_str(), "grid", "--config", config.c_str(), "--heading", "gridded", "--phi-points", "360",
          "--threads", "2", "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  g.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  g.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);  // the largest descendant waited for: the grid or a worker
  g.peak_rss_kib = usage.ru_maxrss;
  return g;
}

// --- the one table ----------------------------------------------------------------------------
const char* Verdict(bool met) { return met ? "met" : "NOT met"; }

void PrintCarReport() {
  if (car == nullptr) return;
  auto r = [](const std::string& name) { return results.count(name) ? results.at(name) : Percentiles{}; };
  std::printf("\nstep p=2 with limits, car-loop closed-loop states (%zu states, kinematic plant, %s solver):\n",
              car->errors.size(), SolverName(car->scenario.solver));
  std::printf("%-30s %11s %11s %8s %8s %8s %8s   %s\n", "solver", "median", "p99", "eval med", "eval p99", "eval max",
              "limited", "target");
  const Percentiles newton = r("car_step/newton");
  for (const char* name : {"newton", "alm", "alm_bracket", "exact"}) {
    const std::string key = std::string("car_step/") + name;
    const Percentiles p = r(key);
    std::vector<int> e = car_evaluations[key];
    std::sort(e.begin(), e.end());
    if (e.empty()) continue;
    const int med = e[e.size() / 2], p99 = e[std::min(e.size() - 1, static_cast<std::size_t>(0.99 * e.size()))];
    std::string target;
    if (key == "car_step/newton")
      target = std::string("median <= 2 us: ") + Verdict(p.median_ns <= 2000) +
               "; p99 <= 5 us: " + Verdict(p.p99_ns <= 5000);
    else
      target = std::to_string(p.median_ns / newton.median_ns).substr(0, 5) + "x newton's median";
    std::printf("%-30s %8.2f us %8.2f us %8d %8d %8d %7.1f%%   %s\n", name, p.median_ns * 1e-3, p.p99_ns * 1e-3, med,
                p99, e.back(), 100.0 * car_limited_steps[key] / static_cast<double>(e.size()), target.c_str());
  }
  const std::pair<const char*, const char*> shared_parts[] = {
      {"lookup", "the table lookup alone"}, {"prediction", "lookup + A_k, B_k + prediction (18) + limit rows"}};
  for (const auto& [name, what] : shared_parts) {
    const Percentiles p = r(std::string("car_part/") + name);
    std::printf("%-30s %8.2f us %8.2f us   %s\n", (std::string("(shared) ") + name).c_str(), p.median_ns * 1e-3,
                p.p99_ns * 1e-3, what);
  }
  std::printf(
      "\nstep against the horizon N with the limits on every stage, car-loop (HorizonController: alm with the "
      "bracket, newton by the bracketed Newton iteration on psi; dense below N = %d, the Riccati recursion from "
      "it, and beside it the sparse KKT path):\n",
      HorizonController::kRiccatiFrom);
  std::printf("%-34s %11s %11s %8s %8s %8s %10s   %s\n", "solver, states, N", "median", "p99", "iter med", "iter p99",
              "limited", "QP changes", "target (N = 40)");
  for (SolverKind solver : {SolverKind::kAlm, SolverKind::kNewton}) {
    for (const char* states : {"loop", "off"}) {
      for (const int n : kLimitedHorizons) {
        for (const bool sparse : {false, true}) {
          if (sparse && n < HorizonController::kRiccatiFrom) continue;
          const std::string key = std::string("car_horizon/") + SolverName(solver) + "/" + states + "/" +
                                  std::to_string(n) + (sparse ? "/sparse" : "");
          const Percentiles p = r(key);
          std::vector<int> e = car_evaluations[key];
          if (e.empty()) continue;
          std::sort(e.begin(), e.end());
          const int med = e[e.size() / 2], p99 = e[std::min(e.size() - 1, static_cast<std::size_t>(0.99 * e.size()))];
          const std::string target = n == 40 && !sparse
                                         ? std::string("median <= 100 us: ") + Verdict(p.median_ns <= 100e3) +
                                               "; p99 <= 300 us: " + Verdict(p.p99_ns <= 300e3)
                                         : std::string();
          std::printf("%-34s %8.1f us %8.1f us %8d %8d %7.1f%% %10.2f   %s\n",
                      (std::string(SolverName(solver)) + ", " +
                       (states == std::string("loop") ? "closed loop" : "off the path") + ", N = " + std::to_string(n) +
                       (sparse ? ", sparse" : ""))
                          .c_str(),
                      p.median_ns * 1e-3, p.p99_ns * 1e-3, med, p99,
                      100.0 * car_limited_steps[key] / static_cast<double>(e.size()),
                      car_qp_changes[key] / static_cast<double>(e.size()), target.c_str());
        }
      }
    }
  }
  std::printf(
      "(off the path: each closed-loop state plus up to 0.5 m, 0.5 m and 0.25 rad; QP changes: active-set "
      "changes per step, summed over its ALM iterations)\n");
  std::printf(
      "(eval: evaluations of L(lambda) per step for newton and exact, iterations for alm; newton's bound: "
      "%d evaluations, past it the exact scan)\n",
      NewtonOptions<double>{}.max_evaluations);
}

Percentiles Measured(const std::string& name) { return results.count(name) ? results.at(name) : Percentiles{}; }

// The step, the ALM iteration and the lookup: medians and p99s, and the step's targets.
void PrintStepReport() {
  auto r = Measured;
  const Percentiles gen = r("step_p2/generated"), tab = r("step_p2/table_file");
  const Percentiles warm = r("step_p2/online_lmi_warm"), cold = r("step_p2/online_lmi_cold");
  std::printf("\n=== almmpc performance, one run (medians; p99 in brackets) ===\n");
  std::printf("%-44s %14s %14s   %s\n", "measure", "median", "p99", "target");
  auto row_us = [](const char* name, const Percentiles& p, const char* target) {
    std::printf("%-44s %11.2f us %11.2f us   %s\n", name, p.median_ns * 1e-3, p.p99_ns * 1e-3, target);
  };
  row_us("step p=2, generated table + ALM", gen, gen.median_ns <= 1000 ? "<= 1 us: met" : "<= 1 us: NOT met");
  row_us("step p=2, table file + ALM", tab, "");
  row_us("step p=2, online LMI (warm) + ALM", warm, "");
  row_us("step p=2, online LMI (cold) + ALM", cold, "");
  auto iteration_summary = [](const char* name, std::vector<int> it) {
    if (it.empty()) return;
    std::sort(it.begin(), it.end());
    double mean = 0;
    long at_limit = 0;
    for (int v : it) {
      mean += v;
      at_limit += v >= fixture->scenario.alm.max_iterations ? 1 : 0;
    }
    mean /= static_cast<double>(it.size());
    std::printf("%-44s %11d    %11d      mean %.1f, %.1f%% of steps stop on H = %d\n", name, it[it.size() / 2],
                it[std::min(it.size() - 1, static_cast<std::size_t>(0.99 * it.size()))], mean,
                100.0 * static_cast<double>(at_limit) / static_cast<double>(it.size()),
                fixture->scenario.alm.max_iterations);
  };
  iteration_summary("ALM iterations per step (generated)", alm_iterations);
  const Percentiles loop = r("step_p2/closed_loop"), forced = r("step_p2/forced_h");
  row_us("step p=2, closed-loop states (simulate trace)", loop, "");
  iteration_summary("ALM iterations per step (closed loop)", loop_iterations);
  row_us("step p=2, worst case: H = 100 iterations", forced, "the bound on the step");
  const Percentiles it_new = r("alm_iteration/double"), it_float = r("alm_iteration/float"),
                    it_old = r("alm_iteration/legacy_double");
  auto row_it = [](const char* name, const Percentiles& p, const std::string& target) {
    std::printf("%-44s %11.1f ns %11.1f ns   %s\n", name, p.median_ns / kForcedIterations, p.p99_ns / kForcedIterations,
                target.c_str());
  };
  const double per_iteration = it_new.median_ns / kForcedIterations;
  row_it("one ALM iteration, p=2, double", it_new,
         std::string("<= 40 ns: ") + Verdict(per_iteration <= 40.0) + "; " +
             std::to_string(it_old.median_ns / it_new.median_ns).substr(0, 4) + "x faster than the replaced kernel");
  row_it("one ALM iteration, p=2, float", it_float, "");
  row_it("one ALM iteration, p=2, replaced kernel", it_old, "(tests/online/legacy_alm_kernel.h)");
  for (const auto& [key, count] : forced_short)
    std::printf("  note: %d calls of %s stopped before H (non-finite)\n", count, key.c_str());
  const double ratio_warm = warm.median_ns / gen.median_ns, ratio_cold = cold.median_ns / gen.median_ns;
  std::printf("%-44s %13.0fx %14s   >= 1000x: %s\n", "online LMI warm / generated", ratio_warm, "",
              Verdict(ratio_warm >= 1000));
  std::printf("%-44s %13.0fx %14s   >= 1000x: %s\n", "online LMI cold / generated", ratio_cold, "",
              Verdict(ratio_cold >= 1000));
  const Percentiles lg = r("lookup/generated"), lt = r("lookup/table_file");
  std::printf("%-44s %11.1f ns %11.1f ns\n", "lookup, generated table", lg.median_ns / kLookupBatch,
              lg.p99_ns / kLookupBatch);
  std::printf("%-44s %11.1f ns %11.1f ns\n", "lookup, table file", lt.median_ns / kLookupBatch,
              lt.p99_ns / kLookupBatch);
}

// LMI (19) per point, Example 1 (MeasureLmi: cold = no warm start, phase I included).
void PrintLmiReport(const LmiFigures& lmi) {
  std::printf("%-44s %11.2f ms %14s   (%d headings; Ipopt certified %d of %d solves, warm start used %d of %d)\n",
              "LMI per point, CSDP max-margin (cold)", lmi.csdp_ms, "", lmi.points, lmi.certified, 4 * lmi.points,
              lmi.warm_used, 2 * lmi.points);
  auto lmi_row = [](const char* name, double ms, int iterations) {
    std::printf("%-44s %11.2f ms %14s   %d Ipopt iterations\n", name, ms, "", iterations);
  };
  lmi_row("LMI per point, Ipopt analytic center cold", lmi.center_cold_ms, lmi.center_cold_iterations);
  lmi_row("LMI per point, Ipopt analytic center warm", lmi.center_warm_ms, lmi.center_warm_iterations);
  lmi_row("LMI per point, Ipopt max-margin cold", lmi.max_margin_cold_ms, lmi.max_margin_cold_iterations);
  lmi_row("LMI per point, Ipopt max-margin warm", lmi.max_margin_warm_ms, lmi.max_margin_warm_iterations);
  const double cold_ratio = lmi.center_cold_ms / lmi.csdp_ms;
  const double mm_ratio = lmi.max_margin_cold_ms / lmi.csdp_ms, mm_warm_ratio = lmi.max_margin_warm_ms / lmi.csdp_ms;
  std::printf("%-44s %13.2fx %14s   <= 2x: %s\n", "LMI cold (phase I + center) / CSDP", cold_ratio, "",
              Verdict(cold_ratio <= 2.0));
  std::printf("%-44s %11.2f ms %14s   <= 1 ms: %s\n", "LMI analytic center warm", lmi.center_warm_ms, "",
              Verdict(lmi.center_warm_ms <= 1.0));
  std::printf("%-44s %13.2fx %14s   <= 3x: %s (warm %.2fx: %s; optima agree to %.1e)\n", "LMI max-margin cold / CSDP",
              mm_ratio, "", Verdict(mm_ratio <= 3.0), mm_warm_ratio, Verdict(mm_warm_ratio <= 3.0),
              lmi.worst_relative_difference);
}

// The step against the horizon, dense and sparse.
void PrintHorizonReport() {
  auto r = Measured;
  std::printf("\nper step against the horizon (ALM, Example 1, HorizonController):\n");
  std::printf("%5s %14s %14s %14s %14s %14s %14s %10s %10s\n", "p", "dense median", "dense p99", "sparse median",
              "sparse p99", "riccati median", "riccati p99", "dense/ric", "sparse/ric");
  for (int p : kHorizons) {
    const Percentiles d = r("horizon/dense/" + std::to_string(p)), s = r("horizon/sparse/" + std::to_string(p));
    const Percentiles q = r("horizon/riccati/" + std::to_string(p));
    std::printf("%5d %11.1f us %11.1f us %11.1f us %11.1f us %11.1f us %11.1f us %10.2f %10.2f\n", p,
                d.median_ns * 1e-3, d.p99_ns * 1e-3, s.median_ns * 1e-3, s.p99_ns * 1e-3, q.median_ns * 1e-3,
                q.p99_ns * 1e-3, d.median_ns / q.median_ns, s.median_ns / q.median_ns);
  }
  const double s16 = r("horizon/sparse/16").median_ns, s128 = r("horizon/sparse/128").median_ns;
  const double d64 = r("horizon/dense/64").median_ns, s64 = r("horizon/sparse/64").median_ns;
  std::printf("sparse 128/16 = %.2f (linear growth: <= 8): %s; sparse beats dense at p = 64: %s\n", s128 / s16,
              Verdict(s128 / s16 <= 8.0), Verdict(s64 < d64));
}

void PrintReport(const LmiFigures& lmi, const GridFigures& grid) {
  PrintStepReport();
  PrintLmiReport(lmi);
  PrintHorizonReport();
  std::printf("\n%-44s %11.2f s  peak RSS %.1f MiB (exit %d)   < 5 s: %s\n",
              "360-point grid + certification, 2 workers", grid.wall_s, grid.peak_rss_kib / 1024.0, grid.exit_code,
              Verdict(grid.wall_s < 5.0 && grid.exit_code == 0));
}

}  // namespace

int main(int argc, char** argv) {
  std::string cli = ALMMPC_CLI;
  std::vector<char*> args = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else if (!std::strcmp(argv[i], "--cli") && i + 1 < argc) {
      cli = argv[++i];
    } else {
      args.push_back(argv[i]);
    }
  }
  int gb_argc = static_cast<int>(args.size());
  benchmark::Initialize(&gb_argc, args.data());
  const std::string config = std::string(ALMMPC_SOURCE_DIR) + "/configs/example1-circle.json";
  // The grid run first: getrusage(RUSAGE_CHILDREN) then sees only its processes.
  const std::string out =
      (std::filesystem::temp_directory_path() / ("almmpc-bench-grid-" + std::to_string(getpid()) + ".json")).string();
  const GridFigures g = MeasureGrid(cli, config, out);
  std::filesystem::remove(out);
  Fixture f;
  f.scenario = LoadScenario(config);
  GridOptions grid;
  grid.phi_points = std::max(Example1CircleTable::kPhiPoints, 2);  // a reduced table has 1 heading point
  f.table = SolveGrid(f.scenario, grid);
  f.table.certification = CertifyTable(f.table, {});
  f.params = LmiParametersFromScenario(f.scenario);
  f.lmi.margin = f.scenario.lmi.margin;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> e(-0.2, 0.2);
  for (int k = 0; k < kSamples; ++k) {
    f.refs.push_back(f.scenario.reference.Sample(0.1 * k, f.scenario.vehicle.wheelbase_m));
    f.errors.emplace_back(e(rng), e(rng), e(rng));
  }
  {  // the closed loop: Example 1 from the paper's x(0), 15 s, with the generated table
    GeneratedSchedule<Example1CircleTable> schedule;
    SimulationOptions options;
    options.time_steps = false;
    const SimulationResult run = Simulate(f.scenario, schedule, options);
    for (const TraceRow& row : run.trace) {
      f.loop_refs.push_back(f.scenario.reference.Sample(row.t_s, f.scenario.vehicle.wheelbase_m));
      f.loop_errors.emplace_back(row.error[0], row.error[1], row.error[2]);
    }
    if (f.loop_errors.empty()) {
      std::fprintf(stderr, "almmpc_bench: the Example 1 simulation produced no trace\n");
      return 1;
    }
  }
  fixture = &f;
  CarFixture c;
  {  // car scale: car-loop's table and the states of its closed loop (30 s, kinematic plant)
    c.scenario = LoadScenario(std::string(ALMMPC_SOURCE_DIR) + "/configs/car-loop.json");
    GridOptions car_grid;
    car_grid.phi_points = c.scenario.grid.phi_points;
    car_grid.heading = c.scenario.grid.heading;
    Table table = SolveGrid(c.scenario, car_grid);
    table.certification = CertifyTable(table, {});
    c.schedule = std::make_unique<TableSchedule>(table);
    SimulationOptions options = SimulationOptions::FromScenario(c.scenario);
    options.time_steps = false;
    options.plant = PlantKind::kKinematic;
    options.duration_s = 30.0;
    const SimulationResult run = Simulate(c.scenario, *c.schedule, options);
    double previous = std::numeric_limits<double>::quiet_NaN();
    for (const TraceRow& row : run.trace) {
      c.refs.push_back(c.scenario.Sample(row.t_s));
      c.errors.emplace_back(row.error[0], row.error[1], row.error[2]);
      c.previous_steer.push_back(previous);
      previous = row.steer_rad;
    }
    if (!c.errors.empty()) car = &c;
  }
  Register();
  benchmark::RunSpecifiedBenchmarks();
  const LmiFigures lmi = MeasureLmi(f.scenario, quick ? 4 : 12);
  PrintReport(lmi, g);
  PrintCarReport();
  return 0;
}
