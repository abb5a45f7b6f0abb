#include "sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>

#include "horizon/horizon_controller.h"
#include "offline/input_error.h"
#include "online/controller.h"
#include "online/input_limits.h"
#include "online/prediction.h"
#include "online/quantizer.h"
#include "sim/baselines.h"
#include "sim/reference_track.h"

namespace almmpc {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

nlohmann::json Distribution(const std::vector<double>& v) {
  return {{"median", Percentile(v, 0.5)},
          {"p99", Percentile(v, 0.99)},
          {"max", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}};
}

}  // namespace

ControllerConfig<double> ControllerConfigFromScenario(const Scenario& s, SolverKind solver) {
  ControllerConfig<double> c;
  c.vehicle = s.vehicle;
  c.q1_diag = StateVector<double>(s.q1[0], s.q1[1], s.q1[2]);
  c.q2_diag = InputVector<double>(s.q2[0], s.q2[1]);
  c.gamma_bar = s.success_probability;
  c.quantizer_error_bound = s.error_bound;
  c.quantizer_range = s.range;
  c.solver = solver;
  c.alm = s.alm;
  c.limits = s.limits;
  return c;
}

namespace {

nlohmann::json Summarise(const std::vector<TraceRow>& trace, const std::array<double, 3>& final_error,
                         const SimulationOptions& o, double sample_time_s, double design_success_probability) {
  nlohmann::json j;
  double sx = 0, sy = 0, sh = 0;
  std::vector<double> iterations, times;
  std::map<std::string, int> statuses;
  int dropouts = 0;
  // λ's largest finite value, and the steps whose correction λ pinned near zero: a solve applied with
  // λ above kPinnedLambdaRatio · λ_low without the λ → ∞ outcome (where U* = 0 is the exact answer).
  // Algorithm 1's trap (docs/controller.md) shows here, never only in an RMS.
  constexpr double kPinnedLambdaRatio = 1e6;
  double lambda_max = 0;
  int pinned = 0, at_infinity = 0;
  for (const TraceRow& r : trace) {
    sx += r.error[0] * r.error[0];
    sy += r.error[1] * r.error[1];
    sh += r.error[2] * r.error[2];
    statuses[r.status] += 1;
    dropouts += r.gamma == 0;
    // Iterations of every step that applied a solve (ok, or stopped at H).
    if (r.status == StepStatusName(StepStatus::kOk) || r.status == StepStatusName(StepStatus::kIterationLimit)) {
      iterations.push_back(r.iterations);
      if (!r.lambda_at_infinity) lambda_max = std::max(lambda_max, r.lambda);  // λ* = ∞ is counted apart
      at_infinity += r.lambda_at_infinity;
      pinned += !r.lambda_at_infinity && r.lambda > kPinnedLambdaRatio * std::max(r.lambda_lower, 1e-300);
    }
    times.push_back(r.step_time_s);
  }
  const double n = std::max<double>(1, static_cast<double>(trace.size()));
  // Settling: the first sample from which the error stays inside the tolerance to the end.
  auto inside = [&](const std::array<double, 3>& e) {
    return std::hypot(e[0], e[1]) <= o.settle_position_m && std::abs(e[2]) <= o.settle_heading_rad;
  };
  std::optional<double> settle;
  if (inside(final_error)) {
    settle = trace.size() * sample_time_s;
    for (std::size_t k = trace.size(); k-- > 0;) {
      if (!inside(trace[k].error)) break;
      settle = trace[k].t_s;
    }
  }
  j["settling_time_s"] = settle ? nlohmann::json(*settle) : nlohmann::json(nullptr);
  j["settling_tolerance"] = {{"position_m", o.settle_position_m}, {"heading_rad", o.settle_heading_rad}};
  j["rms_error"] = {{"x_m", std::sqrt(sx / n)},
                    {"y_m", std::sqrt(sy / n)},
                    {"heading_rad", std::sqrt(sh / n)},
                    {"position_m", std::sqrt((sx + sy) / n)}};
  j["final_error"] = final_error;
  j["iterations"] = Distribution(iterations);
  j["step_time_s"] = Distribution(times);
  j["statuses"] = statuses;
  j["dropouts"] = dropouts;
  j["fallbacks"] = statuses.count("solver-fallback") ? statuses["solver-fallback"] : 0;
  j["steps"] = trace.size();
  j["controller"] = ControllerName(o.controller);
  j["solver"] = SolverName(o.solver);
  j["alm_safeguard"] = AlmSafeguardName(o.alm_safeguard);
  j["lambda_max"] = lambda_max;
  j["pinned_steps"] = pinned;
  j["lambda_at_infinity_steps"] = at_infinity;
  if (o.controller != ControllerKind::kMpc) j["solver_ignored"] = true;  // baselines solve no QP
  j["plant"] = ToString(o.plant);
  j["quantizer"] = o.quantizer == QuantizerKind::kSynthetic ? "synthetic" : "uniform";
  j["seed"] = o.seed;
  j["channel_success_probability"] = o.channel_success_probability.value_or(design_success_probability);
  j["design_success_probability"] = design_success_probability;
  return j;
}

// ‖X‖²_{Q_w} + ‖U‖²_Q of the nominal prediction X = Φx + FU (Y = 0), the trace's cost_J, by
// simulating x_{i+1} = A x_i + B u_i (any horizon; Q1 on x_0…x_{p−1}, W on x_p).
template <typename Sequence>
double PredictedCost(const Scenario& s, const StateMatrix<double>& a, const InputMatrix<double>& b,
                     const StateMatrix<double>& w, StateVector<double> x, const Sequence& u_sequence, int horizon) {
  const StateMatrix<double> q1 = StateVector<double>(s.q1[0], s.q1[1], s.q1[2]).asDiagonal();
  const InputVector<double> q2(s.q2[0], s.q2[1]);
  double cost = 0;
  for (int i = 0; i < horizon; ++i) {
    const InputVector<double> ui = u_sequence.template segment<kInputDim>(kInputDim * i);
    cost += x.dot(q1 * x) + ui.dot(q2.cwiseProduct(ui));
    x = a * x + b * ui;
  }
  return cost + x.dot(w * x);
}

// What the run measures against the track and the limits, besides the time-indexed error.
struct TrackTotals {
  double lateral_sq = 0, lateral_max = 0, heading_sq = 0, heading_max = 0;
  double steer_max = 0, steer_rate_max = 0;
  int command_violations = 0, solver_violations = 0, actuator_clamps = 0, projected = 0, clamped = 0;
  bool aborted = false;
  std::string abort_reason;
  double abort_time_s = 0;
};

// |v| beyond [lo, hi] by more than the slack of the QP's rounding (input_active_set_qp.h).
bool OutsideBox(const InputVector<double>& v, const InputVector<double>& lo, const InputVector<double>& hi) {
  constexpr double kSlack = 1e-9;
  for (int i = 0; i < kInputDim; ++i)
    if (v(i) < lo(i) - kSlack || v(i) > hi(i) + kSlack) return true;
  return false;
}

// The closed loop with any controller: `step(ref, x, ok, previous_steer)` returns a
// StepResult-like value (u, u_quantized, mu, status, solver, entry, limits_active, projected)
// and `sequence()` the U of the last step. `cut_on_dropout`: the MPC's model (4), γ(k) = 0 cuts
// the input (u = 0 applied); false for the baselines, whose step already holds its last command
// on a dropout and which therefore reach the actuator unchanged.
template <typename StepFunction, typename SequenceFunction>
SimulationResult SimulateWith(const Scenario& s, const SimulationOptions& o, StepFunction&& controller_step,
                              SequenceFunction&& sequence, bool cut_on_dropout = true) {
  const double t_sample = s.vehicle.sample_time_s;
  // An open path ends in a stop at its end point: the run ends there.
  const double duration = s.EndTime_s() ? std::min(o.duration_s, *s.EndTime_s()) : o.duration_s;
  const long steps = std::max(1L, std::lround(duration / t_sample));
  const double channel_probability = o.channel_success_probability.value_or(s.success_probability);
  if (!(channel_probability >= 0 && channel_probability <= 1)) {
    throw InputError("simulate: the channel's success probability must be in [0, 1]");
  }
  SimulationResult result;
  result.trace.reserve(static_cast<std::size_t>(steps));
  std::array<double, 3> x = o.initial_error;
  const ReferenceSample<double> start = s.Sample(0.0);
  // A physical plant starts at the reference pose plus x(0), at steady state for the
  // reference's command (v_d, δ_d).
  std::optional<Plant> plant;
  if (o.plant != PlantKind::kLinear) {
    plant.emplace(o.plant, s.vehicle, o.plant_params, start.x_m + x[0], start.y_m + x[1], start.heading_rad + x[2],
                  start.speed_mps, start.steer_rad);
  }
  ReferenceTrack track(s, duration);
  TrackTotals totals;
  double previous_steer = start.steer_rad;  // the steering applied before the first sample
  TrackPosition position;
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * t_sample;
    const ReferenceSample<double> ref = s.Sample(t);
    const int gamma = DropoutUniform(o.seed, static_cast<std::uint64_t>(k)) < channel_probability ? 1 : 0;
    const StateVector<double> xv(x[0], x[1], x[2]);
    const auto t0 = std::chrono::steady_clock::now();
    const auto step = controller_step(ref, xv, gamma == 1, previous_steer);
    const auto t1 = std::chrono::steady_clock::now();
    // What reaches the vehicle: γ(k)·q_u(u) (4), with q_u the real quantiser or the paper's
    // synthetic error û = Δ cos(k) u/(√α M).
    InputVector<double> applied = step.u_quantized;
    if (o.quantizer == QuantizerKind::kSynthetic) {
      applied = step.u;
      if (step.entry.alpha_u > 0) {
        applied += SyntheticQuantizationError(k, step.u, step.entry.alpha_u, s.error_bound, s.range);
      }
    }
    if (cut_on_dropout) applied *= gamma;
    // The actuator's side of the channel with limits: what arrives is kept in the box of the
    // first input (the same rule as the controller's quantising within the box, which makes it
    // the identity for the uniform quantiser; it acts on the synthetic error and on dropouts).
    // The counters measure what leaves the controller, before that clamp: its transmitted input
    // q_u(u) (command_violations) and its solver's or law's u before quantising and its own
    // projection (solver_violations), on the steps where something is transmitted (γ = 1); then
    // how often the actuator's clamp changed what arrived (actuator_clamps).
    InputVector<double> box_lo, box_hi;
    FirstInputBox(s.limits, ref.speed_mps, ref.steer_rad, t_sample, previous_steer, &box_lo, &box_hi);
    if (s.limits.Any()) {
      totals.command_violations += gamma == 1 && OutsideBox(step.u_quantized, box_lo, box_hi);
      totals.solver_violations += gamma == 1 && OutsideBox(step.u, box_lo, box_hi);
      const InputVector<double> arrived = applied;
      applied = applied.cwiseMax(box_lo).cwiseMin(box_hi);
      totals.actuator_clamps += applied != arrived;
    }
    TraceRow row;
    row.t_s = t;
    row.reference = {ref.x_m, ref.y_m, ref.heading_rad};
    row.error = x;
    row.vehicle = {ref.x_m + x[0], ref.y_m + x[1], ref.heading_rad + x[2]};
    if (plant) row.vehicle = {plant->x_m(), plant->y_m(), plant->heading_rad()};
    row.u = {step.u[0], step.u[1]};
    row.reference_speed_mps = ref.speed_mps;
    row.reference_steer_rad = ref.steer_rad;
    row.speed_mps = ref.speed_mps + applied[0];
    row.steer_rad = ref.steer_rad + applied[1];
    row.gamma = gamma;
    row.mu = step.mu;
    row.lambda = step.solver.lambda;
    row.lambda_lower = step.solver.lambda_lower;
    row.lambda_at_infinity = step.solver.status == SolverStatus::kLambdaAtInfinity;
    row.iterations = step.solver.iterations;
    row.status = StepStatusName(step.status);
    row.step_time_s = o.time_steps ? std::chrono::duration<double>(t1 - t0).count() : 0.0;
    for (int i = 0; i < 9; ++i) row.W[static_cast<std::size_t>(i)] = step.entry.W(i / 3, i % 3);
    row.alpha_u = step.entry.alpha_u;
    row.schedule_status = static_cast<int>(step.schedule_status);
    row.limits_active = step.limits_active;
    row.projected = step.projected ? 1 : 0;
    position = track.Locate(row.vehicle[0], row.vehicle[1], row.vehicle[2]);
    row.track_s_m = position.s_m;
    row.lateral_error_m = position.lateral_m;
    row.track_heading_error_rad = position.heading_error_rad;
    row.track_progress_m = position.progress_m;
    row.steer_rate_radps = (row.steer_rad - previous_steer) / t_sample;
    // Totals of the track errors and of the applied input against the limits.
    totals.lateral_sq += position.lateral_m * position.lateral_m;
    totals.lateral_max = std::max(totals.lateral_max, std::abs(position.lateral_m));
    totals.heading_sq += position.heading_error_rad * position.heading_error_rad;
    totals.heading_max = std::max(totals.heading_max, std::abs(position.heading_error_rad));
    totals.steer_max = std::max(totals.steer_max, std::abs(row.steer_rad));
    totals.steer_rate_max = std::max(totals.steer_rate_max, std::abs(row.steer_rate_radps));
    totals.projected += row.projected;
    totals.clamped += step.schedule_status == ScheduleStatus::kClamped;
    previous_steer = row.steer_rad;
    const StateMatrix<double> a = ErrorModelA(ref.Operating(), s.vehicle);
    const InputMatrix<double> b = ErrorModelB(ref.Operating(), s.vehicle);
    if (AppliedSolverInput(step.status)) row.cost = PredictedCost(s, a, b, step.entry.W, xv, sequence(), s.horizon);
    result.trace.push_back(row);
    if (!plant) {
      const StateVector<double> next = a * xv + b * applied;
      x = {next[0], next[1], next[2]};
    } else {
      // The error is measured on the rear axle against the exact reference at the next sample.
      plant->Advance(ref.speed_mps + applied[0], ref.steer_rad + applied[1]);
      const ReferenceSample<double> next = s.Sample(t + t_sample);
      x = {plant->x_m() - next.x_m, plant->y_m() - next.y_m, WrapAngle(plant->heading_rad() - next.heading_rad)};
    }
    const bool finite = std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]);
    if (!finite || std::abs(position.lateral_m) > o.stop_lateral_error_m) {
      totals.aborted = true;
      totals.abort_reason = finite ? "lateral error above simulation.stop_lateral_error_m" : "state not finite";
      totals.abort_time_s = t;
      break;
    }
  }
  // Where the vehicle is after the last step (the trace's rows are taken before each step).
  if (!totals.aborted) {
    const double t_end = static_cast<double>(result.trace.size()) * t_sample;
    const ReferenceSample<double> end = s.Sample(t_end);
    position = plant ? track.Locate(plant->x_m(), plant->y_m(), plant->heading_rad())
                     : track.Locate(end.x_m + x[0], end.y_m + x[1], end.heading_rad + x[2]);
  }
  result.summary = Summarise(result.trace, x, o, t_sample, s.success_probability);
  nlohmann::json& j = result.summary;
  const double n = std::max<double>(1, static_cast<double>(result.trace.size()));
  j["lateral_error_m"] = {{"rms", std::sqrt(totals.lateral_sq / n)}, {"max", totals.lateral_max}};
  j["heading_error_rad"] = {{"rms", std::sqrt(totals.heading_sq / n)}, {"max", totals.heading_max}};
  j["steer_rad"] = {{"max_abs", totals.steer_max}};
  j["steer_rate_radps"] = {{"max_abs", totals.steer_rate_max}};
  j["command_violations"] = totals.command_violations;
  j["solver_violations"] = totals.solver_violations;
  j["actuator_clamps"] = totals.actuator_clamps;
  j["projected_steps"] = totals.projected;
  j["clamped_lookups"] = totals.clamped;
  // Completed: a closed track driven for a full lap, an open one to within 1 m of its end, and
  // no stop condition tripped. The run failed when it was stopped, or when its duration covered
  // the track (a lap, or the open path's end) and the vehicle did not get there; a run shorter
  // than the track ends by its duration and is not judged.
  const bool reached = track.closed() ? position.progress_m >= track.length_m()
                                      : position.beyond_end || position.s_m >= track.length_m() - 1.0;
  j["completed"] = !totals.aborted && reached;
  j["track"] = {{"length_m", track.length_m()}, {"closed", track.closed()}, {"progress_m", position.progress_m}};
  const std::optional<double> track_time = s.EndTime_s() ? s.EndTime_s() : s.LapTime_s();
  const bool covers = track_time && o.duration_s >= *track_time - 0.5 * t_sample;
  const char* end = totals.aborted ? "aborted" : reached ? "completed" : covers ? "behind" : "duration";
  j["end"] = end;
  j["failed"] = totals.aborted || (!reached && covers);
  j["aborted"] = totals.aborted ? nlohmann::json{{"reason", totals.abort_reason}, {"t_s", totals.abort_time_s}}
                                : nlohmann::json(nullptr);
  nlohmann::json limits = nlohmann::json::object();
  if (s.limits.HasSteer()) limits["steer_rad"] = s.limits.steer_max_rad;
  if (s.limits.HasSteerRate()) limits["steer_rate_radps"] = s.limits.steer_rate_max_radps;
  if (s.limits.HasSpeed()) limits["speed_mps"] = {s.limits.speed_min_mps, s.limits.speed_max_mps};
  j["limits"] = limits;
  if (s.path && !s.path->gates().empty()) {
    nlohmann::json gates = nlohmann::json::array();
    int hit = 0;
    for (const Gate& g : s.path->gates()) {
      const double intrusion = GateIntrusion(g, result.trace, s.vehicle.wheelbase_m, s.path->vehicle_width_m());
      hit += intrusion > 0;
      gates.push_back({{"section", g.section},
                       {"x_start_m", g.x_start_m},
                       {"x_end_m", g.x_end_m},
                       {"y_center_m", g.y_center_m},
                       {"width_m", g.width_m},
                       {"intrusion_m", intrusion}});
    }
    j["gates"] = gates;
    j["gates_hit"] = hit;
  }
  return result;
}

