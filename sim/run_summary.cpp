#include "sim/run_summary.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include "online/schedule.h"
#include "sim/gates.h"

namespace almmpc {
namespace {

// A step that applied its solve (AppliedSolverInput: ok, or stopped at H), by the status name the
// trace and the summary carry.
bool AppliedSolve(const std::string& status_name) {
  StepStatus status{};
  return EnumFromName(status_name, kStepStatusNames, &status) && AppliedSolverInput(status);
}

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

void TrackTotals::Add(const TraceRow& row) {
  lateral_sq += row.lateral_error_m * row.lateral_error_m;
  lateral_max = std::max(lateral_max, std::abs(row.lateral_error_m));
  heading_sq += row.track_heading_error_rad * row.track_heading_error_rad;
  heading_max = std::max(heading_max, std::abs(row.track_heading_error_rad));
  steer_max = std::max(steer_max, std::abs(row.steer_rad));
  steer_rate_max = std::max(steer_rate_max, std::abs(row.steer_rate_radps));
  projected += row.projected;
  clamped += row.schedule_status == static_cast<int>(ScheduleStatus::kClamped);
}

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
  int pinned = 0, at_infinity = 0, zeroed_speed = 0, zeroed_steer = 0;
  for (const TraceRow& r : trace) {
    sx += r.error[0] * r.error[0];
    sy += r.error[1] * r.error[1];
    sh += r.error[2] * r.error[2];
    statuses[r.status] += 1;
    dropouts += r.gamma == 0;
    // The transmitted steps whose correction the quantiser rounded to zero, per component.
    if (r.gamma == 1) {
      zeroed_speed += (r.zeroed & kZeroedSpeed) != 0;
      zeroed_steer += (r.zeroed & kZeroedSteer) != 0;
    }
    // Iterations of every step that applied a solve (ok, or stopped at H).
    if (AppliedSolve(r.status)) {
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
  j["quantizer_zeroed_steps"] = {{"speed", zeroed_speed}, {"steer", zeroed_steer}};
  if (o.controller != ControllerKind::kMpc) j["solver_ignored"] = true;  // baselines solve no QP
  j["plant"] = ToString(o.plant);
  j["plant_actuator"] = {{"input_delay_s", o.plant_params.input_delay_s},
                         {"steer_time_constant_s", o.plant_params.steer_time_constant_s}};
  j["quantizer"] = o.quantizer == QuantizerKind::kSynthetic ? "synthetic" : "uniform";
  j["seed"] = o.seed;
  j["channel_success_probability"] = o.channel_success_probability.value_or(design_success_probability);
  j["design_success_probability"] = design_success_probability;
  return j;
}

void AddTrackSummary(const Scenario& s, const SimulationOptions& o, const std::vector<TraceRow>& trace,
                     const TrackTotals& totals, const ReferenceTrack& track, const TrackPosition& position,
                     nlohmann::json* summary) {
  nlohmann::json& j = *summary;
  const double t_sample = s.vehicle.sample_time_s;
  const double n = std::max<double>(1, static_cast<double>(trace.size()));
  // Settled: from the first sample within kSettledBandM of the track to the end, so that a start
  // off the path (0.5 m on the car circle) does not stand in for the tracking error.
  std::size_t first_in = trace.size();
  for (std::size_t k = 0; k < trace.size(); ++k) {
    if (std::abs(trace[k].lateral_error_m) <= kSettledBandM) {
      first_in = k;
      break;
    }
  }
  // The lateral RMS from sample `from` to the end, and that sample's time; both null when `from`
  // is past the last sample.
  const auto tail_rms = [&trace](std::size_t from) -> std::pair<nlohmann::json, nlohmann::json> {
    if (from >= trace.size()) return {nullptr, nullptr};
    double sq = 0;
    for (std::size_t k = from; k < trace.size(); ++k) sq += trace[k].lateral_error_m * trace[k].lateral_error_m;
    return {std::sqrt(sq / static_cast<double>(trace.size() - from)), trace[from].t_s};
  };
  const auto [settled_rms, settled_from_s] = tail_rms(first_in);
  // Steady: the samples after the first kSteadyFromFraction of the run, to the end.
  const auto [steady_rms, steady_from_s] =
      tail_rms(static_cast<std::size_t>(kSteadyFromFraction * static_cast<double>(trace.size())));
  j["lateral_error_m"] = {{"rms", std::sqrt(totals.lateral_sq / n)},
                          {"max", totals.lateral_max},
                          {"settled_rms", settled_rms},
                          {"settled_from_s", settled_from_s},
                          {"settled_band_m", kSettledBandM},
                          {"steady_rms", steady_rms},
                          {"steady_from_s", steady_from_s},
                          {"steady_from_fraction", kSteadyFromFraction}};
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
  if (const std::optional<double> width = s.BodyWidth_m()) {
    const CorridorExtent corridor = BodyCorridor(trace, s.vehicle.wheelbase_m, *width);
    j["corridor"] = {{"width_m", *width}, {"max_edge_offset_m", corridor.max_edge_offset_m}, {"t_s", corridor.t_s}};
  }
  if (s.path && !s.path->gates().empty()) {
    nlohmann::json gates = nlohmann::json::array();
    int hit = 0;
    for (const Gate& g : s.path->gates()) {
      const double intrusion = GateIntrusion(g, trace, s.vehicle.wheelbase_m, *s.BodyWidth_m());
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
}

std::vector<std::string> RunWarnings(const nlohmann::json& summary) {
  std::vector<std::string> warnings;
  if (summary.value("controller", std::string()) != ControllerName(ControllerKind::kMpc)) return warnings;
  const nlohmann::json statuses = summary.value("statuses", nlohmann::json::object());
  int solved = 0;
  for (const auto& [name, count] : statuses.items())
    if (AppliedSolve(name)) solved += count.get<int>();
  const int at_infinity = summary.value("lambda_at_infinity_steps", 0);
  if (solved > 0 && at_infinity > kLambdaAtInfinityWarnShare * solved) {
    std::ostringstream w;
    w << "the min-max answered lambda* = infinity, whose input is U* = 0 (no correction), on " << at_infinity << " of "
      << solved << " solved steps: the quantiser's bound f of (26) outweighs every correction at horizon "
      << summary.value("horizon", 0) << " (docs/tracking.md, \"The robust plan at long horizons\")";
    warnings.push_back(w.str());
  }
  return warnings;
}

}  // namespace almmpc
