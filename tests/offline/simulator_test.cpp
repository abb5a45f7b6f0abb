// Closed-loop simulation: bit-reproducible, converging over 1,000 dropout seeds, and a
// kinematic plant that agrees with the linear error model to second order.
#include "sim/simulator.h"

#include <cmath>
#include <iostream>
#include <map>
#include <random>

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include "Example1CircleTable.hpp"
#include "offline/lmi/online_lmi_schedule.h"
#include "offline/tables/scenario_lmi.h"
#include "offline/tables/table_schedule.h"
#include "online/generated_schedule.h"
#include "online/minmax.h"
#include "sim/compare.h"
#include "sim/step_report.h"
#include "test_paths.h"

namespace almmpc {
namespace {

// One step of the kinematic model (1), forward Euler, written in error coordinates: the vehicle
// and the reference both advance by one Euler step from the operating point, so that
// x⁺ − (A x + B u) is of second order in (x, u) (where A_k, B_k of (3)–(4) come from).
std::array<double, 3> KinematicErrorStep(const std::array<double, 3>& x, const std::array<double, 2>& u,
                                         const OperatingPoint<double>& op, const VehicleParams<double>& vehicle) {
  const double t = vehicle.sample_time_s, l = vehicle.wheelbase_m;
  const double v_e = op.speed_mps + u[0], d_e = op.steer_rad + u[1], phi_e = op.heading_rad + x[2];
  const double v_d = op.speed_mps, d_d = op.steer_rad, phi_d = op.heading_rad;
  return {x[0] + t * (v_e * std::cos(phi_e) - v_d * std::cos(phi_d)),
          x[1] + t * (v_e * std::sin(phi_e) - v_d * std::sin(phi_d)),
          x[2] + t * (v_e * std::tan(d_e) - v_d * std::tan(d_d)) / l};
}

}  // namespace

TEST_CASE("seeded simulations are bit-reproducible", "[sim]") {
  const Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  for (PlantKind plant : {PlantKind::kLinear, PlantKind::kKinematic, PlantKind::kDynamic}) {
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = plant;
    o.time_steps = false;
    o.seed = 42;
    const SimulationResult a = Simulate(s, schedule, o);
    const SimulationResult b = Simulate(s, schedule, o);
    CHECK(TraceCsv(a.trace) == TraceCsv(b.trace));
    CHECK(a.summary.dump() == b.summary.dump());
    o.seed = 43;
    const SimulationResult c = Simulate(s, schedule, o);
    CHECK(TraceCsv(a.trace) != TraceCsv(c.trace));  // the seed matters
  }
}

TEST_CASE("the dropout sequence has the configured success probability", "[sim]") {
  int successes = 0;
  constexpr int kSamples = 200000;
  for (int k = 0; k < kSamples; ++k) successes += DropoutUniform(7, static_cast<std::uint64_t>(k)) < 0.9;
  // Binomial standard deviation √(n p (1−p)) ≈ 134: allow 5 of them.
  CHECK(std::abs(successes - 0.9 * kSamples) < 5 * 134);
}

TEST_CASE("Monte Carlo over 1,000 dropout seeds: Example 1 converges under alm, structured, nominal", "[sim][slow]") {
  const Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  // The exact robust solver is excluded: its optimum is U = 0 over much of the state space
  // (the unstructured Y can cancel any action, docs/design.md §6), and it does not converge in 15 s.
  for (SolverKind solver : {SolverKind::kAlm, SolverKind::kStructured, SolverKind::kNominal}) {
    double worst_final = 0;
    std::uint64_t worst_seed = 0;
    for (std::uint64_t seed = 1; seed <= 1000; ++seed) {
      SimulationOptions o = SimulationOptions::FromScenario(s);
      o.solver = solver;
      o.seed = seed;
      o.time_steps = false;
      const SimulationResult r = Simulate(s, schedule, o);
      const auto e = r.summary["final_error"].get<std::array<double, 3>>();
      const double norm = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
      if (norm > worst_final) worst_final = norm, worst_seed = seed;
    }
    std::cout << "Monte Carlo (1000 seeds, 15 s, linear plant) solver " << SolverName(solver)
              << ": worst final |error| = " << worst_final << " (seed " << worst_seed << ")\n";
    CHECK(worst_final < 1e-3);
  }
}

TEST_CASE("the kinematic plant agrees with the linear error model to second order", "[sim][model]") {
  const Scenario s = LoadScenario(test::Example2());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const OperatingPoint<double> op{3 * u(rng), 0.15 + 0.07 * u(rng), 0.9 * u(rng)};
    const std::array<double, 3> dx{u(rng), u(rng), u(rng)};
    const std::array<double, 2> du{u(rng), u(rng)};
    const StateMatrix<double> a = ErrorModelA(op, s.vehicle);
    const InputMatrix<double> b = ErrorModelB(op, s.vehicle);
    double difference[2];
    const double sizes[2] = {1e-2, 5e-3};
    for (int k = 0; k < 2; ++k) {
      const double h = sizes[k];
      const std::array<double, 3> x{h * dx[0], h * dx[1], h * dx[2]};
      const std::array<double, 2> v{h * du[0], h * du[1]};
      const auto kin = KinematicErrorStep(x, v, op, s.vehicle);
      const StateVector<double> lin = a * StateVector<double>(x[0], x[1], x[2]) + b * InputVector<double>(v[0], v[1]);
      difference[k] =
          std::sqrt(std::pow(kin[0] - lin[0], 2) + std::pow(kin[1] - lin[1], 2) + std::pow(kin[2] - lin[2], 2));
    }
    // Halving the error divides a second-order difference by 4 (3 to 5 allows the third-order term).
    const double ratio = difference[0] / difference[1];
    INFO("trial " << trial << ": differences " << difference[0] << ", " << difference[1] << ", ratio " << ratio);
    CHECK(ratio > 3.0);
    CHECK(ratio < 5.0);
    CHECK(difference[0] < 1e-3);
  }
}