template <int P>
SimulationResult SimulateFixed(const Scenario& s, Schedule<double>& schedule, const SimulationOptions& o,
                               const ControllerConfig<double>& config) {
  Controller<P, double> controller(config, schedule);
  StepResult<P, double> last;
  return SimulateWith(
      s, o,
      [&](const ReferenceSample<double>& ref, const StateVector<double>& x, bool ok, double previous_steer_rad) {
        last = controller.Step(ref, x, ok, previous_steer_rad);
        return last;
      },
      [&]() -> const StackedInput<P, double>& { return last.U; });
}

// A baseline (sim/baselines.h) in the same loop, channel and limits as the MPC.
// `told`: the scenario the controller is built from (the limits it knows).
SimulationResult SimulateBaseline(const Scenario& s, const Scenario& told, Schedule<double>& schedule,
                                  const SimulationOptions& o) {
  BaselineController::Law law = BaselineController::Law::kLqr;
  if (o.controller == ControllerKind::kPurePursuit) law = BaselineController::Law::kPurePursuit;
  if (o.controller == ControllerKind::kStanley) law = BaselineController::Law::kStanley;
  const double span_s = s.EndTime_s() ? std::min(o.duration_s, *s.EndTime_s()) : o.duration_s;
  const BaselineGains& gains = o.baseline_gains;
  CheckBaselineGains(gains);
  BaselineController controller(law, told, schedule, span_s, gains);
  // The cost column: J of (18) for [u; 0; …] over the scenario's horizon.
  Eigen::VectorXd sequence = Eigen::VectorXd::Zero(kInputDim * std::max(1, s.horizon));
  SimulationResult r = SimulateWith(
      s, o,
      [&](const ReferenceSample<double>& ref, const StateVector<double>& x, bool ok, double previous_steer_rad) {
        const StepResult<2, double> step = controller.Step(ref, x, ok, previous_steer_rad);
        sequence.head<kInputDim>() = step.u;
        return step;
      },
      [&]() -> const Eigen::VectorXd& { return sequence; }, false);
  nlohmann::json g;
  if (law == BaselineController::Law::kPurePursuit)
    g = {{"lookahead_ratio_s", gains.pure_pursuit.lookahead_ratio_s},
         {"lookahead_min_m", gains.pure_pursuit.lookahead_min_m},
         {"lookahead_max_m", gains.pure_pursuit.lookahead_max_m}};
  if (law == BaselineController::Law::kStanley)
    g = {{"gain_per_s", gains.stanley.gain_per_s}, {"softening_speed_mps", gains.stanley.softening_speed_mps}};
  if (law == BaselineController::Law::kLqr) {
    const LqrWeights& w = gains.lqr_weights;
    g = {{"Q", w.Q(s.q1)},
         {"R", w.R(s.q2)},
         {"position_weight_scale", w.position_weight_scale},
         {"input_weight_scale", w.input_weight_scale}};
  }
  r.summary["baseline_gains"] = g;
  r.summary["dropout_rule"] = "hold the last command (v, delta)";
  return r;
}

}  // namespace

