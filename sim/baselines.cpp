#include "sim/baselines.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <Eigen/LU>

#include "offline/scenario/input_error.h"
#include "online/input_limits.h"
#include "online/model.h"
#include "online/quantizer.h"
#include "sim/reference_track.h"
#include "sim/simulator.h"

namespace almmpc {

ControllerKind ParseControllerKind(const std::string& text, const std::string& option) {
  ControllerKind kind{};
  if (EnumFromName(text, kControllerNames, &kind)) return kind;
  throw InputError(option + ": \"" + text + "\" is not one of mpc, pure-pursuit, stanley, lqr");
}

namespace {

struct PlanePoint {
  double x_m = 0, y_m = 0;
};

// The point of the path at arc length s: s taken modulo the length on a closed path, clamped to
// [0, L] on an open one; linear between the table's rows (Δs ≈ 0.1 m: the chord is within
// Δs²/(8R) of the spline, 2.5e-5 m at R = 50 m).
PlanePoint PointAtArcLength(const PathReference& path, double s_m) {
  const auto& table = path.samples();
  const double length = path.length_m();
  if (path.closed()) {
    s_m = std::fmod(s_m, length);
    if (s_m < 0) s_m += length;
  } else {
    s_m = std::clamp(s_m, 0.0, length);
  }
  const auto upper = std::upper_bound(table.begin(), table.end(), s_m,
                                      [](double s, const PathReference::PathSample& row) { return s < row.s_m; });
  if (upper == table.begin()) return {table.front().x_m, table.front().y_m};
  if (upper == table.end()) return {table.back().x_m, table.back().y_m};
  const PathReference::PathSample& a = *(upper - 1);
  const PathReference::PathSample& b = *upper;
  const double f = b.s_m > a.s_m ? (s_m - a.s_m) / (b.s_m - a.s_m) : 0.0;
  return {a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)};
}

double RiccatiResidual(const StateMatrix<double>& a, const InputMatrix<double>& b, const StateMatrix<double>& q,
                       const Eigen::Matrix2d& r, const StateMatrix<double>& p) {
  const Eigen::Matrix2d s = r + b.transpose() * p * b;
  const Eigen::Matrix<double, 2, 3> bpa = b.transpose() * p * a;
  const StateMatrix<double> rhs = q + a.transpose() * p * a - bpa.transpose() * s.ldlt().solve(bpa);
  return (rhs - p).norm() / std::max(1.0, p.norm());
}

}  // namespace

DareSolution SolveDare(const StateMatrix<double>& a, const InputMatrix<double>& b, const StateMatrix<double>& q,
                       const Eigen::Matrix2d& r, const LqrOptions& options) {
  DareSolution out;
  StateMatrix<double> ak = a;
  StateMatrix<double> g = b * r.ldlt().solve(b.transpose());
  StateMatrix<double> h = q;
  const StateMatrix<double> identity = StateMatrix<double>::Identity();
  for (int k = 0; k < options.max_iterations; ++k) {
    const Eigen::PartialPivLU<StateMatrix<double>> lu(identity + g * h);
    const StateMatrix<double> s_a = lu.solve(ak);  // (I + G H)⁻¹ A_k
    const StateMatrix<double> s_g = lu.solve(g);   // (I + G H)⁻¹ G
    const StateMatrix<double> h_next = h + ak.transpose() * h * s_a;
    const StateMatrix<double> g_next = g + ak * s_g * ak.transpose();
    const StateMatrix<double> a_next = ak * s_a;
    const double change = (h_next - h).norm() / std::max(1.0, h_next.norm());
    h = 0.5 * (h_next + h_next.transpose());
    g = 0.5 * (g_next + g_next.transpose());
    ak = a_next;
    out.iterations = k + 1;
    if (!h.allFinite()) break;
    if (change <= options.tolerance) {
      out.converged = true;
      break;
    }
  }
  out.P = h;
  const Eigen::Matrix2d s = r + b.transpose() * h * b;
  out.K = -s.ldlt().solve(b.transpose() * h * a);
  out.relative_residual = RiccatiResidual(a, b, q, r, h);
  out.converged = out.converged && std::isfinite(out.relative_residual) && out.K.allFinite();
  return out;
}