TEST_CASE("step report with the slip feedforward: the steady slip angle is the step's equilibrium", "[sim][slip]") {
  // `step` builds its reference sample from the operating point; the feedforward reads its κ, so
  // the sample must keep δ_d = atan(l κ) (with κ left at 0 the heading offset would be 0 and
  // Δδ = −δ_d).
  Scenario s = LoadScenario(test::Example1());
  s.slip_compensation = SlipCompensation::kFeedforward;
  GeneratedSchedule<Example1CircleTable> table;
  const ControllerConfig<double> config = ControllerConfigFromScenario(s, SolverKind::kNewton);
  const OperatingPoint<double> op = s.DefaultOperatingPoint(0.0);
  ReferenceSample<double> ref;
  ref.speed_mps = op.speed_mps;
  ref.steer_rad = op.steer_rad;
  ref.curvature_per_m = std::tan(op.steer_rad) / s.vehicle.wheelbase_m;
  const double alpha_r = SlipFeedforwardAt(config.slip, ref, s.vehicle.wheelbase_m).heading_rad;
  REQUIRE(alpha_r > 0);
  const nlohmann::json at_slip = StepReport(s, table, SolverKind::kNewton, 0.0, {0, 0, alpha_r});
  CHECK(at_slip["status"] == "ok");
  CHECK(std::hypot(at_slip["u"][0].get<double>(), at_slip["u"][1].get<double>()) < 1e-12);
  // Without the slip angle the body points out of the turn: the step steers into it.
  const nlohmann::json straight = StepReport(s, table, SolverKind::kNewton, 0.0, {0, 0, 0});
  CHECK(straight["u"][1].get<double>() > 0);
}

TEST_CASE("step report keys: the generated table against the online LMI within its interpolation bound", "[sim]") {
  const Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> a;
  const nlohmann::json step = StepReport(s, a, SolverKind::kAlm, 0.0, {-0.1, -0.2, 0.2});
  for (const char* key :
       {"solver", "W", "alpha_u", "f", "U", "u", "lambda", "lambda_lower", "cost", "iterations", "status"}) {
    CHECK(step.contains(key));
  }
  // The step applies the solver's input; it names the iteration limit when alm stopped on H.
  const bool at_limit = step["solver_status"] == "max-iterations";
  CHECK(step["status"] == (at_limit ? "iteration-limit" : "ok"));
  CHECK(step["fallback"] == "none");
  if (at_limit) CHECK(step["iterations"].get<int>() == s.alm.max_iterations);
  CHECK(step["lambda"].get<double>() > step["lambda_lower"].get<double>());
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.duration_s = 2;
  // The generated table against LMI (19) solved online at every step. The committed Example 1
  // table is reduced: one node at heading 0, rotated exactly to each heading (docs/design.md §4),
  // so the two schedules differ by the online solve's tolerance only (the bound the codegen test
  // holds the reduced header to against 1,000 independent solves).
  using T = Example1CircleTable;
  static_assert(T::kHeading == HeadingForm::kReduced, "generated/ holds the reduced Example 1 table");
  constexpr double w_bound = 1e-7;
  LmiOptions lmi;
  lmi.objective = s.lmi.objective;
  lmi.margin = s.lmi.margin;
  OnlineLmiSchedule online(LmiParametersFromScenario(s), lmi);
  const Comparison c = CompareSchedules(s, a, online, o);
  const double w_error = c.summary["max_rel_W_error"].get<double>();
  std::cout << "generated table vs online LMI over 2 s: max relative W error " << w_error << " (bound " << w_bound
            << "), max |u| difference " << c.summary["max_abs_u_error"].get<double>() << "\n";
  CHECK(c.summary["steps"].get<std::size_t>() == 20u);
  // LMI (19) was solved at every step that had a measurement (a dropout step looks nothing up).
  int measured = 0;
  for (std::uint64_t k = 0; k < 20; ++k) measured += DropoutUniform(o.seed, k) < s.success_probability;
  CHECK(online.lookups() == measured);
  CHECK(online.failed_lookups() == 0);
  CHECK(w_error <= w_bound);
  CHECK(std::isfinite(c.summary["max_abs_u_error"].get<double>()));
  CHECK(c.summary.contains("speedup"));
}