double GateIntrusion(const Gate& gate, const std::vector<TraceRow>& trace, double wheelbase_m, double width_m) {
  double worst = 0;
  for (const TraceRow& r : trace) {
    const double c = std::cos(r.vehicle[2]), sn = std::sin(r.vehicle[2]);
    for (const double along : {0.0, wheelbase_m}) {
      for (const double side : {-0.5 * width_m, 0.5 * width_m}) {
        const double x = r.vehicle[0] + along * c - side * sn, y = r.vehicle[1] + along * sn + side * c;
        if (x < gate.x_start_m || x > gate.x_end_m) continue;
        worst = std::max(worst, std::abs(y - gate.y_center_m) - 0.5 * gate.width_m);
      }
    }
  }
  return worst;
}

ControllerKind ParseControllerKind(const std::string& text, const std::string& option) {
  ControllerKind kind{};
  if (EnumFromName(text, kControllerNames, &kind)) return kind;
  throw InputError(option + ": \"" + text + "\" is not one of mpc, pure-pursuit, stanley, lqr");
}

SolverKind ParseSolverKind(const std::string& text) {
  SolverKind kind{};
  if (EnumFromName(text, kSolverNames, &kind)) return kind;
  std::string names;  // for the message only
  for (const char* name : kSolverNames) names += (names.empty() ? "" : ", ") + std::string(name);
  throw InputError("--solver: \"" + text + "\" is not one of " + names);
}

