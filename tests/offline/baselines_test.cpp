// The peer controllers of sim/baselines.h: their laws' geometric properties, the LQR's Riccati
// solution, the dropout hold, and complete runs of car-circle on the kinematic plant.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "offline/scenario/path_reference.h"
#include "offline/scenario/scenario.h"
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"
#include "sim/baselines.h"
#include "sim/simulator.h"
#include "test_paths.h"

namespace almmpc {
namespace {

namespace fs = std::filesystem;
using Law = ControllerKind;

// A schedule that always returns one certified-looking entry (α_u = 0.5, W = I): the laws'
// properties do not depend on the entry, only the quantiser does.
class FixedSchedule final : public Schedule<double> {
 public:
  ScheduleStatus Lookup(const OperatingPoint<double>&, ScheduleEntry<double>* entry) override {
    *entry = ScheduleEntry<double>{};
    entry->alpha_u = 0.5;
    return ScheduleStatus::kOk;
  }
};

// car-circle's vehicle, weights and limits on a straight path along +x at 10 m/s.
Scenario StraightScenario() {
  Scenario s = LoadScenario(test::SourcePath("configs/car-circle.json"));
  std::vector<Waypoint> waypoints;
  for (int i = 0; i <= 40; ++i) waypoints.push_back({10.0 * i, 0.0, std::nullopt});
  PathOptions options;
  options.speed_mps = 10.0;
  options.wheelbase_m = s.vehicle.wheelbase_m;
  s.path = std::make_shared<const PathReference>(waypoints, options);
  return s;
}

constexpr Law kLaws[] = {Law::kPurePursuit, Law::kStanley, Law::kLqr};

// Runs `check(scenario, controller, ref)` for each law with a fresh controller on the straight
// path, at its sample t = 5 s.
template <typename Check>
void ForEachLawOnStraightPath(Check&& check) {
  const Scenario s = StraightScenario();
  FixedSchedule schedule;
  for (Law law : kLaws) {
    INFO("law " << static_cast<int>(law));
    BaselineController controller(law, s, schedule, 20.0);
    check(s, controller, s.Sample(5.0));
  }
}

}  // namespace

TEST_CASE("on a straight path with zero error every baseline commands the path's steering, 0", "[baselines]") {
  ForEachLawOnStraightPath([](const Scenario&, BaselineController& controller, const ReferenceSample<double>& ref) {
    REQUIRE(ref.steer_rad == 0.0);
    const StepResult<2, double> step = controller.Step(ref, StateVector<double>::Zero(), true, 0.0);
    CHECK(step.status == StepStatus::kOk);
    CHECK(ref.steer_rad + step.u(1) == 0.0);
    CHECK(ref.steer_rad + step.u_quantized(1) == 0.0);
    CHECK(step.u(0) == 0.0);  // speed command v_d
    CHECK(!step.projected);
  });
}

TEST_CASE("pure pursuit on a circle with the vehicle on it steers atan(l/R)", "[baselines]") {
  // The law uses the distance d to the target: the arc through the rear axle, tangent to the
  // heading and through a target on the circle is the circle itself, so δ = atan(l/R) for any
  // l_d < 2R, small l_d/R or not. What remains is the track's error: a spline through 1024
  // samples, read linearly between rows ≈ 0.1 m apart, whose chords lie up to ε = Δs²/(8R)
  // = 2.5e-5 m inside the circle; a target moved by ε changes the arc's curvature 2 sin α/d by
  // up to ≈ 2ε/d², i.e. δ by ≤ l·2ε/d² = 3.4e-5 rad at d = 2 m. Tolerance: 5e-5 rad.
  const Scenario s = LoadScenario(test::SourcePath("configs/car-circle.json"));
  FixedSchedule schedule;
  const double l = s.vehicle.wheelbase_m, radius = s.reference.radius_m;
  double worst = 0;
  for (double lookahead_m : {2.0, 5.0, 15.0}) {
    INFO("l_d = " << lookahead_m << " m, l_d/R = " << lookahead_m / radius);
    BaselineGains gains;
    gains.pure_pursuit.lookahead_min_m = lookahead_m;
    gains.pure_pursuit.lookahead_max_m = lookahead_m;
    BaselineController controller(Law::kPurePursuit, s, schedule, 60.0, gains);
    for (double t : {0.0, 3.0, 11.0}) {
      const ReferenceSample<double> ref = s.Sample(t);
      const StepResult<2, double> step = controller.Step(ref, StateVector<double>::Zero(), true, ref.steer_rad);
      const double error = std::abs(ref.steer_rad + step.u(1) - std::atan(l / radius));
      worst = std::max(worst, error);
      CHECK(error < 5e-5);
    }
  }
  std::cout << "pure pursuit on car-circle: worst |delta - atan(l/R)| = " << worst << " rad\n";
}

TEST_CASE("Stanley with zero heading error and a lateral offset steers back by atan2(k d, v_soft + v)", "[baselines]") {
  const Scenario s = StraightScenario();
  FixedSchedule schedule;
  const StanleyGains gains;
  const ReferenceSample<double> ref = s.Sample(5.0);
  for (double d : {0.5, -0.5, 0.02}) {
    INFO("offset d = " << d << " m (> 0: left of the path)");
    BaselineController controller(Law::kStanley, s, schedule, 20.0);
    // Offset perpendicular to the path (+y is left of +x), heading along it.
    const StepResult<2, double> step = controller.Step(ref, StateVector<double>(0.0, d, 0.0), true, 0.0);
    const double steer = ref.steer_rad + step.u(1);
    // Left of the path steers right (δ < 0), right of it steers left.
    CHECK(steer * d < 0);
    // e_fa = −d (> 0 right of the path); the front axle's offset equals the rear axle's on a line.
    CHECK(steer == Approx(std::atan2(gains.gain_per_s * -d, gains.softening_speed_mps + ref.speed_mps)).margin(1e-12));
    CHECK(StanleySteer(0.0, -d, ref.speed_mps, gains) ==
          std::atan2(gains.gain_per_s * -d, gains.softening_speed_mps + ref.speed_mps));
  }
}

TEST_CASE("pure pursuit and Stanley at heading and lateral errors follow their published formulas", "[baselines]") {
  // The straight path y = 0 along +x at 10 m/s: the closest point and the path heading (0) are
  // known in closed form, so each law's formula is evaluated here from the pose alone.
  //   pure pursuit (Coulter 1992): target on the path l_d ahead of the rear axle's projection,
  //     α = atan2(y_t − y, x_t − x) − ψ, δ = atan(2 l sin α / d), d = distance to the target;
  //   Stanley (Thrun et al. 2006): front axle (x + l cos ψ, y + l sin ψ), θ_e = 0 − ψ,
  //     e_fa = −y_f (> 0 right of the path), δ = θ_e + atan2(k e_fa, v_soft + v).
  // The previous steering passed is the expected one, so the rate limit's box contains it.
  const Scenario s = StraightScenario();
  FixedSchedule schedule;
  const double l = s.vehicle.wheelbase_m;
  const ReferenceSample<double> ref = s.Sample(5.0);
  REQUIRE(ref.heading_rad == 0.0);
  const BaselineGains gains;
  const double lookahead = std::clamp(gains.pure_pursuit.lookahead_ratio_s * ref.speed_mps,
                                      gains.pure_pursuit.lookahead_min_m, gains.pure_pursuit.lookahead_max_m);
  for (const auto& [along, side, psi] : {std::tuple{0.3, 0.5, 0.1}, std::tuple{-0.2, -0.4, 0.15},
                                         std::tuple{0.0, 0.8, -0.2}, std::tuple{0.1, -0.1, -0.05}}) {
    INFO("error (" << along << ", " << side << ", " << psi << ")");
    const double x = ref.x_m + along, y = side;
    const StateVector<double> error(along, side, psi);
    {
      const double xt = x + lookahead, yt = 0.0;  // the rear axle projects to s = x
      const double alpha = std::atan2(yt - y, xt - x) - psi, d = std::hypot(xt - x, yt - y);
      const double expected = std::atan(2 * l * std::sin(alpha) / d);
      REQUIRE(std::abs(expected) < s.limits.steer_max_rad);
      BaselineController controller(Law::kPurePursuit, s, schedule, 20.0);
      const StepResult<2, double> step = controller.Step(ref, error, true, expected);
      CHECK(ref.steer_rad + step.u(1) == Approx(expected).margin(1e-9));
      CHECK(step.u(0) == 0.0);
    }
    {
      const double yf = y + l * std::sin(psi);
      const double expected =
          -psi + std::atan2(gains.stanley.gain_per_s * -yf, gains.stanley.softening_speed_mps + ref.speed_mps);
      REQUIRE(std::abs(expected) < s.limits.steer_max_rad);
      BaselineController controller(Law::kStanley, s, schedule, 20.0);
      const StepResult<2, double> step = controller.Step(ref, error, true, expected);
      CHECK(ref.steer_rad + step.u(1) == Approx(expected).margin(1e-9));
      // The heading term alone is −ψ: it must be present (a law without it is off by ψ).
      CHECK(std::abs(ref.steer_rad + step.u(1) -
                     std::atan2(gains.stanley.gain_per_s * -yf, gains.stanley.softening_speed_mps + ref.speed_mps)) ==
            Approx(std::abs(psi)).margin(1e-9));
    }
  }
}

TEST_CASE("the LQR gain solves the DARE and A + BK is Schur stable", "[baselines]") {
  const Scenario s = LoadScenario(test::SourcePath("configs/car-circle.json"));
  const StateMatrix<double> q = StateVector<double>(s.q1[0], s.q1[1], s.q1[2]).asDiagonal();
  const Eigen::Matrix2d r = Eigen::Vector2d(s.q2[0], s.q2[1]).asDiagonal();
  double worst_residual = 0, worst_radius = 0;
  int most_iterations = 0;
  for (double heading : {0.0, 1.0, 2.5, -2.0}) {
    for (double speed : {1.0, 10.0, 20.0}) {
      INFO("phi = " << heading << ", v = " << speed);
      const OperatingPoint<double> op{heading, speed, std::atan(s.vehicle.wheelbase_m / 50.0)};
      const StateMatrix<double> a = ErrorModelA(op, s.vehicle);
      const InputMatrix<double> b = ErrorModelB(op, s.vehicle);
      const DareSolution dare = SolveDare(a, b, q, r);
      CHECK(dare.converged);
      CHECK(dare.relative_residual <= 1e-9);
      // The residual recomputed here, independently of SolveDare's.
      const StateMatrix<double>& p = dare.P;
      const Eigen::Matrix2d gram = r + b.transpose() * p * b;
      const StateMatrix<double> rhs =
          q + a.transpose() * p * a - a.transpose() * p * b * gram.inverse() * b.transpose() * p * a;
      CHECK((rhs - p).norm() <= 1e-9 * p.norm());
      const Eigen::EigenSolver<StateMatrix<double>> eig(a + b * dare.K);
      CHECK(eig.eigenvalues().cwiseAbs().maxCoeff() < 1.0);
      worst_residual = std::max(worst_residual, dare.relative_residual);
      worst_radius = std::max(worst_radius, eig.eigenvalues().cwiseAbs().maxCoeff());
      most_iterations = std::max(most_iterations, dare.iterations);
    }
  }
  std::cout << "LQR on car-circle's weights: worst relative Riccati residual " << worst_residual
            << ", largest |eig(A + BK)| " << worst_radius << ", at most " << most_iterations << " doublings\n";
}

TEST_CASE("during a dropout a baseline holds its previous command", "[baselines]") {
  ForEachLawOnStraightPath([](const Scenario& s, BaselineController& controller, const ReferenceSample<double>& ref) {
    const StepResult<2, double> first = controller.Step(ref, StateVector<double>(0.1, 0.3, -0.02), true, 0.0);
    const double applied_steer = ref.steer_rad + first.u_quantized(1);
    const double applied_speed = ref.speed_mps + first.u_quantized(0);
    const ReferenceSample<double> next = s.Sample(5.05);
    const StepResult<2, double> held =
        controller.Step(next, StateVector<double>(0.1, 0.3, -0.02), false, applied_steer);
    CHECK(held.status == StepStatus::kMeasurementDropout);
    CHECK(next.steer_rad + held.u_quantized(1) == applied_steer);
    CHECK(next.speed_mps + held.u_quantized(0) == Approx(applied_speed).margin(1e-14));
    CHECK(held.entry.alpha_u == 0);
  });
}

TEST_CASE("every baseline completes car-circle on the kinematic plant within the limits, holding on dropouts",
          "[baselines]") {
  const fs::path dir = fs::temp_directory_path() / ("almmpc-baselines-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string config = test::SourcePath("configs/car-circle.json");
  const fs::path table = dir / "table.json";
  const std::string grid = std::string(ALMMPC_CLI) + " grid --config " + config + " --out " + table.string() + " >" +
                           (dir / "grid.log").string() + " 2>&1";
  REQUIRE(std::system(grid.c_str()) == 0);
  const Scenario s = LoadScenario(config);
  TableSchedule schedule(LoadTable(table.string()));
  for (ControllerKind kind : {ControllerKind::kPurePursuit, ControllerKind::kStanley, ControllerKind::kLqr}) {
    INFO(ControllerName(kind));
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = PlantKind::kKinematic;
    o.controller = kind;
    o.time_steps = false;
    const SimulationResult r = Simulate(s, schedule, o);
    CHECK(r.summary["controller"] == ControllerName(kind));
    CHECK(r.summary["completed"] == true);
    // The laws' commands are clipped into the box by the controller itself (how geometric laws
    // are used): nothing outside it is transmitted.
    CHECK(r.summary["command_violations"] == 0);
    CHECK(r.summary["dropouts"].get<int>() > 0);
    int held = 0;
    for (std::size_t k = 1; k < r.trace.size(); ++k) {
      if (r.trace[k].gamma != 0) continue;
      // (δ_prev − δ_d) + δ_d: equal to rounding.
      CHECK(r.trace[k].steer_rad == Approx(r.trace[k - 1].steer_rad).margin(1e-12));
      CHECK(r.trace[k].speed_mps == Approx(r.trace[k - 1].speed_mps).margin(1e-12));
      ++held;
    }
    CHECK(held > 0);
  }
  // The counters see a controller that breaks the limits: each law and the MPC, built without
  // them, send commands outside the box, which the actuator clamps; told them, they send none.
  // A rate limit of 0.1 rad/s and a 1 m start: every law asks for more at first.
  Scenario slow = s;
  slow.limits.steer_rate_max_radps = 0.1;
  for (ControllerKind kind :
       {ControllerKind::kMpc, ControllerKind::kPurePursuit, ControllerKind::kStanley, ControllerKind::kLqr}) {
    INFO(ControllerName(kind) << " without the limits");
    SimulationOptions o = SimulationOptions::FromScenario(s);
    o.plant = PlantKind::kKinematic;
    o.controller = kind;
    o.time_steps = false;
    o.duration_s = 5;
    o.initial_error = {0.5, -1.0, 0.1};
    o.controller_knows_limits = false;
    const SimulationResult blind = Simulate(slow, schedule, o);
    CHECK(blind.summary["command_violations"].get<int>() > 0);
    CHECK(blind.summary["solver_violations"].get<int>() > 0);
    CHECK(blind.summary["actuator_clamps"].get<int>() >= blind.summary["command_violations"].get<int>());
    o.controller_knows_limits = true;
    const SimulationResult told = Simulate(slow, schedule, o);
    CHECK(told.summary["command_violations"] == 0);
  }
  // The option through the program: the summary names the controller and the ignored solver.
  const std::string run = std::string(ALMMPC_CLI) + " simulate --config " + config + " --table " + table.string() +
                          " --controller stanley --duration 2 --no-plot --out-dir " + (dir / "out").string() + " >" +
                          (dir / "simulate.log").string() + " 2>&1";
  REQUIRE(std::system(run.c_str()) == 0);
  std::ifstream in(dir / "out" / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  CHECK(summary["controller"] == "stanley");
  CHECK(summary["solver_ignored"] == true);
  // The channel's probability apart from the design (the table keeps γ̄ = 0.9), for the MPC too;
  // out-of-range values and unknown or MPC gains are refused with exit 2.
  const std::string base = std::string(ALMMPC_CLI) + " simulate --config " + config + " --table " + table.string() +
                           " --duration 2 --no-plot --out-dir " + (dir / "out2").string();
  const std::string quiet = " >" + (dir / "simulate2.log").string() + " 2>&1";
  REQUIRE(std::system((base + " --success-probability 1" + quiet).c_str()) == 0);
  std::ifstream in2(dir / "out2" / "summary.json");
  const nlohmann::json no_dropouts = nlohmann::json::parse(in2);
  CHECK(no_dropouts["controller"] == "mpc");
  CHECK(no_dropouts["dropouts"] == 0);
  CHECK(no_dropouts["channel_success_probability"] == 1.0);
  CHECK(no_dropouts["design_success_probability"] == 0.9);
  for (const char* bad : {" --success-probability 1.5", " --success-probability -0.1", " --success-probability nan",
                          " --controller stanley --gain stanley.k=1",
                          " --controller stanley --gain stanley.gain_per_s=0", " --gain stanley.gain_per_s=1"}) {
    INFO(bad);
    const int status = std::system((base + bad + quiet).c_str());
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 2);
  }
  fs::remove_all(dir);
}

TEST_CASE("controller names parse and an unknown one is refused listing the names", "[baselines]") {
  for (ControllerKind k :
       {ControllerKind::kMpc, ControllerKind::kPurePursuit, ControllerKind::kStanley, ControllerKind::kLqr})
    CHECK(ParseControllerKind(ControllerName(k)) == k);
  CHECK_THROWS_WITH(ParseControllerKind("mppi"), Catch::Contains("mpc, pure-pursuit, stanley, lqr"));
  // The MPC is a ControllerKind but not a baseline law.
  const Scenario s = LoadScenario(test::SourcePath("configs/car-circle.json"));
  FixedSchedule schedule;
  CHECK_THROWS_WITH(BaselineController(ControllerKind::kMpc, s, schedule, 10.0), Catch::Contains("not a baseline"));
}

TEST_CASE("baseline gains are set by name and checked", "[baselines]") {
  using Field = double& (*)(BaselineGains&);
  const std::pair<const char*, Field> fields[] = {
      {"pure-pursuit.lookahead_ratio_s", [](BaselineGains& x) -> double& { return x.pure_pursuit.lookahead_ratio_s; }},
      {"pure-pursuit.lookahead_min_m", [](BaselineGains& x) -> double& { return x.pure_pursuit.lookahead_min_m; }},
      {"pure-pursuit.lookahead_max_m", [](BaselineGains& x) -> double& { return x.pure_pursuit.lookahead_max_m; }},
      {"stanley.gain_per_s", [](BaselineGains& x) -> double& { return x.stanley.gain_per_s; }},
      {"stanley.softening_speed_mps", [](BaselineGains& x) -> double& { return x.stanley.softening_speed_mps; }},
      {"lqr.position_weight_scale", [](BaselineGains& x) -> double& { return x.lqr_weights.position_weight_scale; }},
      {"lqr.input_weight_scale", [](BaselineGains& x) -> double& { return x.lqr_weights.input_weight_scale; }}};
  BaselineGains g;
  double value = 0.25;
  for (const auto& [name, field] : fields) {
    INFO(name);
    value *= 2;  // 0.5, 1, 2, …, 32: each name sets its own field
    SetBaselineGain(std::string(name) + "=" + std::to_string(value), &g);
    CHECK(field(g) == value);
  }
  value = 0.25;
  for (const auto& [name, field] : fields) CHECK(field(g) == (value *= 2));
  CHECK_NOTHROW(CheckBaselineGains(g));
  for (const char* bad :
       {"stanley.gain_per_s", "stanley.k=1", "=1", "stanley.gain_per_s=", "stanley.gain_per_s=0",
        "stanley.gain_per_s=-1", "stanley.gain_per_s=1x", "stanley.gain_per_s=inf", "stanley.gain_per_s=nan"}) {
    INFO(bad);
    BaselineGains h;
    CHECK_THROWS_WITH(SetBaselineGain(bad, &h), Catch::Contains("--gain"));
    CHECK(h.stanley.gain_per_s == StanleyGains{}.gain_per_s);  // unchanged
  }
  g.pure_pursuit.lookahead_min_m = 40;
  CHECK_THROWS_WITH(CheckBaselineGains(g), Catch::Contains("lookahead_min_m"));
}

TEST_CASE("the LQR's weight scales give the DARE gain of the scaled weights", "[baselines]") {
  const Scenario s = StraightScenario();
  FixedSchedule schedule;
  const ReferenceSample<double> ref = s.Sample(5.0);
  const StateVector<double> x(0.002, 0.004, -0.0005);  // small: no limit is active
  BaselineGains gains;
  gains.lqr_weights = {4.0, 0.25};
  BaselineController controller(Law::kLqr, s, schedule, 20.0, gains);
  const StepResult<2, double> step = controller.Step(ref, x, true, ref.steer_rad);
  REQUIRE(step.limits_active == 0);
  const OperatingPoint<double> op = ref.Operating();
  const StateMatrix<double> q = StateVector<double>(4.0 * s.q1[0], 4.0 * s.q1[1], s.q1[2]).asDiagonal();
  const Eigen::Matrix2d r = 0.25 * Eigen::Vector2d(s.q2[0], s.q2[1]).asDiagonal().toDenseMatrix();
  const DareSolution scaled = SolveDare(ErrorModelA(op, s.vehicle), ErrorModelB(op, s.vehicle), q, r);
  REQUIRE(scaled.converged);
  const InputVector<double> expected = scaled.K * x;
  CHECK(step.u(0) == Approx(expected(0)).margin(1e-12));
  CHECK(step.u(1) == Approx(expected(1)).margin(1e-12));
  // Heavier position weights and a cheaper input: a larger correction than the defaults'.
  BaselineController nominal(Law::kLqr, s, schedule, 20.0);
  CHECK(step.u.norm() > nominal.Step(ref, x, true, ref.steer_rad).u.norm());
}

TEST_CASE("an LQR whose DARE does not converge reports a solver fallback, not ok", "[baselines]") {
  const Scenario s = StraightScenario();
  FixedSchedule schedule;
  const ReferenceSample<double> ref = s.Sample(5.0);
  const StateVector<double> x(0.1, 0.3, -0.02);
  BaselineGains gains;
  gains.lqr.max_iterations = 1;  // one doubling step from P = Q: far from the Riccati solution
  BaselineController failed(Law::kLqr, s, schedule, 20.0, gains);
  const StepResult<2, double> step = failed.Step(ref, x, true, ref.steer_rad);
  REQUIRE_FALSE(failed.last_dare().converged);
  CHECK(step.status == StepStatus::kSolverFallback);
  CHECK(step.fallback == FallbackInput::kZeroCorrection);
  CHECK(step.solver.status == SolverStatus::kSingular);
  CHECK(step.u.isZero());
  // The same step with the default doubling budget converges and is ok, with a non-zero correction.
  BaselineController solved(Law::kLqr, s, schedule, 20.0);
  const StepResult<2, double> ok = solved.Step(ref, x, true, ref.steer_rad);
  REQUIRE(solved.last_dare().converged);
  CHECK(ok.status == StepStatus::kOk);
  CHECK(ok.fallback == FallbackInput::kNone);
  CHECK(ok.u.norm() > 0);
}

TEST_CASE("the channel's success probability overrides the design's in the dropout sequence only", "[baselines]") {
  const Scenario s = StraightScenario();  // design γ̄ = 0.9
  FixedSchedule schedule;
  SimulationOptions o = SimulationOptions::FromScenario(s);
  o.plant = PlantKind::kKinematic;
  o.controller = ControllerKind::kLqr;
  o.time_steps = false;
  o.duration_s = 10.0;
  const SimulationResult design = Simulate(s, schedule, o);
  o.channel_success_probability = s.success_probability;
  const SimulationResult same = Simulate(s, schedule, o);
  REQUIRE(same.trace.size() == design.trace.size());
  for (std::size_t k = 0; k < same.trace.size(); ++k) {
    CHECK(same.trace[k].gamma == design.trace[k].gamma);
    CHECK(same.trace[k].steer_rad == design.trace[k].steer_rad);
  }
  for (const double p : {1.0, 0.5, 0.0}) {
    INFO("channel " << p);
    o.channel_success_probability = p;
    const SimulationResult r = Simulate(s, schedule, o);
    int expected = 0;
    for (std::size_t k = 0; k < r.trace.size(); ++k) {
      const int gamma = DropoutUniform(o.seed, k) < p ? 1 : 0;
      CHECK(r.trace[k].gamma == gamma);
      expected += 1 - gamma;
    }
    CHECK(r.summary["dropouts"] == expected);
    CHECK(r.summary["channel_success_probability"] == p);
    CHECK(r.summary["design_success_probability"] == s.success_probability);
  }
  o.channel_success_probability = 1.5;
  CHECK_THROWS_WITH(Simulate(s, schedule, o), Catch::Contains("[0, 1]"));
}

TEST_CASE("bench/benchlib.py writes design copies the scenario parser accepts, with their own table", "[baselines]") {
  // The sweeps' and the tuning's designs (docs/benchmark.md): a copy of car-circle with γ̄, Δ_u
  // and the weights changed and the rate limit dropped, gridded by the program into `dir`.
  const fs::path dir = fs::temp_directory_path() / ("almmpc-benchlib-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string script =
      "import json, os, sys\n"
      "sys.path.insert(0, os.path.join(sys.argv[1], 'bench'))\n"
      "import benchlib as b\n"
      "v = b.variant('car-circle', sys.argv[2], 'd', success_probability=0.7, error_bound=3.0,\n"
      "              q1_position_scale=2.0, q2_scale=0.5, steer_rate_limit=False)\n"
      "assert v is not None and all(os.path.exists(p) for p in v), v\n"
      "loop = b.load_config('car-loop')['reference']['file']\n"
      "assert os.path.isabs(loop) and os.path.exists(loop), loop\n"
      "assert b.gain_args({'stanley.gain_per_s': 4.0}) == ('stanley.gain_per_s=4.0',)\n";
  {
    std::ofstream out(dir / "check.py");
    out << script;
  }
  const std::string run = "PYTHONDONTWRITEBYTECODE=1 BENCH_ALMMPC=" + std::string(ALMMPC_CLI) + " python3 " +
                          (dir / "check.py").string() + " " + test::SourcePath("") + " " + dir.string() + " >" +
                          (dir / "check.log").string() + " 2>&1";
  REQUIRE(std::system(run.c_str()) == 0);
  const Scenario original = LoadScenario(test::SourcePath("configs/car-circle.json"));
  const Scenario copy = LoadScenario((dir / "car-circle" / "d" / "scenario.json").string());
  CHECK(copy.success_probability == 0.7);
  CHECK(copy.error_bound == 3.0);
  CHECK(copy.range == original.range);
  CHECK(copy.q1[0] == 2.0 * original.q1[0]);
  CHECK(copy.q1[1] == 2.0 * original.q1[1]);
  CHECK(copy.q1[2] == original.q1[2]);
  CHECK(copy.q2[0] == 0.5 * original.q2[0]);
  CHECK(copy.q2[1] == 0.5 * original.q2[1]);
  CHECK(original.limits.HasSteerRate());
  CHECK_FALSE(copy.limits.HasSteerRate());
  CHECK(copy.limits.steer_max_rad == original.limits.steer_max_rad);
  const Table table = LoadTable((dir / "car-circle" / "d" / "table.json").string());
  CHECK_NOTHROW(CheckTableMatchesScenario(table, copy, "table.json"));
  CHECK_THROWS(CheckTableMatchesScenario(table, original, "table.json"));
  fs::remove_all(dir);
}

}  // namespace almmpc