TEST_CASE("the online LMI counts its failed lookups and keeps why the first failed", "[sim][lmi]") {
  const Scenario s = LoadScenario(test::Example1());
  LmiOptions lmi;
  lmi.objective = s.lmi.objective;
  lmi.margin = s.lmi.margin;
  OnlineLmiSchedule online(LmiParametersFromScenario(s), lmi);
  ScheduleEntry<double> entry;
  const OperatingPoint<double> good = s.DefaultOperatingPoint(0.3);
  CHECK(online.Lookup({std::nan(""), good.speed_mps, good.steer_rad}, &entry) == ScheduleStatus::kUnavailable);
  CHECK(online.last_error() == "the operating point is not finite");
  CHECK(online.Lookup(good, &entry) == ScheduleStatus::kOk);
  CHECK(online.last_error().empty());
  CHECK(online.lookups() == 2);
  CHECK(online.failed_lookups() == 1);
  CHECK(online.first_error() == "the operating point is not finite");
  // An infeasible LMI: the status and the solver's detail.
  lmi.margin = 0.99;
  OnlineLmiSchedule strict(LmiParametersFromScenario(s), lmi);
  CHECK(strict.Lookup(good, &entry) == ScheduleStatus::kUnavailable);
  CHECK(strict.last_error().find("LMI (19) is infeasible at (phi 0.3") == 0);
  CHECK(strict.failed_lookups() == 1);
}

}  // namespace almmpc