SimulationOptions SimulationOptions::FromScenario(const Scenario& s) {
  SimulationOptions o;
  o.plant = s.simulation.plant;
  o.solver = s.solver;
  o.alm_safeguard = s.alm.safeguard;
  o.quantizer = s.simulation.quantizer;
  o.seed = s.simulation.seed;
  o.duration_s = s.DefaultDuration_s();
  o.stop_lateral_error_m = s.simulation.stop_lateral_error_m;
  o.initial_error = s.simulation.initial_error;
  o.plant_params = PlantParams::FromScenario(s);
  return o;
}

double DropoutUniform(std::uint64_t seed, std::uint64_t k) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + (k + 1) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::array<double, 3> KinematicErrorStep(const std::array<double, 3>& x, const std::array<double, 2>& u,
                                         const OperatingPoint<double>& op, const VehicleParams<double>& vehicle) {
  const double t = vehicle.sample_time_s, l = vehicle.wheelbase_m;
  const double v_e = op.speed_mps + u[0], d_e = op.steer_rad + u[1], phi_e = op.heading_rad + x[2];
  const double v_d = op.speed_mps, d_d = op.steer_rad, phi_d = op.heading_rad;
  return {x[0] + t * (v_e * std::cos(phi_e) - v_d * std::cos(phi_d)),
          x[1] + t * (v_e * std::sin(phi_e) - v_d * std::sin(phi_d)),
          x[2] + t * (v_e * std::tan(d_e) - v_d * std::tan(d_d)) / l};
}

