// almmpc — the closed loop shared by the simulator's translation units (sim/simulator.cpp and
// sim/fixed_horizon_*.cpp); internal to almmpc::sim, not an interface.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "offline/scenario/input_error.h"
#include "online/actuator.h"
#include "online/actuator_identifier.h"
#include "online/config_fields.h"
#include "online/controller.h"
#include "online/input_limits.h"
#include "online/prediction.h"
#include "online/quantizer.h"
#include "sim/reference_track.h"
#include "sim/run_summary.h"
#include "sim/simulator.h"

namespace almmpc::closed_loop {

// ‖X‖²_{Q_w} + ‖U‖²_Q of the nominal prediction X = Φx + FU (Y = 0), the trace's cost_J, by
// simulating x_{i+1} = A x_i + B u_i (any horizon; Q1 on x_0…x_{p−1}, W on x_p).
// A and B are the step's (those of `ref`); with `preview` (the samples k+1…, as the controller
// got them) the later stages run along the path (A_i, B_i at the reference's sample k+i over the
// prediction step mT, as the controller predicts), W the current entry's.
template <typename Sequence>
double PredictedCost(const Scenario& s, const ReferenceSample<double>* preview, const StateMatrix<double>& a,
                     const InputMatrix<double>& b, const StateMatrix<double>& w, StateVector<double> x,
                     const Sequence& u_sequence, int horizon) {
  const StateMatrix<double> q1 = StateVector<double>(s.q1[0], s.q1[1], s.q1[2]).asDiagonal();
  const InputVector<double> q2(s.q2[0], s.q2[1]);
  VehicleParams<double> stage_vehicle = s.vehicle;
  stage_vehicle.sample_time_s *= static_cast<double>(s.prediction_step);
  double cost = 0;
  for (int i = 0; i < horizon; ++i) {
    const InputVector<double> ui = u_sequence.template segment<kInputDim>(kInputDim * i);
    cost += x.dot(q1 * x) + ui.dot(q2.cwiseProduct(ui));
    if (preview != nullptr && i > 0) {
      const OperatingPoint<double> op = preview[i - 1].Operating();
      x = ErrorModelA(op, stage_vehicle) * x + ErrorModelB(op, stage_vehicle) * ui;
    } else {
      x = a * x + b * ui;
    }
  }
  return cost + x.dot(w * x);
}

// The plant's pose against a reference sample: the error state (x, y, wrapped heading).
inline std::array<double, 3> ErrorTo(const Plant& plant, const ReferenceSample<double>& sample) {
  return {plant.x_m() - sample.x_m, plant.y_m() - sample.y_m, WrapAngle(plant.heading_rad() - sample.heading_rad)};
}

// The rounding slack of a bound b: the QP's (input_active_set_qp.h), and for a float controller
// also float's rounding of the box it computed itself (16 ε_float of the bound's magnitude), which
// the double actuator sees as a violation of ~1e-8 rad that no real actuator could resolve.
inline double BoxSlack(const SimulationOptions& o, double bound) {
  constexpr double kSlack = 1e-9;
  if (o.scalar == ControllerScalar::kDouble) return kSlack;
  return kSlack + 16.0 * std::numeric_limits<float>::epsilon() * (1.0 + std::abs(bound));
}

// v beyond [lo, hi] by more than the slack of the rounding.
inline bool OutsideBox(const SimulationOptions& o, const InputVector<double>& v, const InputVector<double>& lo,
                       const InputVector<double>& hi) {
  for (int i = 0; i < kInputDim; ++i)
    if (v(i) < lo(i) - BoxSlack(o, lo(i)) || v(i) > hi(i) + BoxSlack(o, hi(i))) return true;
  return false;
}

// The step's own figures in the trace row: solver, schedule entry, limits (any StepResult-like value).
template <typename Step>
void RecordStep(const Step& step, TraceRow* row) {
  row->mu = step.mu;
  row->lambda = step.solver.lambda;
  row->lambda_lower = step.solver.lambda_lower;
  row->lambda_at_infinity = step.solver.status == SolverStatus::kLambdaAtInfinity;
  for (int i = 0; i < kInputDim; ++i)
    if (step.u(i) != 0.0 && step.u_quantized(i) == 0.0) row->zeroed |= i == 0 ? kZeroedSpeed : kZeroedSteer;
  row->iterations = step.solver.iterations;
  row->status = StepStatusName(step.status);
  for (int i = 0; i < 9; ++i) row->W[static_cast<std::size_t>(i)] = step.entry.W(i / 3, i % 3);
  row->alpha_u = step.entry.alpha_u;
  row->schedule_status = static_cast<int>(step.schedule_status);
  row->limits_active = step.limits_active;
  row->projected = step.projected ? 1 : 0;
}

// What reaches the vehicle from step k's result: γ(k)·q_u(u) (4), with q_u the real quantiser or
// the paper's synthetic error û = Δ cos(k) u/(√α M); `cut_on_dropout` as SimulateWith's.
// The actuator's side of the channel with limits: what arrives is kept in the box of the first
// input (the same rule as the controller's quantising within the box, which makes it the identity
// for the uniform quantiser; it acts on the synthetic error and on dropouts). The counters measure
// what leaves the controller, before that clamp: its transmitted input q_u(u)
// (command_violations) and its solver's or law's u before quantising and its own projection
// (solver_violations), on the steps where something is transmitted (γ = 1); then how often the
// actuator's clamp changed what arrived (actuator_clamps).
template <typename Step>
InputVector<double> Actuate(const Scenario& s, const SimulationOptions& o, const Step& step, long k, int gamma,
                            bool cut_on_dropout, const ReferenceSample<double>& ref, double previous_steer,
                            TrackTotals* totals, const InputVector<double>* held = nullptr) {
  InputVector<double> applied = step.u_quantized;
  if (o.quantizer == QuantizerKind::kSynthetic) {
    applied = step.u;
    if (step.entry.alpha_u > 0) {
      applied += SyntheticQuantizationError(k, step.u, step.entry.alpha_u, s.error_bound, s.range);
    }
  }
  if (cut_on_dropout) applied *= gamma;
  if (gamma == 0 && held != nullptr) applied = *held;  // the `plan` rule: the last plan's next input
  if (!s.limits.Any()) return applied;
  InputVector<double> box_lo, box_hi;
  FirstInputBox(s.limits, ref.speed_mps, ref.steer_rad + step.steer_feedforward_rad, s.vehicle.sample_time_s,
                previous_steer, &box_lo, &box_hi);
  totals->command_violations += gamma == 1 && OutsideBox(o, step.u_quantized, box_lo, box_hi);
  totals->solver_violations += gamma == 1 && OutsideBox(o, step.u, box_lo, box_hi);
  totals->actuator_clamps += OutsideBox(o, applied, box_lo, box_hi);  // moved by more than rounding
  applied = applied.cwiseMax(box_lo).cwiseMin(box_hi);
  return applied;
}

// The closed loop with any controller: `step(ref, x, ok, previous_steer, measured, preview)` (measured false:
// x is the `predict` rule's estimate) returns a
// StepResult-like value (u, u_quantized, mu, status, solver, entry, limits_active, projected)
// and `sequence()` the U of the last step. `cut_on_dropout`: the MPC's model (4), γ(k) = 0 cuts
// the input (u = 0 applied); false for the baselines, whose step already holds its last command
// on a dropout and which therefore reach the actuator unchanged.
//
// `predictor`: the MPC's actuator predictor (online/actuator.h), null for the baselines. When it is
// active the controller steps at the reference sample of t + lead_s, on the error predicted to then
// (PredictedError); it records each command sent. `rule`: the MPC's dropout rule (the baselines
// hold their last command whatever it is): `predict` steps the controller on the last measured
// pose carried through the commands sent since, `plan` has the actuator play the last plan's next
// inputs.
template <typename StepFunction, typename SequenceFunction>
SimulationResult SimulateWith(const Scenario& s, const SimulationOptions& o, StepFunction&& controller_step,
                              SequenceFunction&& sequence, bool cut_on_dropout = true,
                              ActuatorPredictor<double>* predictor = nullptr, const SlipModel<double>& slip = {},
                              DropoutRule rule = DropoutRule::kZero) {
  const double t_sample = s.vehicle.sample_time_s;
  // An open path ends in a stop at its end point: the run ends there (with the arc index, when
  // the vehicle's foot gets there, below).
  const bool arc_index = s.reference_index == ReferenceIndex::kArc;
  const double duration = s.EndTime_s() && !arc_index ? std::min(o.duration_s, *s.EndTime_s()) : o.duration_s;
  const long steps = std::max(1L, std::lround(duration / t_sample));
  const double channel_probability = o.channel_success_probability.value_or(s.success_probability);
  if (!(channel_probability >= 0 && channel_probability <= 1)) {
    throw InputError("simulate: the channel's success probability must be in [0, 1]");
  }
  // `reference_index: arc` steps on the reference at the vehicle's foot on the track: it needs
  // the vehicle's pose, which the linear plant (whose state is the time-indexed error) has not.
  if (arc_index && o.plant == PlantKind::kLinear) {
    throw InputError(
        "reference_index: arc needs a kinematic or dynamic plant (simulation.plant, --plant); the linear plant's "
        "state is the time-indexed error");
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
  PathClock<double> clock;  // `reference_index: arc`: the reference's time at the vehicle's foot
  TrackTotals totals;
  double previous_steer = start.steer_rad;  // the steering applied before the first sample
  const bool recording = predictor != nullptr && predictor->valid();
  // The delay identified online within `vehicle.input_delay_range_s`, or by default within [0.5 d,
  // 1.5 d] of the told d (IdentifiedDelayRange; online/actuator_identifier.h).
  const std::optional<std::array<double, 2>> delay_range = IdentifiedDelayRange(s);
  const bool identify = recording && delay_range.has_value();
  const bool predicting = recording && (predictor->active() || identify);
  if (recording) predictor->Reset(start.speed_mps, start.steer_rad);
  std::optional<ActuatorDelayIdentifier<double>> identifier;
  if (identify) {
    identifier.emplace(predictor->model(), (*delay_range)[0], (*delay_range)[1], s.vehicle);
    if (!identifier->valid())
      throw InputError("vehicle.input_delay_range_s: must hold vehicle.input_delay_s and be at most " +
                       std::to_string(kMaxDelaySamples) + " samples of T");
    identifier->Reset(start.speed_mps, start.steer_rad);
  }
  // `predict`: the estimated pose, once measured (online/actuator.h).
  DropoutEstimate<double> estimate;
  // `plan`: the last plan that arrived, and the sample it arrived at.
  Eigen::VectorXd plan = Eigen::VectorXd::Zero(kInputDim * std::max(1, s.horizon));
  long plan_sample = -1;
  int estimated_steps = 0, plan_steps = 0;
  double observer_heading = 0;  // the slip observer's d̂_φ at the last step (the predictor's, the estimate's)
  TrackPosition position;
  // With `preview`: the reference at the horizon's samples after the step's own (its time plus
  // (1 + i m)T, i = 0…p−1, m the prediction step), the controller's prediction along the path and
  // the cost column's.
  std::vector<ReferenceSample<double>> preview(static_cast<std::size_t>(std::max(1, s.horizon)));
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * t_sample;
    const int gamma = DropoutUniform(o.seed, static_cast<std::uint64_t>(k)) < channel_probability ? 1 : 0;
    // The reference's time the controller steps at: t, or with `reference_index: arc` the time
    // of the vehicle's foot (measured; on a loss the clock runs on), and the error against it.
    double t_index = t;
    if (arc_index) {
      t_index = gamma == 1 ? clock.Measure(track.path()->View(), plant->x_m(), plant->y_m()) : clock.Coast(t_sample);
      const ReferenceSample<double> at = s.Sample(t_index);
      x = ErrorTo(*plant, at);
    }
    // The predictor the controller steps on: the told one, or the identified delay's.
    const ActuatorPredictor<double>* pred = identify ? &identifier->current() : predictor;
    const double lead_s = predicting ? pred->lead_s() : 0.0;
    // The reference sample the command acts at: t + d + τ when the controller knows its actuator.
    const ReferenceSample<double> ref = s.ControlSample(t_index + lead_s);
    if (s.preview)
      for (std::size_t i = 0; i < preview.size(); ++i)
        preview[i] =
            s.ControlSample(ref.time_s + static_cast<double>(1 + static_cast<long>(i) * s.prediction_step) * t_sample);
    const ReferenceSample<double>* ahead = s.preview ? preview.data() : nullptr;
    const StateVector<double> xv(x[0], x[1], x[2]);
    const auto t0 = std::chrono::steady_clock::now();
    // The reference now, for the predictor and the `predict` rule (ref itself without a lead).
    const bool estimating = rule == DropoutRule::kPredict && recording;
    const ReferenceSample<double> now = predicting || estimating ? s.ControlSample(t_index) : ref;
    // The slip angle the predictor's heading leaves out (as PredictedError), for the identifier and
    // the `predict` rule's estimate.
    const double slip_now = identify || estimating
                                ? SlipFeedforwardAt(slip, now, s.vehicle.wheelbase_m).heading_rad + observer_heading
                                : 0.0;
    if (identify) {
      // The identifier scores on the measured pose, the heading less the slip angle.
      if (gamma == 1) {
        identifier->Measure(now.x_m + xv(0), now.y_m + xv(1), now.heading_rad + xv(2) - slip_now);
      } else {
        identifier->Lose();
      }
      pred = &identifier->current();
    }
    StateVector<double> x_known = xv;
    bool known = gamma == 1;
    if (estimating) {
      if (known) {
        estimate.Measure(now, xv, slip_now);
      } else if (estimate.Predict(*pred, now, slip_now, &x_known)) {
        known = true;
        ++estimated_steps;
      }
    }
    const StateVector<double> x_step =
        predicting ? PredictedError(*pred, slip, s.vehicle.wheelbase_m, now, ref, x_known, observer_heading) : x_known;
    const auto step = controller_step(ref, x_step, known, previous_steer, gamma == 1, ahead);
    observer_heading = step.observer_heading_rad;
    const auto t1 = std::chrono::steady_clock::now();
    InputVector<double> held = InputVector<double>::Zero();
    // The plan's stage in force k − plan_sample samples after it arrived: stage 0 lasts one sample,
    // the later ones the prediction step.
    const long plan_stage =
        plan_sample < 0 || k == plan_sample ? 0 : 1 + (k - plan_sample - 1) / static_cast<long>(s.prediction_step);
    const bool play_plan = rule == DropoutRule::kPlan && gamma == 0 && plan_sample >= 0 &&
                           plan_stage < static_cast<long>(plan.size() / kInputDim);
    if (play_plan) {
      held = plan.segment<kInputDim>(kInputDim * static_cast<Eigen::Index>(plan_stage));
      ++plan_steps;
    }
    const InputVector<double> applied = Actuate(s, o, step, k, known ? 1 : 0, cut_on_dropout, ref, previous_steer,
                                                &totals, play_plan ? &held : nullptr);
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
    row.steer_rad = ref.steer_rad + step.steer_feedforward_rad + applied[1];
    row.steer_feedforward_rad = step.steer_feedforward_rad;
    row.heading_offset_rad = step.heading_offset_rad;
    row.gamma = gamma;
    row.step_time_s = o.time_steps ? std::chrono::duration<double>(t1 - t0).count() : 0.0;
    RecordStep(step, &row);
    position = track.Locate(row.vehicle[0], row.vehicle[1], row.vehicle[2]);
    row.track_s_m = position.s_m;
    row.lateral_error_m = position.lateral_m;
    row.track_heading_error_rad = position.heading_error_rad;
    row.track_progress_m = position.progress_m;
    row.steer_rate_radps = (row.steer_rad - previous_steer) / t_sample;
    totals.Add(row);
    previous_steer = row.steer_rad;
    if (recording) predictor->Commit(row.speed_mps, row.steer_rad - step.steer_feedforward_rad);
    if (identify) identifier->Commit(row.speed_mps, row.steer_rad - step.steer_feedforward_rad);
    const StateMatrix<double> a = ErrorModelA(ref.Operating(), s.vehicle);
    const InputMatrix<double> b = ErrorModelB(ref.Operating(), s.vehicle);
    if (AppliedSolverInput(step.status)) {
      row.cost = PredictedCost(s, ahead, a, b, step.entry.W, x_step, sequence(), s.horizon);
      if (rule == DropoutRule::kPlan && gamma == 1) {
        const auto& u_sequence = sequence();
        const Eigen::Index n = std::min<Eigen::Index>(plan.size(), u_sequence.size());
        plan.setZero();
        plan.head(n) = u_sequence.head(n);
        plan_sample = k;
      }
    }
    result.trace.push_back(row);
    if (!plant) {
      const StateVector<double> next = a * xv + b * applied;
      x = {next[0], next[1], next[2]};
    } else {
      // The error is measured on the rear axle against the exact reference at the next sample.
      plant->Advance(row.speed_mps, row.steer_rad);
      const ReferenceSample<double> next = s.Sample(t + t_sample);
      x = ErrorTo(*plant, next);
    }
    // The arc index on an open path: the run ends when the vehicle's foot has reached the end.
    if (arc_index && s.EndTime_s() && t_index >= *s.EndTime_s() - 0.5 * t_sample) break;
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
  if (arc_index && std::isfinite(plant->x_m()) && std::isfinite(plant->y_m())) {
    // The final error against the reference at the vehicle's foot, as every row's.
    const ReferenceSample<double> at = s.Sample(clock.Measure(track.path()->View(), plant->x_m(), plant->y_m()));
    x = ErrorTo(*plant, at);
  }
  result.summary = Summarise(result.trace, x, o, t_sample, s.success_probability);
  AddTrackSummary(s, o, result.trace, totals, track, position, &result.summary);
  if (cut_on_dropout) {
    result.summary["dropout_rule"] = DropoutRuleName(rule);
    result.summary["estimated_steps"] = estimated_steps;  // `predict`: steps on the estimate
    result.summary["plan_steps"] = plan_steps;            // `plan`: steps that played the last plan
  }
  if (identify) {
    result.summary["identified_input_delay_s"] = identifier->delay_s();
    result.summary["identifier_switches"] = identifier->switches();
  }
  return result;
}

// A double schedule read by a float controller: the entry of the double lookup, rounded to float
// (a table file's run uses BasicTableSchedule<float> instead, the firmware's own float lookup).
class RoundedSchedule final : public Schedule<float> {
 public:
  explicit RoundedSchedule(Schedule<double>& inner) : inner_(inner) {}
  ScheduleStatus Lookup(const OperatingPoint<float>& op, ScheduleEntry<float>* entry) override {
    ScheduleEntry<double> wide;
    const ScheduleStatus status = inner_.Lookup({op.heading_rad, op.speed_mps, op.steer_rad}, &wide);
    entry->W = wide.W.cast<float>();
    entry->alpha_u = static_cast<float>(wide.alpha_u);
    entry->K = wide.K.cast<float>();
    entry->max_eig = static_cast<float>(wide.max_eig);
    return status;
  }

 private:
  Schedule<double>& inner_;
};

// Controller<P, Scalar> in the closed loop: its inputs rounded to Scalar, its result widened to
// double (both the identity in double).
template <int P, typename Scalar>
SimulationResult SimulateFixed(const Scenario& s, Schedule<Scalar>& schedule, const SimulationOptions& o,
                               const ControllerConfig<double>& config) {
  Controller<P, Scalar> controller(CastConfig<Scalar>(config), schedule);
  StepResult<P, double> last;
  ActuatorPredictor<double> predictor(s.actuator, s.vehicle);
  std::array<ReferenceSample<Scalar>, P> preview{};  // SimulateWith's, in Scalar
  SimulationResult r = SimulateWith(
      s, o,
      [&](const ReferenceSample<double>& ref, const StateVector<double>& x, bool ok, double previous_steer_rad,
          bool measured, const ReferenceSample<double>* ahead) {
        if (ahead != nullptr)
          for (int i = 0; i < P; ++i) preview[i] = CastSample<Scalar>(ahead[i]);
        last = CastStepResult<double>(controller.Step(CastSample<Scalar>(ref), x.cast<Scalar>().eval(), ok,
                                                      static_cast<Scalar>(previous_steer_rad), measured,
                                                      ahead != nullptr ? preview.data() : nullptr));
        return last;
      },
      [&]() -> const StackedInput<P, double>& { return last.U; }, true, &predictor, config.slip, s.dropout_rule);
  if (config.observer.enabled) {
    const DisturbanceObserver<Scalar>& d = controller.observer();
    r.summary["slip_observer"] = {{"time_constant_s", config.observer.time_constant_s},
                                  {"steer_rad", static_cast<double>(d.steer_rad())},
                                  {"heading_rad", static_cast<double>(d.heading_rad())},
                                  {"updates", d.updates()}};
  }
  r.summary["controller_scalar"] = kControllerScalarNames[static_cast<std::size_t>(o.scalar)];
  return r;
}

// The fixed-size controller of horizon P: in the options' scalar for P = 1, 2 and the first of
// kPreviewHorizons (the float firmware's reference), in double for the other preview horizons
// (Simulate refuses float there before it gets here).
template <int P>
SimulationResult SimulateFixedHorizon(const Scenario& s, Schedule<double>& schedule, const SimulationOptions& o,
                                      const ControllerConfig<double>& config) {
  if constexpr (P <= 2 || P == kPreviewHorizons[0]) {
    if (o.scalar == ControllerScalar::kDouble) return SimulateFixed<P, double>(s, schedule, o, config);
    RoundedSchedule rounded(schedule);
    Schedule<float>& lookup = o.float_schedule != nullptr ? *o.float_schedule : rounded;
    return SimulateFixed<P, float>(s, lookup, o, config);
  } else {
    return SimulateFixed<P, double>(s, schedule, o, config);
  }
}

// Each horizon's Controller<P> (every solver, the limits, double and float) takes minutes to
// compile, so each is instantiated in a translation unit of its own (fixed_horizon_*.cpp), which
// the two cores of a build compile side by side, and nowhere else.
extern template SimulationResult SimulateFixedHorizon<1>(const Scenario&, Schedule<double>&, const SimulationOptions&,
                                                         const ControllerConfig<double>&);
extern template SimulationResult SimulateFixedHorizon<2>(const Scenario&, Schedule<double>&, const SimulationOptions&,
                                                         const ControllerConfig<double>&);
extern template SimulationResult SimulateFixedHorizon<kPreviewHorizons[0]>(const Scenario&, Schedule<double>&,
                                                                           const SimulationOptions&,
                                                                           const ControllerConfig<double>&);
extern template SimulationResult SimulateFixedHorizon<kPreviewHorizons[1]>(const Scenario&, Schedule<double>&,
                                                                           const SimulationOptions&,
                                                                           const ControllerConfig<double>&);
extern template SimulationResult SimulateFixedHorizon<kPreviewHorizons[2]>(const Scenario&, Schedule<double>&,
                                                                           const SimulationOptions&,
                                                                           const ControllerConfig<double>&);

}  // namespace almmpc::closed_loop