namespace almmpc {

TEST_CASE(
    "horizons other than 1 and 2 and the preview horizons simulate with HorizonController on alm, limits and preview",
    "[sim][horizon]") {
  Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.duration_s = 3.0;
  for (int p : {3, 17}) {  // the dense path, then the sparse path (neither is in kPreviewHorizons)
    s.horizon = p;
    const SimulationResult r = Simulate(s, schedule, o);
    REQUIRE(r.trace.size() == 30);
    int solved = 0;  // steps that applied the solver's input: ok, or alm stopped at H
    for (const TraceRow& row : r.trace) {
      REQUIRE(std::isfinite(row.u[0]));
      REQUIRE(std::isfinite(row.u[1]));
      REQUIRE(std::isfinite(row.cost));
      solved += row.status == std::string("ok") || row.status == std::string("iteration-limit") ? 1 : 0;
    }
    CHECK(solved + r.summary["dropouts"].get<int>() == 30);
    // The inputs steer: the position error at 3 s is below the start's (a finite but wrong input,
    // zero or of the wrong sign, leaves it where it was or drives it away).
    auto position_error = [](const TraceRow& row) { return std::hypot(row.error[0], row.error[1]); };
    INFO("p = " << p << ": position error " << position_error(r.trace.front()) << " m at 0 s, "
                << position_error(r.trace.back()) << " m at 3 s");
    CHECK(position_error(r.trace.back()) < 0.5 * position_error(r.trace.front()));
  }
  o.solver = SolverKind::kExact;
  CHECK_THROWS_WITH(Simulate(s, schedule, o), Catch::Contains("runs only with the alm and newton solvers"));
  o.solver = SolverKind::kAlm;
  // With the limits on every stage and the prediction along the path (HorizonController's QP):
  // every applied steering meets the limits, and the loop still closes.
  s.preview = true;
  s.limits.steer_max_rad = 1.2;
  s.limits.steer_rate_max_radps = 4.0;
  s.alm.safeguard = AlmSafeguard::kBracket;
  o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.duration_s = 3.0;
  for (double& e : s.simulation.initial_error) e *= 0.25;
  o.initial_error = s.simulation.initial_error;
  o.plant = PlantKind::kKinematic;
  for (int p : {3, 17}) {
    s.horizon = p;
    const SimulationResult r = Simulate(s, schedule, o);
    REQUIRE(r.trace.size() == 30);
    CHECK(r.summary["command_violations"].get<int>() == 0);
    CHECK(r.summary["solver_violations"].get<int>() == 0);
    auto position_error = [](const TraceRow& row) { return std::hypot(row.error[0], row.error[1]); };
    INFO("p = " << p << " with preview and limits: position error " << position_error(r.trace.front()) << " m at 0 s, "
                << position_error(r.trace.back()) << " m at 3 s");
    CHECK(position_error(r.trace.back()) < 0.5 * position_error(r.trace.front()));
  }
}

TEST_CASE("the preview horizons run Controller<P> with every solver and the limits and the prediction along the path",
          "[sim][horizon][preview]") {
  Scenario s = LoadScenario(test::Example1());
  for (double& e : s.simulation.initial_error) e *= 0.25;  // on the kinematic plant, as the plant test
  GeneratedSchedule<Example1CircleTable> schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.duration_s = 3.0;
  s.limits.steer_max_rad = 1.2;
  s.limits.steer_rate_max_radps = 4.0;
  o.plant = PlantKind::kKinematic;
  s.horizon = kPreviewHorizons[0];
  std::map<std::string, double> final_error;
  for (bool preview : {false, true}) {
    for (SolverKind solver : {SolverKind::kAlm, SolverKind::kNominal, SolverKind::kExact, SolverKind::kNewton}) {
      s.preview = preview;
      o.solver = solver;
      const SimulationResult r = Simulate(s, schedule, o);
      REQUIRE(r.trace.size() == 30);
      INFO("preview " << preview << ", solver " << SolverName(solver));
      CHECK(r.summary["command_violations"].get<int>() == 0);
      auto position_error = [](const TraceRow& row) { return std::hypot(row.error[0], row.error[1]); };
      // Algorithm 1 and the nominal solver join; on Example 1 the exact multiplier of the min-max
      // sits near λ = ∞ (U ≈ 0, the pinned steps of docs/controller.md) at p = 2 already, so for
      // exact and newton only finiteness and the limits are properties of the step.
      if (solver == SolverKind::kAlm || solver == SolverKind::kNominal)
        CHECK(position_error(r.trace.back()) < 0.5 * position_error(r.trace.front()));
      for (const TraceRow& row : r.trace) {
        REQUIRE(std::isfinite(row.cost));
        REQUIRE(std::isfinite(row.u[0]));
        REQUIRE(std::isfinite(row.u[1]));
      }
      final_error[std::string(SolverName(solver)) + (preview ? "+preview" : "")] = position_error(r.trace.back());
    }
  }
  // The preview is applied: the circle's stages are the same operating point rotated, so the
  // prediction along the path differs from the held one and so does the run.
  CHECK(final_error["alm"] != final_error["alm+preview"]);
}

TEST_CASE("a prediction step of m samples runs on both controllers, within the limits, and changes the plan",
          "[sim][horizon][preview]") {
  Scenario s = LoadScenario(test::Example1());
  for (double& e : s.simulation.initial_error) e *= 0.25;
  GeneratedSchedule<Example1CircleTable> schedule;
  s.preview = true;
  s.limits.steer_max_rad = 1.2;
  s.limits.steer_rate_max_radps = 4.0;
  s.alm.safeguard = AlmSafeguard::kBracket;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.duration_s = 3.0;
  o.plant = PlantKind::kKinematic;
  // p = 5 runs Controller<5>, p = 3 HorizonController.
  for (int p : {kPreviewHorizons[0], 3}) {
    s.horizon = p;
    std::vector<double> first_steer;
    for (int m : {1, 3}) {
      s.prediction_step = m;
      const SimulationResult r = Simulate(s, schedule, o);
      REQUIRE(r.trace.size() == 30);
      INFO("p = " << p << ", prediction step " << m);
      CHECK(r.summary["command_violations"].get<int>() == 0);
      auto position_error = [](const TraceRow& row) { return std::hypot(row.error[0], row.error[1]); };
      CHECK(position_error(r.trace.back()) < 0.5 * position_error(r.trace.front()));
      first_steer.push_back(r.trace[1].u[1]);
    }
    CHECK(first_steer[0] != first_steer[1]);  // the longer stages change the plan
  }
}

}  // namespace almmpc