SimulationResult Simulate(const Scenario& scenario, Schedule<double>& schedule, const SimulationOptions& options) {
  if (!DurationInRange(options.duration_s)) throw InputError(std::string("simulate: duration ") + kDurationRule + " s");
  // What the controller is told: the scenario, or the scenario without its limits (the actuator
  // and the counters keep them).
  Scenario unconstrained;
  if (!options.controller_knows_limits) {
    unconstrained = scenario;
    unconstrained.limits = InputLimits<double>{};
  }
  const Scenario& told = options.controller_knows_limits ? scenario : unconstrained;
  const ControllerConfig<double> config = ControllerConfigFromScenario(told, options.solver);
  if (!config.IsValid()) throw InputError("simulate: the scenario gives an invalid controller configuration");
  if (options.controller != ControllerKind::kMpc) return SimulateBaseline(scenario, told, schedule, options);
  // p = 1, 2 (the paper's): Controller<P>, fixed size, every solver. Other horizons:
  // HorizonController (dense below p = 16, sparse from 16), Algorithm 1 only. Each fixed-size
  // instantiation costs tens of seconds of compile time, so no others are compiled here.
  if (scenario.horizon == 1) return SimulateFixed<1>(scenario, schedule, options, config);
  if (scenario.horizon == 2) return SimulateFixed<2>(scenario, schedule, options, config);
  if (options.solver != SolverKind::kAlm)
    throw InputError("horizon: " + std::to_string(scenario.horizon) + " runs only with the alm solver (got " +
                     SolverName(options.solver) + "); the other solvers are compiled for horizons 1 and 2");
  if (scenario.limits.Any())
    throw InputError("limits: input limits run on horizons 1 and 2 (the fixed-size controller); horizon is " +
                     std::to_string(scenario.horizon));
  HorizonController controller(config, schedule, scenario.horizon);
  if (!controller.ok()) {
    throw InputError("horizon: " + std::to_string(scenario.horizon) + ": the runtime-horizon controller refuses it (" +
                     HorizonControllerStatusName(controller.status()) + ")");
  }
  return SimulateWith(
      scenario, options, [&](const auto& ref, const auto& x, bool ok, double) { return controller.Step(ref, x, ok); },
      [&]() -> const Eigen::VectorXd& { return controller.Sequence(); });
}