void SetBaselineGain(const std::string& assignment, BaselineGains* gains) {
  const std::size_t eq = assignment.find('=');
  const std::string name = assignment.substr(0, eq);
  const std::pair<const char*, double*> table[] = {
      {"pure-pursuit.lookahead_ratio_s", &gains->pure_pursuit.lookahead_ratio_s},
      {"pure-pursuit.lookahead_min_m", &gains->pure_pursuit.lookahead_min_m},
      {"pure-pursuit.lookahead_max_m", &gains->pure_pursuit.lookahead_max_m},
      {"stanley.gain_per_s", &gains->stanley.gain_per_s},
      {"stanley.softening_speed_mps", &gains->stanley.softening_speed_mps},
      {"lqr.position_weight_scale", &gains->lqr_weights.position_weight_scale},
      {"lqr.input_weight_scale", &gains->lqr_weights.input_weight_scale}};
  double* target = nullptr;
  for (const auto& [key, field] : table)
    if (name == key) target = field;
  if (eq == std::string::npos || target == nullptr) {
    throw InputError("--gain: \"" + assignment +
                     "\" is not NAME=VALUE with NAME one of pure-pursuit.lookahead_ratio_s, "
                     "pure-pursuit.lookahead_min_m, pure-pursuit.lookahead_max_m, stanley.gain_per_s, "
                     "stanley.softening_speed_mps, lqr.position_weight_scale, lqr.input_weight_scale");
  }
  const std::string text = assignment.substr(eq + 1);
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || !std::isfinite(value) || !(value > 0)) {
    throw InputError("--gain: " + name + ": \"" + text + "\" is not a finite number > 0");
  }
  *target = value;
}

void CheckBaselineGains(const BaselineGains& gains) {
  if (!(gains.pure_pursuit.lookahead_min_m <= gains.pure_pursuit.lookahead_max_m)) {
    throw InputError("--gain: pure-pursuit.lookahead_min_m must be <= pure-pursuit.lookahead_max_m");
  }
}

double PurePursuitSteer(double wheelbase_m, double alpha_rad, double distance_m) {
  return std::atan(2.0 * wheelbase_m * std::sin(alpha_rad) / distance_m);
}

double StanleySteer(double heading_error_rad, double cross_track_m, double speed_mps, const StanleyGains& gains) {
  return heading_error_rad + std::atan2(gains.gain_per_s * cross_track_m, gains.softening_speed_mps + speed_mps);
}

BaselineController::BaselineController(ControllerKind law, const Scenario& scenario, Schedule<double>& schedule,
                                       double track_span_s, const BaselineGains& gains)
    : law_(law),
      scenario_(&scenario),
      schedule_(&schedule),
      config_(ControllerConfigFromScenario(scenario, SolverKind::kAlm)),
      gains_(gains),
      path_(ReferenceTrack(scenario, track_span_s).path()) {
  if (law == ControllerKind::kMpc) throw InputError("baseline: the MPC is not a baseline law");
}

InputVector<double> BaselineController::Command(const ReferenceSample<double>& ref, const StateVector<double>& x,
                                                int* iterations) {
  // The pose the MPC also sees: reference pose + measured error (rear axle).
  const double l = scenario_->vehicle.wheelbase_m;
  const double x_m = ref.x_m + x(0), y_m = ref.y_m + x(1), heading = ref.heading_rad + x(2);
  *iterations = 0;
  switch (law_) {
    case ControllerKind::kPurePursuit: {
      const PathProjection rear = path_->Project(x_m, y_m, rear_hint_m_);
      rear_hint_m_ = rear.s_m;
      const PurePursuitGains& g = gains_.pure_pursuit;
      const double lookahead = std::clamp(g.lookahead_ratio_s * ref.speed_mps, g.lookahead_min_m, g.lookahead_max_m);
      const PlanePoint target = PointAtArcLength(*path_, rear.s_m + lookahead);
      const double dx = target.x_m - x_m, dy = target.y_m - y_m, distance = std::hypot(dx, dy);
      // At an open path's end the target reaches the vehicle: keep the path's steering there.
      if (!(distance > 1e-6)) return {ref.speed_mps, ref.steer_rad};
      const double alpha = WrapAngle(std::atan2(dy, dx) - heading);
      return {ref.speed_mps, PurePursuitSteer(l, alpha, distance)};
    }
    case ControllerKind::kStanley: {
      const double xf = x_m + l * std::cos(heading), yf = y_m + l * std::sin(heading);
      const PathProjection front = path_->Project(xf, yf, front_hint_m_);
      front_hint_m_ = front.s_m;
      const double heading_error = WrapAngle(front.heading_rad - heading);
      return {ref.speed_mps, StanleySteer(heading_error, -front.lateral_m, ref.speed_mps, gains_.stanley)};
    }
    case ControllerKind::kLqr: {
      const OperatingPoint<double> op = ref.Operating();
      const bool same = have_dare_ && op.heading_rad == dare_op_.heading_rad && op.speed_mps == dare_op_.speed_mps &&
                        op.steer_rad == dare_op_.steer_rad;
      if (!same) {
        const StateMatrix<double> a = ErrorModelA(op, scenario_->vehicle);
        const InputMatrix<double> b = ErrorModelB(op, scenario_->vehicle);
        const LqrWeights& w = gains_.lqr_weights;
        const std::array<double, 3> qd = w.Q(scenario_->q1);
        const std::array<double, 2> rd = w.R(scenario_->q2);
        const StateMatrix<double> q = StateVector<double>(qd[0], qd[1], qd[2]).asDiagonal();
        const Eigen::Matrix2d r = Eigen::Vector2d(rd[0], rd[1]).asDiagonal();
        dare_ = SolveDare(a, b, q, r, gains_.lqr);
        dare_op_ = op;
        have_dare_ = true;
        *iterations = dare_.iterations;
      }
      // A DARE that did not converge gives no gain: the zero correction, reported by Step.
      const InputVector<double> u = dare_.converged ? InputVector<double>(dare_.K * x) : InputVector<double>::Zero();
      return {ref.speed_mps + u(0), ref.steer_rad + u(1)};
    }
    case ControllerKind::kMpc:  // refused by the constructor
      break;
  }
  return {ref.speed_mps, ref.steer_rad};
}