namespace almmpc {

TEST_CASE("physical plants in the closed loop: Example 1 on the RK4 kinematic and the dynamic bicycle",
          "[sim][plant]") {
  // From a quarter of the paper's x(0). From the paper's x(0) itself the commanded steering
  // passes ±90° and the loop on a nonlinear plant amplifies differences of 1e-10 (the gridded
  // and the reduced table, or LMI (19) solved online) into different outcomes within 15 s
  // (docs/reproduction.md): no property of the controller could be asserted there.
  Scenario s = LoadScenario(test::Example1());
  for (double& e : s.simulation.initial_error) e *= 0.25;
  GeneratedSchedule<Example1CircleTable> schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  std::map<std::string, std::vector<TraceRow>> traces;
  for (PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    o.plant = plant;
    const SimulationResult r = Simulate(s, schedule, o);
    CHECK(r.summary["plant"] == ToString(plant));
    const auto e = r.summary["final_error"].get<std::array<double, 3>>();
    const double norm = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    std::cout << "Example 1, 15 s, seed 1, " << ToString(plant) << " plant: final |error| = " << norm
              << ", RMS position " << r.summary["rms_error"]["position_m"] << " m\n";
    CHECK(norm < 1e-2);
    // The trace's vehicle pose is the plant's rear axle; the error is measured against it.
    for (std::size_t k = 0; k < r.trace.size(); ++k) {
      const TraceRow& row = r.trace[k];
      REQUIRE(row.vehicle[0] - row.reference[0] == Approx(row.error[0]).margin(1e-12));
      REQUIRE(row.vehicle[1] - row.reference[1] == Approx(row.error[1]).margin(1e-12));
    }
    traces[ToString(plant)] = r.trace;
  }
  // Example 1 drives at 0.4 m/s: the dynamic plant runs its kinematic model, identically, until
  // a correction first takes the applied speed to Plant::kKinematicBelowMps.
  const std::vector<TraceRow>& kin = traces["kinematic"];
  const std::vector<TraceRow>& dyn = traces["dynamic"];
  std::size_t first_fast = 0;
  while (first_fast < dyn.size() && dyn[first_fast].speed_mps < Plant::kKinematicBelowMps) ++first_fast;
  INFO("first sample at >= 1 m/s: " << first_fast);
  REQUIRE(first_fast > 0);
  for (std::size_t k = 0; k <= first_fast && k < dyn.size(); ++k) {  // row k holds the pose before step k
    REQUIRE(dyn[k].vehicle == kin[k].vehicle);
    REQUIRE(dyn[k].u == kin[k].u);
  }
}

TEST_CASE("the scenario's lag and delay reach the plant and slow the convergence", "[sim][plant]") {
  Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  s.simulation.plant = PlantKind::kKinematic;
  s.simulation.steer_time_constant_s = 0.2;
  s.simulation.input_delay_s = 0.1;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  CHECK(o.plant_params.steer_time_constant_s == 0.2);
  CHECK(o.plant_params.input_delay_s == 0.1);
  o.time_steps = false;
  // The mean over dropout seeds: one seed's RMS swings between 0.05 m and 1.5 m on this quantised
  // loop (a last-digit change of the step moves a quantiser level), so a single run cannot show it.
  constexpr int kSeeds = 10;
  double rms_lagged = 0, rms_ideal = 0;
  SimulationResult lagged;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    SimulationOptions with_lag = o;
    with_lag.seed = static_cast<std::uint64_t>(seed);
    SimulationOptions ideal_actuator = with_lag;
    ideal_actuator.plant_params.steer_time_constant_s = 0;
    ideal_actuator.plant_params.input_delay_s = 0;
    SimulationResult run = Simulate(s, schedule, with_lag);
    rms_lagged += run.summary["rms_error"]["position_m"].get<double>() / kSeeds;
    rms_ideal += Simulate(s, schedule, ideal_actuator).summary["rms_error"]["position_m"].get<double>() / kSeeds;
    if (seed == 1) lagged = std::move(run);
  }
  std::cout << "Example 1, kinematic plant, mean RMS position error over " << kSeeds << " seeds: ideal actuator "
            << rms_ideal << " m, τ = 0.2 s and 0.1 s delay " << rms_lagged << " m\n";
  const auto e = lagged.summary["final_error"].get<std::array<double, 3>>();
  std::cout << "  final |error| with lag and delay (seed 1) " << std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            << "\n";
  CHECK(rms_lagged > rms_ideal);
  for (const TraceRow& row : lagged.trace) {
    REQUIRE(std::isfinite(row.error[0]));
    REQUIRE(std::isfinite(row.error[2]));
  }
}

}  // namespace almmpc