std::string TraceCsv(const std::vector<TraceRow>& trace) {
  std::ostringstream o;
  o.precision(17);
  o << "t_s,x_d_m,y_d_m,phi_d_rad,x_e_m,y_e_m,phi_e_rad,err_x_m,err_y_m,err_phi_rad,u_v_mps,u_delta_rad,v_d_mps,"
       "delta_d_rad,v_e_mps,delta_e_rad,gamma,mu,lambda,iterations,cost_J,status,step_time_s,alpha_u,track_s_m,"
       "lateral_m,track_heading_err_rad,schedule_status,limits_active,projected,track_progress_m,steer_rate_radps\n";
  for (const TraceRow& r : trace) {
    o << r.t_s << ',' << r.reference[0] << ',' << r.reference[1] << ',' << r.reference[2] << ',' << r.vehicle[0] << ','
      << r.vehicle[1] << ',' << r.vehicle[2] << ',' << r.error[0] << ',' << r.error[1] << ',' << r.error[2] << ','
      << r.u[0] << ',' << r.u[1] << ',' << r.reference_speed_mps << ',' << r.reference_steer_rad << ',' << r.speed_mps
      << ',' << r.steer_rad << ',' << r.gamma << ',' << r.mu << ',' << r.lambda << ',' << r.iterations << ',' << r.cost
      << ',' << r.status << ',' << r.step_time_s << ',' << r.alpha_u << ',' << r.track_s_m << ',' << r.lateral_error_m
      << ',' << r.track_heading_error_rad << ',' << r.schedule_status << ',' << r.limits_active << ',' << r.projected
      << ',' << r.track_progress_m << ',' << r.steer_rate_radps << '\n';
  }
  return o.str();
}

}  // namespace almmpc