StepResult<2, double> BaselineController::Step(const ReferenceSample<double>& ref,
                                               const StateVector<double>& measured_error, bool measurement_ok,
                                               double previous_steer_rad) {
  StepResult<2, double> result;
  result.fallback = FallbackInput::kNone;
  const OperatingPoint<double> op = ref.Operating();
  const InputVector<double> reference_input(ref.speed_mps, ref.steer_rad);
  const bool finite = internal::AllFinite(measured_error);
  if (!measurement_ok || !finite) {
    // Hold the last command (absolute v, δ): nothing new is transmitted.
    const double v = have_command_ ? held_speed_mps_ : ref.speed_mps;
    const double d = std::isfinite(previous_steer_rad) ? previous_steer_rad : ref.steer_rad;
    result.u = InputVector<double>(v, d) - reference_input;
    result.u_quantized = result.u;
    result.status = measurement_ok ? StepStatus::kNonFiniteError : StepStatus::kMeasurementDropout;
    result.entry.alpha_u = 0;
    internal::KeepWithinLimits(config_, op, previous_steer_rad, &result);
    result.U.head<kInputDim>() = result.u_quantized;
    return result;
  }
  int iterations = 0;
  const InputVector<double> command = Command(ref, measured_error, &iterations);
  result.solver.iterations = iterations;
  const bool law_failed = law_ == ControllerKind::kLqr && !dare_.converged;
  result.solver.status = law_failed ? SolverStatus::kSingular : SolverStatus::kOk;
  result.u = command - reference_input;
  // The law's command clipped to the actuator's box (how geometric laws are used).
  if (config_.limits.Any()) {
    InputVector<double> lo, hi;
    FirstInputBox(config_.limits, op.speed_mps, op.steer_rad, config_.vehicle.sample_time_s, previous_steer_rad, &lo,
                  &hi);
    const InputVector<double> clipped = result.u.cwiseMax(lo).cwiseMin(hi);
    if (clipped(0) != result.u(0)) result.limits_active |= kLimitSpeed;
    if (clipped(1) != result.u(1)) result.limits_active |= kLimitSteer;
    result.projected = clipped != result.u;
    result.u = clipped;
  }
  // The MPC's channel: α_u of the same schedule lookup, the same quantiser.
  result.schedule_status = schedule_->Lookup(op, &result.entry);
  const bool usable = result.schedule_status != ScheduleStatus::kUnavailable && std::isfinite(result.entry.alpha_u) &&
                      result.entry.alpha_u > 0 && result.entry.alpha_u < 1;
  if (usable) {
    internal::QuantizeStep(config_, &result);
    result.status = StepStatus::kOk;
    if (law_failed) {  // the zero correction of a failed DARE, not a solution
      result.status = StepStatus::kSolverFallback;
      result.fallback = FallbackInput::kZeroCorrection;
    }
  } else {
    result.entry.alpha_u = 0;
    result.u_quantized = result.u;
    result.status = StepStatus::kScheduleUnavailable;
  }
  internal::KeepWithinLimits(config_, op, previous_steer_rad, &result);
  result.U.head<kInputDim>() = result.u;
  held_speed_mps_ = ref.speed_mps + result.u_quantized(0);
  have_command_ = true;
  return result;
}

}  // namespace almmpc
