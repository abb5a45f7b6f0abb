// Car scale end to end: each shipped car configuration grids, certifies, generates code and
// completes on the kinematic and dynamic plants within its limits; the track metrics against
// independent computations; tables derived from the reference cover it.
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "Example1CircleTable.hpp"
#include "offline/scenario/scenario.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"
#include "online/generated_schedule.h"
#include "sim/baselines.h"
#include "sim/gates.h"
#include "sim/plant.h"
#include "sim/run_summary.h"
#include "sim/simulator.h"
#include "test_paths.h"

namespace almmpc {
namespace {

namespace fs = std::filesystem;

// A limit holds when the applied input is within it to the QP's rounding.
constexpr double kLimitSlack = 1e-9;

// The table of `s`, gridded and certified, as a schedule.
TableSchedule CertifiedSchedule(const Scenario& s) {
  Table table = SolveGrid(s, GridOptionsFor(s));
  table.certification = CertifyTable(table, {});
  return TableSchedule(std::move(table));
}

// One closed loop of `s` on `plant` with the step timer off; `channel`: the channel's success
// probability (unset: the scenario's design value).
SimulationResult RunOn(const Scenario& s, Schedule<double>& schedule, PlantKind plant,
                       std::optional<double> channel = std::nullopt) {
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.plant = plant;
  o.time_steps = false;
  if (channel) o.channel_success_probability = channel;
  return Simulate(s, schedule, o);
}

int Run(const std::string& args, const fs::path& log) {
  const std::string command = std::string(ALMMPC_CLI) + " " + args + " >" + log.string() + " 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// The columns of trace.csv by header name.
struct Trace {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  int Column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    FAIL("no column " << name);
    return -1;
  }
};
Trace ReadTrace(const fs::path& path) {
  Trace t;
  std::ifstream in(path);
  std::string line, cell;
  std::getline(in, line);
  for (std::stringstream ss(line); std::getline(ss, cell, ',');) t.header.push_back(cell);
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (std::stringstream ss(line); std::getline(ss, cell, ',');) row.push_back(std::strtod(cell.c_str(), nullptr));
    t.rows.push_back(row);
  }
  return t;
}

struct Work {
  fs::path dir;
  Work() : dir(fs::temp_directory_path() / ("almmpc-tracking-" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Work() { fs::remove_all(dir); }
};

TEST_CASE("car configurations: grid, certify, codegen, simulate on both plants within the limits", "[tracking][slow]") {
  Work work;
  for (const char* name : {"car-circle", "car-double-lane-change", "car-loop"}) {
    INFO(name);
    const std::string config = test::SourcePath(std::string("configs/") + name + ".json");
    const fs::path table = work.dir / (std::string(name) + ".table.json");
    REQUIRE(Run("grid --config " + config + " --out " + table.string(), work.dir / "grid.log") == 0);
    REQUIRE(Run("certify --config " + config + " --table " + table.string(), work.dir / "certify.log") == 0);
    CHECK(ReadJson(work.dir / "certify.log")["certified"] == true);
    fs::create_directories(work.dir / "gen");
    REQUIRE(Run("codegen --table " + table.string() + " --name CarTable --out-dir " + (work.dir / "gen").string(),
                work.dir / "codegen.log") == 0);
    CHECK(fs::exists(work.dir / "gen" / "CarTable.hpp"));
    const Scenario scenario = LoadScenario(config);
    for (const char* plant : {"kinematic", "dynamic"}) {
      INFO(plant);
      const fs::path out = work.dir / (std::string(name) + "-" + plant);
      REQUIRE(Run("simulate --config " + config + " --table " + table.string() + " --plant " + plant + " --out-dir " +
                      out.string() + " --no-plot",
                  work.dir / "simulate.log") == 0);
      const nlohmann::json summary = ReadJson(out / "summary.json");
      CHECK(summary["completed"] == true);
      CHECK(summary["command_violations"] == 0);
      CHECK(summary["solver_violations"] == 0);
      CHECK(summary["clamped_lookups"] == 0);
      CHECK(summary["dropouts"].get<int>() > 0);  // γ̄ = 0.9 dropouts happened
      // The applied steering and its rate, recomputed from the trace, against the limits; and the
      // solver's own command δ_d + u_δ, before any quantising or clamp, on every step it was sent.
      const Trace trace = ReadTrace(out / "trace.csv");
      const int steer = trace.Column("delta_e_rad"), gamma = trace.Column("gamma");
      const int steer_d = trace.Column("delta_d_rad"), u_steer = trace.Column("u_delta_rad");
      const int steer_ff = trace.Column("steer_ff_rad");
      double previous = scenario.Sample(0.0).steer_rad, steer_max = 0, rate_max = 0, command_excess = 0;
      for (const std::vector<double>& row : trace.rows) {
        steer_max = std::max(steer_max, std::abs(row[steer]));
        rate_max = std::max(rate_max, std::abs(row[steer] - previous) / scenario.vehicle.sample_time_s);
        if (row[gamma] == 1) {
          const double command = row[steer_d] + row[steer_ff] + row[u_steer];
          command_excess = std::max(
              {command_excess, std::abs(command) - scenario.limits.steer_max_rad,
               std::abs(command - previous) / scenario.vehicle.sample_time_s - scenario.limits.steer_rate_max_radps});
        }
        previous = row[steer];
      }
      CHECK(command_excess <= 1e-6);
      CHECK(steer_max <= scenario.limits.steer_max_rad + kLimitSlack);
      CHECK(rate_max <= scenario.limits.steer_rate_max_radps * (1 + 1e-9) + kLimitSlack);
      if (scenario.path && !scenario.path->gates().empty() && std::string(plant) == "kinematic")
        CHECK(summary["gates_hit"] == 0);  // 2.3 cm of lateral error against 0.21 m of room per side
      CHECK(summary["steer_rad"]["max_abs"].get<double>() == Approx(steer_max).margin(1e-12));
      CHECK(summary["steer_rate_radps"]["max_abs"].get<double>() == Approx(rate_max).epsilon(1e-9));
    }
  }
}

TEST_CASE(
    "car-loop from a large initial error, the steering-rate limit active at once: the car default completes, "
    "Algorithm 1 is trapped",
    "[tracking][trap]") {
  // The trap of docs/controller.md: with an active limit Algorithm 1's first λ step jumps to
  // ~1e10 and the correction stays near zero. The car default (newton) must complete the lap on
  // both plants with no pinned step; the paper's Algorithm 1 on the same run is shown trapped, so
  // this test can see the trap.
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  REQUIRE(s.solver == SolverKind::kNewton);
  s.simulation.initial_error = {0.0, 1.5, 0.15};
  TableSchedule schedule = CertifiedSchedule(s);
  for (PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    INFO("plant " << ToString(plant));
    // The dynamic plant from 1 m: from 1.5 m and 0.15 rad the p = 2 mpc falls into a rate-limited
    // swing on it that grows until the run stops, with or without dropouts (docs/tracking.md, Not
    // done); at the seed's 0.9 channel the zero rule's u = 0 steps happened to damp it.
    if (plant == PlantKind::kDynamic) s.simulation.initial_error = {0.0, 1.0, 0.1};
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = plant;
    o.time_steps = false;
    o.duration_s = 25.0;
    const SimulationResult run = Simulate(s, schedule, o);
    INFO(run.summary.dump());
    CHECK(run.summary["aborted"].is_null());
    CHECK(run.summary["pinned_steps"] == 0);
    CHECK(run.summary["solver"] == "newton");
    int rate_limited = 0;
    for (std::size_t k = 0; k < 10 && k < run.trace.size(); ++k)
      rate_limited += (run.trace[k].limits_active & kLimitSteerRate) != 0;
    CHECK(rate_limited >= 3);  // the first steps meet the rate limit
    // Converged by the end: to centimetres on the kinematic plant; the dynamic plant keeps the steady
    // slip offset the kinematic error model has no state for (about 6 cm here).
    CHECK(std::abs(run.trace.back().lateral_error_m) < (plant == PlantKind::kKinematic ? 0.05 : 0.15));
    o.solver = SolverKind::kAlm;
    const SimulationResult trapped = Simulate(s, schedule, o);
    CHECK(trapped.summary["pinned_steps"].get<int>() > 0);
    CHECK(trapped.summary["lambda_max"].get<double>() > 1e6 * trapped.trace.front().lambda_lower);
  }
}

// The corrections the quantiser rounds to zero, counted by the summary, against a count taken from
// the trace alone: a transmitted step whose applied input equals the reference's (plus the slip
// feedforward) although the controller's correction was not zero. No delay, lag or synthetic error
// here, so the applied input is the reference's plus q_u(u).
struct ZeroedCount {
  int speed = 0, steer = 0;
};
ZeroedCount ZeroedFromTrace(const std::vector<TraceRow>& trace) {
  ZeroedCount c;
  for (const TraceRow& r : trace) {
    if (r.gamma != 1) continue;
    c.speed += r.u[0] != 0.0 && r.speed_mps == r.reference_speed_mps;
    c.steer += r.u[1] != 0.0 && r.steer_rad == r.reference_steer_rad + r.steer_feedforward_rad;
  }
  return c;
}

TEST_CASE(
    "car-loop's join: the summary counts the steering corrections the one mu of (15) rounds to zero, fewer with "
    "a finer quantiser",
    "[tracking][quantizer]") {
  // car-loop starts 0.49 m along the track and 0.11 m across it: the speed correction of the
  // along-track catch-up sets μ = ‖u‖/(√α_u M_u), and a steering correction below about 8 % of it
  // is transmitted as zero (docs/benchmark.md, "What the kinematic loop's misses are made of").
  // In units of the weights, D = diag(1, √(q_v/q_δ)) (quantizer.input_units), μ is measured in
  // u′ = D⁻¹u, where the steering correction weighs as much as the speed's: fewer are zeroed.
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  std::vector<int> steer_zeroed;
  struct Channel {
    double error_bound;
    std::array<double, 2> units;
  };
  const double weights_unit = std::sqrt(s.q2[0] / s.q2[1]);
  for (const Channel c : {Channel{1.0, {1.0, 1.0}}, Channel{0.1, {1.0, 1.0}}, Channel{1.0, {1.0, weights_unit}}}) {
    INFO("Δ_u = " << c.error_bound << ", D = diag(" << c.units[0] << ", " << c.units[1] << ")");
    s.error_bound = c.error_bound;
    s.input_units = c.units;
    TableSchedule schedule = CertifiedSchedule(s);
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = PlantKind::kKinematic;
    o.time_steps = false;
    o.duration_s = 4.0;
    const SimulationResult run = Simulate(s, schedule, o);
    const ZeroedCount brute = ZeroedFromTrace(run.trace);
    const nlohmann::json& zeroed = run.summary["quantizer_zeroed_steps"];
    INFO(zeroed.dump());
    CHECK(zeroed["speed"].get<int>() == brute.speed);
    CHECK(zeroed["steer"].get<int>() == brute.steer);
    CHECK(run.summary["command_violations"] == 0);
    steer_zeroed.push_back(brute.steer);
  }
  CHECK(steer_zeroed[0] > 0);
  CHECK(steer_zeroed[1] < steer_zeroed[0]);
  CHECK(steer_zeroed[2] < steer_zeroed[0]);
}

TEST_CASE("RunWarnings: the min-max's U* = 0 on more than a tenth of the mpc's solved steps", "[tracking][warnings]") {
  auto summary = [](const std::string& controller, int ok, int limit, int at_infinity) {
    nlohmann::json j;
    j["controller"] = controller;
    j["statuses"] = {{"ok", ok}, {"iteration-limit", limit}, {"dropout", 50}};
    j["lambda_at_infinity_steps"] = at_infinity;
    j["horizon"] = 10;
    return j;
  };
  CHECK(RunWarnings(summary("mpc", 90, 10, 10)).empty());  // a tenth exactly: not above it
  const std::vector<std::string> w = RunWarnings(summary("mpc", 90, 10, 11));
  REQUIRE(w.size() == 1);
  CHECK(w[0].find("11 of 100 solved steps") != std::string::npos);
  CHECK(w[0].find("horizon 10") != std::string::npos);
  CHECK(RunWarnings(summary("pure-pursuit", 90, 10, 90)).empty());  // a baseline solves no min-max
  CHECK(RunWarnings(summary("mpc", 0, 0, 0)).empty());

  // The closed loop: car-loop at horizon 10 with preview answers U* = 0 on most steps, at horizon 2
  // on none (docs/tracking.md, "The robust plan at long horizons"), in the paper's input units.
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  s.input_units = {1.0, 1.0};
  for (int horizon : {2, 10}) {
    INFO("horizon " << horizon);
    s.horizon = horizon;
    s.preview = horizon > 2;
    TableSchedule schedule = CertifiedSchedule(s);
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = PlantKind::kKinematic;
    o.time_steps = false;
    o.duration_s = 10.0;
    nlohmann::json run = Simulate(s, schedule, o).summary;
    run["horizon"] = horizon;
    INFO(run.dump());
    CHECK(RunWarnings(run).size() == (horizon == 2 ? 0u : 1u));
  }
}

TEST_CASE(
    "car-loop with 0.25 s of input delay and a 0.3 s steering lag: the mpc that knows them completes, the one "
    "that does not leaves the road",
    "[tracking][actuator]") {
  // issue 22's case: every run without the model leaves the road within seconds. With the
  // actuator predictor (online/actuator.h) the lap completes on both plants, and still does when
  // the car's delay and lag are half or one and a half times what the controller was told.
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  TableSchedule schedule = CertifiedSchedule(s);
  struct Case {
    double known_delay_s, known_tau_s, plant_delay_s, plant_tau_s;
    bool completes;
  };
  for (PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    for (const Case c : {Case{0, 0, 0.25, 0.3, false}, Case{0.25, 0.3, 0.25, 0.3, true},
                         Case{0.25, 0.3, 0.125, 0.15, true}, Case{0.25, 0.3, 0.375, 0.45, true}}) {
      INFO("plant " << ToString(plant) << "; known " << c.known_delay_s << " s, " << c.known_tau_s << " s; plant "
                    << c.plant_delay_s << " s, " << c.plant_tau_s << " s");
      Scenario run_scenario = s;
      run_scenario.actuator = {c.known_delay_s, c.known_tau_s};
      run_scenario.simulation.input_delay_s = c.plant_delay_s;
      run_scenario.simulation.steer_time_constant_s = c.plant_tau_s;
      run_scenario.slip_compensation =
          plant == PlantKind::kDynamic ? SlipCompensation::kFeedforward : SlipCompensation::kNone;
      REQUIRE(PlantParams::FromScenario(run_scenario).input_delay_s == c.plant_delay_s);
      const SimulationResult run = RunOn(run_scenario, schedule, plant);
      INFO(run.summary["lateral_error_m"].dump());
      CHECK(run.summary["aborted"].is_null() == c.completes);
      if (!c.completes) continue;
      CHECK(run.summary["completed"] == true);
      CHECK(run.summary["command_violations"] == 0);
      // Measured 0.023-0.026 m known, 0.02-0.08 m at half, 0.14-0.63 m at one and a half.
      const double bound = c.plant_delay_s > c.known_delay_s ? 1.0 : 0.1;
      CHECK(run.summary["lateral_error_m"]["rms"].get<double>() < bound);
      // No chatter: after the first tenth of the run, the applied steering's rate changes sign
      // (above 0.1 rad/s) on few samples. Holding c(k-1) over the lead flipped it on 0.94 of them
      // at the rate limit (a loop at the Nyquist frequency); the mean of the last two measured 0.18.
      if (c.plant_delay_s == c.known_delay_s) {
        const auto& trace = run.trace;
        std::size_t flips = 0, counted = 0;
        for (std::size_t k = trace.size() / 10 + 1; k < trace.size(); ++k, ++counted)
          flips += trace[k].steer_rate_radps * trace[k - 1].steer_rate_radps < 0 &&
                   std::abs(trace[k].steer_rate_radps) > 0.1;
        REQUIRE(counted > 0);
        CHECK(static_cast<double>(flips) / static_cast<double>(counted) < 0.4);
      }
    }
  }
  // The linear plant is the error model, whose input acts at once: the model is refused there.
  Scenario linear = s;
  linear.actuator = {0.25, 0.3};
  SimulationOptions o = SimulationOptions::FromScenario(linear);
  o.plant = PlantKind::kLinear;
  CHECK_THROWS_WITH(Simulate(linear, schedule, o), Catch::Contains("vehicle.input_delay_s"));
}

TEST_CASE(
    "the double lane change with a plant delay 1.5 times the told one: the mpc identifies it within the default "
    "or a stated range and completes, the one told the delay alone falls behind",
    "[tracking][actuator][identifier]") {
  // Sweep B's hardest row (docs/tracking.md, "Delay and lag"): told d = 0.25 s, the plant 0.375 s.
  // The predictor alone ([d, d]: the told delay, not identified) oscillates at the steering-rate
  // limit, hits gates and ends behind; by default ([0.5 d, 1.5 d]) or told that the delay lies in
  // [0.125, 0.375] s the controller identifies it (online/actuator_identifier.h).
  // In the paper's input units: in the shipped ones (quantizer.input_units) the told delay alone
  // also completes this row, with 0.38 m settled RMS (bench/tracking --sweeps, sweep B), and loses
  // it at τ = 0.1 s.
  Scenario s = LoadScenario(test::SourcePath("configs/car-double-lane-change.json"));
  s.input_units = {1.0, 1.0};
  TableSchedule schedule = CertifiedSchedule(s);
  s.actuator = {0.25, 0.0};
  s.simulation.input_delay_s = 0.375;
  s.simulation.steer_time_constant_s = 0.0;
  s.slip_compensation = SlipCompensation::kNone;
  s.input_delay_range_s = std::array<double, 2>{0.25, 0.25};
  const SimulationResult told = RunOn(s, schedule, PlantKind::kKinematic);
  INFO("told: " << told.summary["lateral_error_m"].dump() << " " << told.summary["end"]);
  CHECK(told.summary["completed"] == false);
  CHECK(!told.summary.contains("identified_input_delay_s"));
  for (const bool by_default : {true, false}) {
    INFO((by_default ? "the default range" : "the range [0.125, 0.375] s"));
    if (by_default)
      s.input_delay_range_s.reset();
    else
      s.input_delay_range_s = std::array<double, 2>{0.125, 0.375};
    const SimulationResult identified = RunOn(s, schedule, PlantKind::kKinematic);
    INFO("identified: " << identified.summary.dump());
    CHECK(identified.summary["completed"] == true);
    CHECK(identified.summary["command_violations"] == 0);
    CHECK(identified.summary["gates_hit"] == 0);
    CHECK(identified.summary["identified_input_delay_s"].get<double>() > 0.3);
    CHECK(identified.summary["identifier_switches"].get<int>() >= 1);
  }
  // With the plant as told, the range changes little: the known kinematic rows never switch.
  s.simulation.input_delay_s = 0.25;
  const SimulationResult known = RunOn(s, schedule, PlantKind::kKinematic);
  CHECK(known.summary["completed"] == true);
  CHECK(known.summary["identified_input_delay_s"] == 0.25);
  // A range that does not hold the told delay is refused, naming the key; so is a range on the
  // linear plant (the error model, whose input acts at once).
  s.input_delay_range_s = std::array<double, 2>{0.3, 0.5};
  CHECK_THROWS_WITH(RunOn(s, schedule, PlantKind::kKinematic), Catch::Contains("vehicle.input_delay_range_s"));
  s.actuator = {0, 0};
  s.input_delay_range_s = std::array<double, 2>{0.0, 0.2};
  CHECK_THROWS_WITH(RunOn(s, schedule, PlantKind::kLinear), Catch::Contains("vehicle.input_delay_s"));
}

TEST_CASE(
    "slip observer on car-loop: on the dynamic plant it removes most of the slip's error without tyre data, on "
    "the kinematic plant it costs nothing",
    "[tracking][observer]") {
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  TableSchedule schedule = CertifiedSchedule(s);
  auto run = [&](PlantKind plant, SlipCompensation compensation, double channel) {
    Scenario r = s;
    r.slip_compensation = compensation;
    r.observer_time_constant_s = 0.1;
    return RunOn(r, schedule, plant, channel).summary;
  };
  for (double channel : {0.9, 0.5}) {
    INFO("channel " << channel);
    const nlohmann::json none = run(PlantKind::kDynamic, SlipCompensation::kNone, channel);
    const nlohmann::json observed = run(PlantKind::kDynamic, SlipCompensation::kObserver, channel);
    INFO("dynamic: none " << none["lateral_error_m"].dump() << "; observer " << observed["lateral_error_m"].dump());
    REQUIRE(none["completed"] == true);
    REQUIRE(observed["completed"] == true);
    CHECK(observed["command_violations"] == 0);
    // Measured at channel 0.9: 0.058 m without, 0.010 m with.
    CHECK(observed["lateral_error_m"]["settled_rms"].get<double>() <
          0.5 * none["lateral_error_m"]["settled_rms"].get<double>());
    // The estimate: the body turned into the left-hand loop (α > 0 against the course), and one
    // innovation per pair of consecutive measurements only.
    const nlohmann::json& d = observed["slip_observer"];
    CHECK(d["time_constant_s"] == 0.1);
    const int steps = static_cast<int>(observed["steps"].get<double>());
    CHECK(d["updates"].get<int>() > 0);
    CHECK(d["updates"].get<int>() < steps - observed["dropouts"].get<int>());
    const nlohmann::json kinematic_none = run(PlantKind::kKinematic, SlipCompensation::kNone, channel);
    const nlohmann::json kinematic = run(PlantKind::kKinematic, SlipCompensation::kObserver, channel);
    INFO("kinematic: none " << kinematic_none["lateral_error_m"].dump() << "; observer "
                            << kinematic["lateral_error_m"].dump());
    CHECK(kinematic["lateral_error_m"]["settled_rms"].get<double>() <
          1.1 * kinematic_none["lateral_error_m"]["settled_rms"].get<double>());
    // The feedforward is a model error on a car without slip; the observer takes most of it out.
    const nlohmann::json wrong = run(PlantKind::kKinematic, SlipCompensation::kFeedforward, channel);
    const nlohmann::json mended = run(PlantKind::kKinematic, SlipCompensation::kFeedforwardObserver, channel);
    CHECK(mended["lateral_error_m"]["settled_rms"].get<double>() <
          0.5 * wrong["lateral_error_m"]["settled_rms"].get<double>());
  }
  // Not built: the observer with an actuator model, or on a runtime horizon.
  Scenario delayed = s;
  delayed.slip_compensation = SlipCompensation::kObserver;
  delayed.actuator = {0.1, 0.0};
  SimulationOptions o = SimulationOptions::FromScenario(delayed);
  o.plant = PlantKind::kKinematic;
  CHECK_THROWS_WITH(Simulate(delayed, schedule, o), Catch::Contains("vehicle.slip_compensation: observer"));
}

TEST_CASE("dropout rules: predict steps on every lost measurement, plan plays the last plan, none acts without a loss",
          "[tracking][dropout]") {
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  TableSchedule schedule = CertifiedSchedule(s);
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.duration_s = 20.0;
  for (PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    o.plant = plant;
    // Without a loss every rule is the same controller: the traces are bit-identical.
    o.channel_success_probability = 1.0;
    std::vector<TraceRow> first;
    for (DropoutRule rule : {DropoutRule::kZero, DropoutRule::kPredict, DropoutRule::kPlan}) {
      INFO("plant " << ToString(plant) << ", rule " << DropoutRuleName(rule) << ", no losses");
      Scenario r = s;
      r.dropout_rule = rule;
      const SimulationResult run = Simulate(r, schedule, o);
      CHECK(run.summary["dropout_rule"] == DropoutRuleName(rule));
      CHECK(run.summary["estimated_steps"] == 0);
      CHECK(run.summary["plan_steps"] == 0);
      if (first.empty()) first = run.trace;
      REQUIRE(run.trace.size() == first.size());
      for (std::size_t k = 0; k < first.size(); ++k) REQUIRE(run.trace[k].steer_rad == first[k].steer_rad);
    }
    // Half the measurements lost: each rule does what it says on every loss.
    o.channel_success_probability = 0.5;
    for (DropoutRule rule : {DropoutRule::kZero, DropoutRule::kPredict, DropoutRule::kPlan}) {
      INFO("plant " << ToString(plant) << ", rule " << DropoutRuleName(rule) << ", channel 0.5");
      Scenario r = s;
      r.dropout_rule = rule;
      if (plant == PlantKind::kDynamic) r.slip_compensation = SlipCompensation::kFeedforward;
      const SimulationResult run = Simulate(r, schedule, o);
      INFO(run.summary["lateral_error_m"].dump());
      const int dropouts = run.summary["dropouts"].get<int>();
      REQUIRE(dropouts > 100);
      CHECK(run.summary["aborted"].is_null());
      CHECK(run.summary["command_violations"] == 0);
      int lost_first = 0;  // losses before the first measurement: no estimate or plan yet
      while (run.trace[static_cast<std::size_t>(lost_first)].gamma == 0) ++lost_first;
      // Losses within p − 1 steps of a solved step, every step between them lost: the plan of
      // horizon p has inputs 2…p for them only.
      int after_plan = 0;
      int since = -1;  // losses since the last solved step; -1: no plan to play
      for (std::size_t k = 0; k < run.trace.size(); ++k) {
        const std::string status = run.trace[k].status;
        if (run.trace[k].gamma == 1) {
          since = (status == "ok" || status == "iteration-limit") ? 0 : -1;
        } else if (since >= 0) {
          ++since;
          after_plan += since <= s.horizon - 1;
        }
      }
      const int estimated = run.summary["estimated_steps"].get<int>();
      const int played = run.summary["plan_steps"].get<int>();
      CHECK(estimated == (rule == DropoutRule::kPredict ? dropouts - lost_first : 0));
      CHECK(played == (rule == DropoutRule::kPlan ? after_plan : 0));
      CHECK(after_plan > dropouts / 4);
      if (rule == DropoutRule::kZero) {
        // The paper's (4): u = 0 on a loss, the car on the reference input (and Δδ).
        for (const TraceRow& row : run.trace)
          if (row.gamma == 0) REQUIRE(row.status == std::string("dropout"));
      }
    }
  }
}

TEST_CASE("car-circle on the kinematic plant converges and settles", "[tracking]") {
  Work work;
  const std::string config = test::SourcePath("configs/car-circle.json");
  const fs::path table = work.dir / "table.json";
  REQUIRE(Run("grid --config " + config + " --out " + table.string(), work.dir / "grid.log") == 0);
  REQUIRE(Run("simulate --config " + config + " --table " + table.string() + " --out-dir " + work.dir.string() +
                  " --no-plot",
              work.dir / "simulate.log") == 0);
  const nlohmann::json summary = ReadJson(work.dir / "summary.json");
  const double initial = std::hypot(0.5, -0.3);
  const auto e = summary["final_error"].get<std::array<double, 3>>();
  // From 0.58 m to rounding: the RK4 plant and the model agree on the circle, so no offset remains.
  CHECK(std::hypot(e[0], e[1]) < 1e-9 * initial * 1e3);
  CHECK(!summary["settling_time_s"].is_null());
  CHECK(summary["settling_time_s"].get<double>() < 30.0);
}

TEST_CASE("the steady offset on car-circle comes from a forward-Euler plant, not from the controller", "[tracking]") {
  // The same controller and table on two plants, no dropouts: one forward-Euler step of (1) per
  // sample (chord steps, which leave any circle outwards), and the RK4 plant of simulate.
  Work work;
  const std::string config = test::SourcePath("configs/car-circle.json");
  const fs::path table_path = work.dir / "table.json";
  REQUIRE(Run("grid --config " + config + " --out " + table_path.string(), work.dir / "grid.log") == 0);
  Scenario s = LoadScenario(config);
  s.slip_compensation = SlipCompensation::kNone;  // the paper's model; the observer below
  TableSchedule schedule(LoadTable(table_path.string()));
  const double t_sample = s.vehicle.sample_time_s, l = s.vehicle.wheelbase_m;
  // The final position error after 60 s on the forward-Euler plant.
  auto euler_run = [&](const Scenario& scenario) {
    Controller<2, double> controller(ControllerConfigFromScenario(scenario, SolverKind::kAlm), schedule);
    const ReferenceSample<double> start = scenario.Sample(0);
    std::array<double, 3> e{start.x_m + 0.5, start.y_m - 0.3, start.heading_rad + 0.05};
    StateVector<double> x(0.5, -0.3, 0.05);
    double previous = start.steer_rad;
    for (int k = 0; k < 1200; ++k) {
      const ReferenceSample<double> ref = scenario.Sample(k * t_sample);
      const StepResult<2, double> step = controller.Step(ref, x, true, previous);
      const double v = ref.speed_mps + step.u_quantized(0);
      const double delta = ref.steer_rad + step.steer_feedforward_rad + step.u_quantized(1);
      previous = delta;
      e = {e[0] + t_sample * v * std::cos(e[2]), e[1] + t_sample * v * std::sin(e[2]),
           e[2] + t_sample * v * std::tan(delta) / l};
      const ReferenceSample<double> next = scenario.Sample((k + 1) * t_sample);
      x = StateVector<double>(e[0] - next.x_m, e[1] - next.y_m, WrapAngle(e[2] - next.heading_rad));
    }
    return std::hypot(x(0), x(1));
  };
  const double euler_offset = euler_run(s);
  // The slip observer sees the Euler plant's steady chord error as a disturbance and removes it.
  Scenario observed = s;
  observed.slip_compensation = SlipCompensation::kObserver;
  const double observer_offset = euler_run(observed);
  std::cout << "car-circle, forward-Euler plant: offset " << euler_offset << " m, with the slip observer "
            << observer_offset << " m\n";
  CHECK(observer_offset < 0.1 * euler_offset);
  s.success_probability = 1 - 1e-12;  // no dropouts, as above
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  const SimulationResult rk4 = Simulate(s, schedule, o);
  const auto f = rk4.summary["final_error"].get<std::array<double, 3>>();
  const double rk4_offset = std::hypot(f[0], f[1]);
  std::cout << "car-circle after 60 s: forward-Euler plant offset " << euler_offset << " m, RK4 plant " << rk4_offset
            << " m\n";
  CHECK(euler_offset > 0.01);
  CHECK(rk4_offset < 1e-9);
}

TEST_CASE("lateral error to the track equals the circle's r - |p - c| on every row", "[tracking]") {
  const Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  const SimulationResult r = Simulate(s, schedule, o);
  double worst = 0;
  for (const TraceRow& row : r.trace) {
    const double analytic = s.reference.radius_m - std::hypot(row.vehicle[0] - s.reference.center_x_m,
                                                              row.vehicle[1] - s.reference.center_y_m);
    worst = std::max(worst, std::abs(row.lateral_error_m - analytic));
  }
  // The track is a spline through 1024 samples of the circle; its distance error is far below
  // the errors measured (centimetres).
  CHECK(worst < 1e-5);
  CHECK(r.summary["completed"] == true);  // 15 s > one lap of 12.6 s
}

TEST_CASE("gate intrusion of a body driven along a gate: zero inside, the overlap outside", "[tracking]") {
  const Gate gate{"test", 0.0, 15.0, 1.0, 2.23};
  constexpr double kWheelbase = 2.7, kWidth = 1.8;
  for (const double offset : {0.0, 0.1, 0.2, 0.3, -0.5}) {
    std::vector<TraceRow> trace;
    for (int i = 0; i <= 200; ++i) {
      TraceRow r;
      r.vehicle = {-5.0 + 0.1 * i, gate.y_center_m + offset, 0.0};
      trace.push_back(r);
    }
    // Straight along x at y_c + offset: the body's far side is at |offset| + b/2 from the centre.
    const double expected = std::max(0.0, std::abs(offset) + kWidth / 2 - gate.width_m / 2);
    CHECK(GateIntrusion(gate, trace, kWheelbase, kWidth) == Approx(expected).margin(1e-12));
  }
  // A body outside the gate's x range never counts.
  std::vector<TraceRow> before(1);
  before[0].vehicle = {-10.0, gate.y_center_m + 5.0, 0.0};
  CHECK(GateIntrusion(gate, before, kWheelbase, kWidth) == 0.0);
}

TEST_CASE("body corridor: the largest offset of the body's corners from the centre line", "[tracking]") {
  constexpr double kWheelbase = 2.7, kWidth = 1.8;
  std::vector<TraceRow> trace(3);
  trace[0].t_s = 0, trace[0].lateral_error_m = 0.1;
  trace[1].t_s = 0.05, trace[1].lateral_error_m = -0.3;  // the right corners: 0.3 + b/2
  trace[2].t_s = 0.1, trace[2].lateral_error_m = 0.2;
  CorridorExtent extent = BodyCorridor(trace, kWheelbase, kWidth);
  CHECK(extent.max_edge_offset_m == Approx(0.3 + kWidth / 2).margin(1e-15));
  CHECK(extent.t_s == 0.05);
  // Turned by ψ: the front-left corner lies e + l sin ψ + (b/2) cos ψ to the left.
  trace[2].track_heading_error_rad = 0.2;
  extent = BodyCorridor(trace, kWheelbase, kWidth);
  CHECK(extent.max_edge_offset_m == Approx(0.2 + kWheelbase * std::sin(0.2) + kWidth / 2 * std::cos(0.2)));
  CHECK(extent.t_s == 0.1);
}

TEST_CASE("vehicle.width_m gives the summary a corridor, measured on the run's trace", "[tracking]") {
  Scenario s = LoadScenario(test::Example1());
  GeneratedSchedule<Example1CircleTable> schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  CHECK_FALSE(Simulate(s, schedule, o).summary.contains("corridor"));
  s.vehicle_width_m = 0.15;
  const SimulationResult r = Simulate(s, schedule, o);
  REQUIRE(r.summary.contains("corridor"));
  const nlohmann::json& corridor = r.summary["corridor"];
  CHECK(corridor["width_m"] == 0.15);
  CHECK(corridor["max_edge_offset_m"].get<double>() ==
        Approx(BodyCorridor(r.trace, s.vehicle.wheelbase_m, 0.15).max_edge_offset_m).margin(1e-15));
  // At least the lateral error plus the body's half width turned by the heading error.
  const double lateral = r.summary["lateral_error_m"]["max"], heading = r.summary["heading_error_rad"]["max"];
  CHECK(corridor["max_edge_offset_m"].get<double>() >= 0.075 * std::cos(heading));
  CHECK(corridor["max_edge_offset_m"].get<double>() <=
        lateral + s.vehicle.wheelbase_m * std::sin(heading) + 0.075 + 1e-12);
}

TEST_CASE("axes from the reference cover it with the margins", "[tracking]") {
  const Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  REQUIRE(s.grid.axes_from_reference);
  REQUIRE(s.grid.speed_mps);
  REQUIRE(s.grid.steer_rad);
  // The reference's extremes, sampled densely here (10,000 samples of a lap), not taken from Range().
  double v_lo = 1e300, v_hi = -1e300, d_lo = 1e300, d_hi = -1e300;
  for (int i = 0; i <= 10000; ++i) {
    const ReferenceSample<double> r = s.Sample(s.path->duration_s() * i / 10000);
    v_lo = std::min(v_lo, r.speed_mps), v_hi = std::max(v_hi, r.speed_mps);
    d_lo = std::min(d_lo, r.steer_rad), d_hi = std::max(d_hi, r.steer_rad);
  }
  REQUIRE(v_hi > v_lo);  // car-loop changes speed and turns both ways
  REQUIRE(d_lo < 0);
  REQUIRE(d_hi > 0);
  // Range() is tight: it holds every sample and no more than the sampling resolution beyond them
  // (a range that were merely wide, or the nominal point's, would fail here).
  const ReferenceRange range = s.Range();
  CHECK(range.speed_min_mps <= v_lo + 1e-12);
  CHECK(range.speed_max_mps >= v_hi - 1e-12);
  CHECK(range.steer_min_rad <= d_lo + 1e-9);
  CHECK(range.steer_max_rad >= d_hi - 1e-9);
  CHECK(range.speed_min_mps == Approx(v_lo).margin(0.01));
  CHECK(range.speed_max_mps == Approx(v_hi).margin(0.01));
  CHECK(range.steer_min_rad == Approx(d_lo).margin(2e-3));
  CHECK(range.steer_max_rad == Approx(d_hi).margin(2e-3));
  // The axes are the range widened by the documented default margins (docs/tracking.md:
  // grid.speed_margin_mps 0.5 m/s, grid.steer_margin_rad 0.02 rad; car-loop sets neither).
  CHECK(s.grid.speed_mps->min == Approx(range.speed_min_mps - 0.5));
  CHECK(s.grid.speed_mps->max == Approx(range.speed_max_mps + 0.5));
  CHECK(s.grid.steer_rad->min == Approx(range.steer_min_rad - 0.02));
  CHECK(s.grid.steer_rad->max == Approx(range.steer_max_rad + 0.02));
}

TEST_CASE("simulate: a table outside the reference is refused, or run and counted as clamped", "[tracking]") {
  Work work;
  // Example 1 at 2 m/s: its table holds v_d = 0.4 m/s only.
  nlohmann::json scenario = ReadJson(test::Example1());
  const fs::path table = work.dir / "table.json";
  REQUIRE(Run("grid --config " + test::Example1() + " --phi-points 24 --out " + table.string(), work.dir / "g.log") ==
          0);
  scenario["reference"]["speed_mps"] = 2.0;  // beyond the default speed margin of 0.5 m/s
  const fs::path config = work.dir / "fast.json";
  std::ofstream(config) << scenario.dump(1);
  const fs::path out = work.dir / "out";
  CHECK(Run("simulate --config " + config.string() + " --table " + table.string() + " --out-dir " + out.string() +
                " --no-plot",
            work.dir / "refused.log") == 2);
  CHECK(!fs::exists(out / "summary.json"));
  REQUIRE(Run("simulate --config " + config.string() + " --table " + table.string() + " --out-dir " + out.string() +
                  " --no-plot --allow-outside-table",
              work.dir / "allowed.log") == 0);
  const nlohmann::json summary = ReadJson(out / "summary.json");
  // Every measured step looks up v_d = 2 outside the one-point speed axis.
  CHECK(summary["clamped_lookups"].get<int>() == summary["steps"].get<int>() - summary["dropouts"].get<int>());
}

}  // namespace
TEST_CASE("the summary's settled lateral error starts at the first sample within the band", "[tracking]") {
  // car-circle starts 0.5 m off the track: the whole-run RMS carries the start, the settled one
  // (from the first sample within kSettledBandM on) does not. Recomputed here from the trace.
  const Scenario s = LoadScenario(test::SourcePath("configs/car-circle.json"));
  TableSchedule schedule = CertifiedSchedule(s);
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.time_steps = false;
  o.plant = PlantKind::kKinematic;
  const SimulationResult r = Simulate(s, schedule, o);
  const nlohmann::json& lateral = r.summary["lateral_error_m"];
  REQUIRE(std::abs(r.trace.front().lateral_error_m) > kSettledBandM);  // the start is outside the band
  std::size_t first = 0;
  while (first < r.trace.size() && std::abs(r.trace[first].lateral_error_m) > kSettledBandM) ++first;
  REQUIRE(first < r.trace.size());
  double sq = 0, all = 0;
  for (std::size_t k = 0; k < r.trace.size(); ++k) {
    all += r.trace[k].lateral_error_m * r.trace[k].lateral_error_m;
    if (k >= first) sq += r.trace[k].lateral_error_m * r.trace[k].lateral_error_m;
  }
  const double settled = std::sqrt(sq / static_cast<double>(r.trace.size() - first));
  std::cout << "car-circle, kinematic: lateral RMS " << lateral["rms"] << " m whole run, " << lateral["settled_rms"]
            << " m settled from t = " << lateral["settled_from_s"] << " s\n";
  CHECK(lateral["settled_from_s"].get<double>() == r.trace[first].t_s);
  CHECK(lateral["settled_rms"].get<double>() == Approx(settled).epsilon(1e-12));
  CHECK(lateral["rms"].get<double>() == Approx(std::sqrt(all / static_cast<double>(r.trace.size()))).epsilon(1e-12));
  CHECK(lateral["settled_rms"].get<double>() < 0.5 * lateral["rms"].get<double>());
  CHECK(lateral["settled_band_m"].get<double>() == kSettledBandM);
  // The steady error: the samples after the first kSteadyFromFraction of the run. The circle's
  // settled figure is the tail of its join, which the steady one leaves out as well.
  const auto from = static_cast<std::size_t>(kSteadyFromFraction * static_cast<double>(r.trace.size()));
  REQUIRE(from > first);
  double steady_sq = 0;
  for (std::size_t k = from; k < r.trace.size(); ++k)
    steady_sq += r.trace[k].lateral_error_m * r.trace[k].lateral_error_m;
  std::cout << "car-circle, kinematic: steady lateral RMS " << lateral["steady_rms"]
            << " m from t = " << lateral["steady_from_s"] << " s\n";
  CHECK(lateral["steady_from_s"].get<double>() == r.trace[from].t_s);
  CHECK(lateral["steady_rms"].get<double>() ==
        Approx(std::sqrt(steady_sq / static_cast<double>(r.trace.size() - from))).epsilon(1e-12));
  CHECK(lateral["steady_rms"].get<double>() < 0.5 * lateral["settled_rms"].get<double>());
  CHECK(lateral["steady_from_fraction"].get<double>() == kSteadyFromFraction);
}

TEST_CASE("reference index arc: car-join joins PythonRobotics' course from 5 m and 20 degrees",
          "[tracking][arc-index]") {
  // The course of PythonRobotics' Stanley example at 30 km/h, the car starting 5 m to the side
  // with 20° of heading error (configs/car-join.json). Indexed by the car's foot on the path the
  // MPC joins and completes on both plants, with the lowest whole-run lateral RMS of the four
  // controllers (the peers at their default gains); indexed by time it chases a reference point
  // that runs on ahead and does worse. The scenario caps the error at join_distance_m = 4 m.
  Scenario s = LoadScenario(test::SourcePath("configs/car-join.json"));
  REQUIRE(s.reference_index == ReferenceIndex::kArc);
  TableSchedule schedule = CertifiedSchedule(s);
  for (const PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = plant;
    o.time_steps = false;
    const SimulationResult arc = Simulate(s, schedule, o);
    const double rms = arc.summary["lateral_error_m"]["rms"].get<double>();
    CHECK(arc.summary["end"] == "completed");
    CHECK(arc.summary["command_violations"] == 0);
    CHECK(arc.summary["solver_violations"] == 0);
    // Joined: over the last half of the run the car is within 1 cm of the path on the kinematic
    // plant, 5 cm on the dynamic one (its tyres slip in the course's tight turns).
    double tail = 0;
    for (std::size_t k = arc.trace.size() / 2; k < arc.trace.size(); ++k)
      tail = std::max(tail, std::abs(arc.trace[k].lateral_error_m));
    CHECK(tail < (plant == PlantKind::kKinematic ? 0.01 : 0.05));
    for (const ControllerKind peer : {ControllerKind::kPurePursuit, ControllerKind::kStanley, ControllerKind::kLqr}) {
      SimulationOptions po = o;
      po.controller = peer;
      const SimulationResult r = Simulate(s, schedule, po);
      std::cout << "car-join, " << ToString(plant) << ": " << ControllerName(peer) << " " << r.summary["end"]
                << ", lateral RMS " << r.summary["lateral_error_m"]["rms"] << " m\n";
      CHECK(rms < r.summary["lateral_error_m"]["rms"].get<double>());
    }
    Scenario by_time = s;
    by_time.reference_index = ReferenceIndex::kTime;
    const SimulationResult timed = Simulate(by_time, schedule, o);
    std::cout << "car-join, " << ToString(plant) << ": mpc arc index " << arc.summary["end"] << ", lateral RMS " << rms
              << " m, last half within " << tail << " m; time index " << timed.summary["end"] << ", lateral RMS "
              << timed.summary["lateral_error_m"]["rms"] << " m\n";
    CHECK(rms < timed.summary["lateral_error_m"]["rms"].get<double>());
  }
  // The linear plant's state is the time-indexed error: the arc index is refused with it.
  SimulationOptions linear = SimulationOptions::FromScenario(s);
  linear.plant = PlantKind::kLinear;
  CHECK_THROWS_WITH(Simulate(s, schedule, linear),
                    Catch::Contains("reference_index: arc needs a kinematic or dynamic plant"));
}

TEST_CASE("car-loop joins from 3 m across the path with its join cap, and leaves the road without it",
          "[tracking][join]") {
  // configs/car-loop.json ships join_distance_m = 0.5 m: a position error longer than that is
  // scaled to it, so the p = 2 MPC approaches the path as from 0.5 m, where its linearisation
  // holds. Without the cap, from 3 m across the path it steers at its limits, turns too far
  // towards the path and overshoots it past the 5 m stop, on both plants.
  Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  REQUIRE(s.join_distance_m == 0.5);
  TableSchedule schedule = CertifiedSchedule(s);
  const ReferenceSample<double> start = s.Sample(0.0);
  s.simulation.initial_error = {-3.0 * std::sin(start.heading_rad), 3.0 * std::cos(start.heading_rad),
                                0.0};  // to the left
  for (const PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
    INFO(ToString(plant) << " plant");
    // As bench/tracking runs the MPC: no slip compensation on the kinematic plant, the slip
    // feedforward on the dynamic one.
    s.slip_compensation = plant == PlantKind::kDynamic ? SlipCompensation::kFeedforward : SlipCompensation::kNone;
    Scenario uncapped = s;
    uncapped.join_distance_m = 0;
    const SimulationResult capped = RunOn(s, schedule, plant);
    CHECK(capped.summary["end"] == "completed");
    CHECK(capped.summary["command_violations"] == 0);
    CHECK(std::abs(capped.trace.front().lateral_error_m) > 2.9);  // the start is across the path
    // Joined: over the last half of the lap the car is within 5 cm of the path.
    double tail = 0;
    for (std::size_t k = capped.trace.size() / 2; k < capped.trace.size(); ++k)
      tail = std::max(tail, std::abs(capped.trace[k].lateral_error_m));
    CHECK(tail < 0.05);
    const SimulationResult free = RunOn(uncapped, schedule, plant);
    std::cout << "car-loop, " << ToString(plant) << ", from 3 m across: join cap 0.5 m " << capped.summary["end"]
              << " (last half within " << tail << " m), no cap " << free.summary["end"] << "\n";
    CHECK(free.summary["end"] == "aborted");
  }
}

TEST_CASE("the float controller in the loop: the car configs run in float as in double", "[tracking][float]") {
  // simulate --scalar float: Controller<2, float> on the table's float lookup (the generated float
  // header's). On these cars it must not behave differently: same completion, no violation, the
  // same error to float's resolution, no more fallbacks and no longer solves.
  // car-loop twice: at p = 2 without preview (Controller<2, float>, the bounds below as they were),
  // and as it ships, p = 5 with preview and Q1's position 10. There float's Newton search needs
  // more evaluations near the pole and one step's steering differs by up to 9.2e-4 rad (measured:
  // 56 evaluations at most against 25 in double); the run is the same to float's resolution.
  struct Case {
    const char* name;
    int horizon;  // 0: the scenario's
  };
  for (const Case c : {Case{"car-loop", 2}, Case{"car-loop", 0}, Case{"car-double-lane-change", 0}}) {
    const char* name = c.name;
    Scenario s = LoadScenario(test::SourcePath(std::string("configs/") + name + ".json"));
    if (c.horizon != 0) {
      s.horizon = c.horizon;
      s.preview = false;
    }
    const bool long_horizon = s.horizon > 2;
    TableSchedule schedule = CertifiedSchedule(s);
    BasicTableSchedule<float> float_schedule(schedule.table(), schedule.interpolation());
    for (PlantKind plant : {PlantKind::kKinematic, PlantKind::kDynamic}) {
      SimulationOptions o = SimulationOptions::FromScenario(s);
      o.plant = plant;
      o.time_steps = false;
      const SimulationResult wide = Simulate(s, schedule, o);
      o.scalar = ControllerScalar::kFloat;
      o.float_schedule = &float_schedule;
      const SimulationResult narrow = Simulate(s, schedule, o);
      INFO(name << " at p = " << s.horizon << " on plant " << static_cast<int>(plant));
      CHECK(narrow.summary["controller_scalar"] == "float");
      CHECK(wide.summary["controller_scalar"] == "double");
      CHECK(narrow.summary["end"] == wide.summary["end"]);
      CHECK(narrow.summary["command_violations"] == 0);
      CHECK(narrow.summary["actuator_clamps"] == wide.summary["actuator_clamps"]);
      CHECK(narrow.summary["fallbacks"] == wide.summary["fallbacks"]);
      const double wide_max = wide.summary["iterations"]["max"].get<double>();
      CHECK(narrow.summary["iterations"]["max"].get<double>() <= (long_horizon ? 3 * wide_max : wide_max + 2));
      const double a = wide.summary["lateral_error_m"]["settled_rms"],
                   b = narrow.summary["lateral_error_m"]["settled_rms"];
      CHECK(std::abs(a - b) <= 1e-3 * a + 1e-6);
      // The steps differ only by float's rounding: the largest steering difference is tiny.
      double largest = 0;
      for (std::size_t k = 0; k < std::min(wide.trace.size(), narrow.trace.size()); ++k)
        largest = std::max(largest, std::abs(wide.trace[k].steer_rad - narrow.trace[k].steer_rad));
      CHECK(largest < (long_horizon ? 2e-3 : 1e-4));
    }
  }
}

}  // namespace almmpc
