// almmpc — the online controller: one call per sample reads the schedule, builds the prediction
// (18), solves the min-max problem (27) and quantizes the input (15).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "online/enum_names.h"
#include "online/input_limits.h"
#include "online/minmax.h"
#include "online/model.h"
#include "online/observer.h"
#include "online/prediction.h"
#include "online/quantizer.h"
#include "online/reference.h"
#include "online/schedule.h"
#include "online/slip.h"

namespace almmpc {

/// The valid design γ̄ = P(γ(k) = 1): the open interval (0, 1), the one rule of the scenario's
/// dropout.success_probability and of ControllerConfig: LMI (19) holds γ̃ = 1/(γ̄(1 − γ̄)), which
/// no table can be solved for at γ̄ = 1, and γ̄ = 0 never measures.
template <typename Scalar>
constexpr bool GammaBarInRange(Scalar gamma_bar) {
  return gamma_bar > Scalar(0) && gamma_bar < Scalar(1);
}

/// The longest prediction step, in samples T, that a configuration accepts (ControllerConfig::prediction_step).
inline constexpr int kMaxPredictionStep = 100;

/// Configuration of the controller; plain data with the paper's Example 1 as defaults.
template <typename Scalar>
struct ControllerConfig {
  VehicleParams<Scalar> vehicle{};                               ///< l, T.
  StateVector<Scalar> q1_diag{Scalar(2), Scalar(2), Scalar(2)};  ///< diagonal of Q1 (10).
  InputVector<Scalar> q2_diag{Scalar(0.05), Scalar(0.05)};       ///< diagonal of Q2 (10).
  Scalar gamma_bar{Scalar(0.9)};                                 ///< γ̄ = E{γ(k)}.
  Scalar quantizer_error_bound{1};                               ///< Δ_u (units of u).
  Scalar quantizer_range{10};                                    ///< M_u (units of u).
  /// D of u = D u′ (quantizer.input_units): the quantiser (15) acts on u′, and the solvers see
  /// B D and D Q2 D; the table's K is K′ (in u′). [1, 1], the paper, changes nothing (x · 1 = x).
  InputVector<Scalar> input_units{Scalar(1), Scalar(1)};
  /// The step caps the measured position error at this length, direction and heading error kept
  /// (JoinError, online/model.h; the scenario's `join_distance_m`); 0 (the default): no cap.
  Scalar join_distance_m{0};
  SolverKind solver{SolverKind::kAlm};
  /// The min-max guards against the quantisation of the transmitted first input only
  /// (PredictionWeights::first_input_only; the scenario's quantizer.uncertainty "first"); false by
  /// default, the paper's (26).
  bool first_input_uncertainty{false};
  /// With preview, the prediction's step after the first stage as a multiple m of T (the
  /// scenario's `prediction_step`): stage 0 lasts T (its input is the one applied), stages 1…P−1
  /// last mT, so P stages see T + (P−1)mT ahead, and Step's preview samples are those at
  /// k+1, k+1+m, …, k+1+(P−1)m (internal::FillPreviewStages). 1 (the default): every stage lasts T.
  /// The held operating point (no preview) ignores it.
  int prediction_step{1};
  AlmOptions<Scalar> alm{};
  ExactOptions<Scalar> exact{};    ///< λ search of the exact and structured solvers (and newton's fallback).
  NewtonOptions<Scalar> newton{};  ///< the newton solver's bounds.
  /// Actuator limits on v_e, δ_e and δ̇_e, enforced inside every solver (input_limits.h); none by
  /// default (the paper's problem).
  InputLimits<Scalar> limits{};
  /// The steady-state slip feedforward (online/slip.h); disabled by default (the paper's model).
  SlipModel<Scalar> slip{};
  /// The offset-free slip observer (online/observer.h); disabled by default (the paper's model).
  /// Controller<P> only: HorizonController refuses a configuration that enables it.
  ObserverSettings<Scalar> observer{};

  bool IsValid() const {
    using std::isfinite;
    bool ok = isfinite(vehicle.wheelbase_m) && vehicle.wheelbase_m > Scalar(0) && isfinite(vehicle.sample_time_s) &&
              vehicle.sample_time_s > Scalar(0) && GammaBarInRange(gamma_bar) && isfinite(quantizer_error_bound) &&
              quantizer_error_bound >= Scalar(0) && isfinite(quantizer_range) && quantizer_range > Scalar(0) &&
              join_distance_m >= Scalar(0) && prediction_step >= 1 && prediction_step <= kMaxPredictionStep &&
              alm.IsValid() && exact.IsValid() && newton.IsValid() && limits.IsValid() && slip.IsValid() &&
              observer.IsValid();
    for (int i = 0; i < 3; ++i) ok = ok && isfinite(q1_diag(i)) && q1_diag(i) >= Scalar(0);
    for (int i = 0; i < 2; ++i) ok = ok && isfinite(q2_diag(i)) && q2_diag(i) > Scalar(0);
    for (int i = 0; i < 2; ++i)  // the scenario's range of quantizer.input_units
      ok = ok && isfinite(input_units(i)) && input_units(i) >= Scalar(1e-6) && input_units(i) <= Scalar(1e6);
    const bool known_solver = solver == SolverKind::kAlm || solver == SolverKind::kExact ||
                              solver == SolverKind::kStructured || solver == SolverKind::kNominal ||
                              solver == SolverKind::kNewton;
    return ok && known_solver;
  }
};

/// The longest horizon p any controller accepts (HorizonController; a scenario's `horizon`):
/// beyond it the matrices of (18) are absurdly large for a vehicle loop.
inline constexpr int kMaxHorizon = 4096;

enum class StepStatus : std::uint8_t {
  kOk = 0,                   ///< the configured solver's input is applied.
  kMeasurementDropout = 1,   ///< measurement_ok false (γ = 0): zero correction u = 0.
  kInvalidConfig = 2,        ///< the configuration failed IsValid(): zero correction.
  kNonFiniteError = 3,       ///< NaN/Inf in the measured error: zero correction (K x is not finite).
  kInvalidReference = 4,     ///< non-finite operating point: zero correction.
  kScheduleUnavailable = 5,  ///< schedule kUnavailable or an unusable entry: zero correction.
  /// alm stopped on h = H, not on η (SolverStatus::kMaxIterations): its last iterate's input is
  /// applied, as for kOk, but Algorithm 1 did not meet its stopping rule.
  kIterationLimit = 6,
  kSolverFallback = 7,  ///< the solve failed or its result was not finite: see `fallback`.
};

/// The name of a step status, as the trace, the summary and `almmpc step` print it.
inline constexpr std::array<const char*, 8> kStepStatusNames{"ok",
                                                             "dropout",
                                                             "invalid-config",
                                                             "non-finite-error",
                                                             "invalid-reference",
                                                             "schedule-unavailable",
                                                             "iteration-limit",
                                                             "solver-fallback"};
static_assert(NamesEveryValue(kStepStatusNames, StepStatus::kSolverFallback));
inline const char* StepStatusName(StepStatus status) { return EnumName(status, kStepStatusNames); }

/// True when the step applied the solver's input (kOk, or kIterationLimit: the input of the
/// last iterate).
inline bool AppliedSolverInput(StepStatus status) {
  return status == StepStatus::kOk || status == StepStatus::kIterationLimit;
}

/// What a step applied instead of the solver's input.
enum class FallbackInput : std::uint8_t {
  kNone = 0,            ///< the solver's input.
  kCertifiedGain = 1,   ///< u = K x, K the schedule's certified gain of Theorem 1.
  kZeroCorrection = 2,  ///< u = 0: the vehicle runs on the reference input u_d.
};

/// The name of a fallback, as `almmpc step` prints it.
inline constexpr std::array<const char*, 3> kFallbackInputNames{"none", "certified-gain", "zero-correction"};
static_assert(NamesEveryValue(kFallbackInputNames, FallbackInput::kZeroCorrection));
inline const char* FallbackInputName(FallbackInput fallback) { return EnumName(fallback, kFallbackInputNames); }

/// Solver statistics of one step.
template <typename Scalar>
struct SolverStats {
  SolverStatus status{SolverStatus::kInvalidProblem};
  Scalar lambda{0};        ///< λ of the solver (see SolverResult::lambda).
  Scalar lambda_lower{0};  ///< γ̄‖Q_w‖.
  Scalar f{0};             ///< Δ_u‖F‖₂/(√α_u M_u), (26).
  Scalar cost{0};          ///< see SolverResult::cost; 0 when the solve was not used.
  int iterations{0};
  bool clamped{false};
};

/// What every step reports, whatever its horizon (Controller::Step, HorizonController::Step).
/// Every number the step computes is finite; `entry` is the schedule's entry as its Lookup
/// returned it (the step checks it before use, internal::BeginStep).
template <typename Scalar>
struct StepOutcome {
  InputVector<Scalar> u = InputVector<Scalar>::Zero();            ///< correction u = u_e − u_d (m/s, rad).
  InputVector<Scalar> u_quantized = InputVector<Scalar>::Zero();  ///< q_u(u) (15), what is transmitted.
  Scalar mu{0};                                                   ///< μ of (15).
  bool saturated{false};                                          ///< the quantizer saturated.
  StepStatus status{StepStatus::kInvalidConfig};
  FallbackInput fallback{FallbackInput::kZeroCorrection};
  SolverStats<Scalar> solver{};
  ScheduleStatus schedule_status{ScheduleStatus::kUnavailable};
  ScheduleEntry<Scalar> entry{};  ///< the schedule entry used (W, α_u, K).
  /// LimitFlag bits: the limits the solver's U meets with equality, and those of the first-input
  /// box that moved the transmitted input (quantised, fallback or dropout input; see `projected`).
  std::uint8_t limits_active{0};
  /// The transmitted input was moved into the box of the first input (FirstInputBox): the
  /// quantiser's output (quantising within the box), or a fallback or dropout input u = K x, u = 0
  /// that broke a limit.
  bool projected{false};
  /// Δδ of the slip feedforward (online/slip.h) at this sample, 0 without config.slip: the vehicle
  /// applies δ_d + Δδ + u on every step, a dropout's included (it is part of the reference input
  /// u_d), and u and the limits are taken about δ_d + Δδ.
  Scalar steer_feedforward_rad{0};
  /// The heading offset the measured error was taken against: α_r of the slip feedforward plus the
  /// observer's d̂_φ (0 without either). A predictor carries the heading less this offset.
  Scalar heading_offset_rad{0};
  /// The observer's estimate used at this step (online/observer.h), 0 without config.observer:
  /// d̂_δ (already in steer_feedforward_rad, with a minus sign) and d̂_φ (in heading_offset_rad).
  Scalar observer_steer_rad{0};
  Scalar observer_heading_rad{0};
};

/// The outcome of Controller::Step: StepOutcome and the fixed-size sequence U.
template <int P, typename Scalar>
struct StepResult : StepOutcome<Scalar> {
  StackedInput<P, Scalar> U = StackedInput<P, Scalar>::Zero();  ///< solver's sequence (2P); on a fallback [u; 0].
};

namespace internal {

/// What a step computes before it solves: the operating point, A_k, B_k and the weights of (27).
template <typename Scalar>
struct StepFrame {
  OperatingPoint<Scalar> op{};
  StateMatrix<Scalar> A = StateMatrix<Scalar>::Identity();
  InputMatrix<Scalar> B = InputMatrix<Scalar>::Zero();
  PredictionWeights<Scalar> weights{};
};

/// U = D U′ on every stage of a stacked input (ControllerConfig::input_units): the solvers' U′
/// back in physical units.
template <typename Scalar, typename Stacked>
void FromInputUnits(const InputVector<Scalar>& units, Stacked* u) {
  for (Eigen::Index i = 0; i + kInputDim <= u->size(); i += kInputDim)
    u->template segment<kInputDim>(i).array() *= units.array();
}

/// Every coordinate of the operating point finite: the step's reference, and each preview sample.
template <typename Scalar>
bool FiniteOperatingPoint(const OperatingPoint<Scalar>& op) {
  return std::isfinite(op.heading_rad) && std::isfinite(op.speed_mps) && std::isfinite(op.steer_rad);
}

/// A schedule entry the step can use: the lookup gave one, 0 < α_u < 1 and W finite.
template <typename Scalar>
bool UsableEntry(ScheduleStatus status, const ScheduleEntry<Scalar>& entry) {
  return status != ScheduleStatus::kUnavailable && std::isfinite(entry.alpha_u) && entry.alpha_u > Scalar(0) &&
         entry.alpha_u < Scalar(1) && AllFinite(entry.W);
}

/// The checks and the schedule lookup that open every step (Controller and HorizonController).
/// Returns false, with result->status set and the zero correction in place, if no solve runs.
template <typename Scalar, typename Result>
bool BeginStep(const ControllerConfig<Scalar>& config, bool config_valid, Schedule<Scalar>& schedule,
               const ReferenceSample<Scalar>& ref, const StateVector<Scalar>& measured_error, bool measurement_ok,
               Result* result, StepFrame<Scalar>* frame) {
  if (!config_valid) {
    result->status = StepStatus::kInvalidConfig;
    return false;
  }
  if (!measurement_ok) {
    result->status = StepStatus::kMeasurementDropout;
    return false;
  }
  if (!AllFinite(measured_error)) {
    result->status = StepStatus::kNonFiniteError;
    return false;
  }
  frame->op = ref.Operating();
  const OperatingPoint<Scalar>& op = frame->op;
  if (!FiniteOperatingPoint(op)) {
    result->status = StepStatus::kInvalidReference;
    return false;
  }
  result->schedule_status = schedule.Lookup(op, &result->entry);
  const ScheduleEntry<Scalar>& entry = result->entry;
  if (!UsableEntry(result->schedule_status, entry)) {
    result->status = StepStatus::kScheduleUnavailable;
    return false;
  }
  frame->A = ErrorModelA(op, config.vehicle);
  frame->B = ErrorModelB(op, config.vehicle) * config.input_units.asDiagonal();  // B D
  PredictionWeights<Scalar>& weights = frame->weights;
  weights.Q1 = config.q1_diag.asDiagonal();
  weights.Q2 = config.q2_diag.cwiseProduct(config.input_units).cwiseProduct(config.input_units).asDiagonal();
  weights.W = entry.W;
  weights.gamma_bar = config.gamma_bar;
  weights.error_bound = config.quantizer_error_bound;
  weights.range = config.quantizer_range;
  weights.alpha_u = entry.alpha_u;
  weights.first_input_only = config.first_input_uncertainty;
  return true;
}

/// u_quantized = q_u(u) (15) with the entry's α_u.
template <typename Scalar, typename Result>
void QuantizeStep(const ControllerConfig<Scalar>& config, Result* result) {
  const InputVector<Scalar> u_units = result->u.cwiseQuotient(config.input_units);  // u′ = D⁻¹u
  const VectorQuantization<Scalar, 2> q =
      QuantizeInput(u_units, result->entry.alpha_u, config.quantizer_error_bound, config.quantizer_range);
  result->u_quantized = q.quantized.cwiseProduct(config.input_units);
  result->mu = q.mu;
  result->saturated = q.saturated;
}

/// Quantising within the box: the transmitted u_quantized is moved into the box of the first input
/// (FirstInputBox at the operating point and the previous steering), component by component. When
/// the solver's u lies in the box (it does, the limits are rows of its QP), the projection can only
/// bring u_quantized closer to u (the box is convex and contains u), so the bound (16) on the
/// quantisation error still holds. Also applied to the dropout and fallback inputs, which no solver
/// chose. Does nothing without limits or at a non-finite operating point.
template <typename Scalar, typename Result>
void KeepWithinLimits(const ControllerConfig<Scalar>& config, const OperatingPoint<Scalar>& op,
                      Scalar previous_steer_rad, Result* result) {
  if (!config.limits.Any() || !std::isfinite(op.speed_mps) || !std::isfinite(op.steer_rad)) return;
  InputVector<Scalar> lo, hi;
  FirstInputBox(config.limits, op.speed_mps, op.steer_rad, config.vehicle.sample_time_s, previous_steer_rad, &lo, &hi);
  for (int i = 0; i < kInputDim; ++i) {
    const Scalar v = result->u_quantized(i);
    const Scalar clamped = v < lo(i) ? lo(i) : (v > hi(i) ? hi(i) : v);
    if (clamped != v) {
      result->projected = true;
      result->limits_active |= (i == 0) ? kLimitSpeed : kLimitSteer;
    }
    result->u_quantized(i) = clamped;
  }
}

/// Records a solve in result->solver and, if its status is usable and u, λ and the cost are finite,
/// applies u (quantized; status kOk, or kIterationLimit when alm stopped on h = H) and returns
/// true; else leaves the zero correction in place.
template <typename Scalar, typename Result>
bool AcceptSolve(const ControllerConfig<Scalar>& config, SolverStatus status, int iterations, bool clamped,
                 bool sequence_finite, const InputVector<Scalar>& u, Scalar lambda, Scalar cost, Result* result) {
  result->solver.status = status;
  result->solver.iterations = iterations;
  result->solver.clamped = clamped;
  if (!IsUsable(status) || !sequence_finite || !AllFinite(u) || !std::isfinite(cost) || !std::isfinite(lambda))
    return false;
  result->u = u;
  result->solver.lambda = lambda;
  result->solver.cost = cost;
  result->status = status == SolverStatus::kMaxIterations ? StepStatus::kIterationLimit : StepStatus::kOk;
  result->fallback = FallbackInput::kNone;
  QuantizeStep(config, result);
  return true;
}

/// The fallback of a failed solve: status kSolverFallback and u = K x if it is finite, else u = 0;
/// quantized. Returns true if K x was applied.
template <typename Scalar, typename Result>
bool FallBack(const ControllerConfig<Scalar>& config, const StateVector<Scalar>& measured_error, Result* result) {
  result->status = StepStatus::kSolverFallback;
  const InputVector<Scalar> ku = (result->entry.K * measured_error).cwiseProduct(config.input_units);  // D K′ x
  const bool applied = AllFinite(result->entry.K) && AllFinite(ku);
  if (applied) {
    result->u = ku;
    result->fallback = FallbackInput::kCertifiedGain;
  }
  QuantizeStep(config, result);
  return applied;
}

/// The slip feedforward at `ref` (online/slip.h; zero for an invalid configuration), with the
/// measured error turned into the model's: x₃ against the rear axle's course φ_d + α_r.
template <typename Scalar>
SlipFeedforward<Scalar> ApplySlip(const ControllerConfig<Scalar>& config, bool config_valid,
                                  const ReferenceSample<Scalar>& ref, StateVector<Scalar>* error) {
  if (!config_valid) return {};
  const SlipFeedforward<Scalar> ff = SlipFeedforwardAt(config.slip, ref, config.vehicle.wheelbase_m);
  (*error)(2) -= ff.heading_rad;
  return ff;
}

/// The operating point with the reference input the vehicle applies, δ_d + Δδ: the centre of the
/// limits' box.
template <typename Scalar>
OperatingPoint<Scalar> CommandPoint(const ReferenceSample<Scalar>& ref, const SlipFeedforward<Scalar>& ff) {
  OperatingPoint<Scalar> op = ref.Operating();
  op.steer_rad += ff.steer_rad;
  return op;
}

/// The stages of a prediction along the path (Controller and HorizonController): stage 0 is the
/// frame's (the step's reference, checked and modelled by BeginStep), stages 1…p−1 the preview's
/// samples k+1, k+1+m, …, k+1+(p−2)m (m = config.prediction_step), each modelled over mT (A and B
/// of (4) with the sample time mT) and each with its limit centre (v_d,i and δ_d,i plus the slip
/// feedforward at that sample, and the part of `steer_feedforward` that is not the reference's own
/// slip feedforward, the observer's d̂_δ, held), and W at the last preview sample k+1+(p−1)m where
/// the schedule has an entry there. α_u
/// stays the current entry's: it is the one the transmitted input is quantised with, so g of (16)
/// bounds that input's error. `a`, `b`, `speeds` and `steers` take p entries by operator[]. False
/// on a non-finite preview sample.
template <typename Scalar, typename StagesA, typename StagesB, typename Speeds, typename Steers>
bool FillPreviewStages(const ControllerConfig<Scalar>& config, Schedule<Scalar>& schedule, int p,
                       const ReferenceSample<Scalar>& ref, const ReferenceSample<Scalar>* preview,
                       Scalar steer_feedforward, StepFrame<Scalar>* frame, StagesA& a, StagesB& b, Speeds& speeds,
                       Steers& steers) {
  for (int i = 0; i < p; ++i)
    if (!FiniteOperatingPoint(preview[i].Operating())) return false;
  const Scalar l = config.vehicle.wheelbase_m;
  const Scalar held = steer_feedforward - SlipFeedforwardAt(config.slip, ref, l).steer_rad;
  VehicleParams<Scalar> stage_vehicle = config.vehicle;  // the later stages' duration mT
  stage_vehicle.sample_time_s *= static_cast<Scalar>(config.prediction_step);
  a[0] = frame->A;
  b[0] = frame->B;
  speeds[0] = frame->op.speed_mps;
  steers[0] = frame->op.steer_rad + steer_feedforward;
  for (int i = 1; i < p; ++i) {
    const ReferenceSample<Scalar>& sample = preview[i - 1];
    const OperatingPoint<Scalar> op = sample.Operating();
    a[i] = ErrorModelA(op, stage_vehicle);
    b[i] = ErrorModelB(op, stage_vehicle) * config.input_units.asDiagonal();  // B D
    speeds[i] = op.speed_mps;
    steers[i] = op.steer_rad + SlipFeedforwardAt(config.slip, sample, l).steer_rad + held;
  }
  ScheduleEntry<Scalar> end;
  if (UsableEntry(schedule.Lookup(preview[p - 1].Operating(), &end), end)) frame->weights.W = end.W;
  return true;
}

}  // namespace internal

/// The online controller of the paper with horizon P (Section 3, Algorithm 1 or an exact solver).
/// Construction copies the configuration; Step never throws, never allocates, never returns NaN.
/// For a horizon chosen at run time (and the sparse path of long horizons) see HorizonController.
template <int P, typename Scalar>
class Controller {
 public:
  Controller(const ControllerConfig<Scalar>& config, Schedule<Scalar>& schedule)
      : config_(config), schedule_(&schedule), config_valid_(config.IsValid()) {
    options_.alm = config.alm;
    options_.exact = config.exact;
    options_.newton = config.newton;
  }

  const ControllerConfig<Scalar>& config() const { return config_; }
  bool config_valid() const { return config_valid_; }

  /// One control step at the reference sample `ref` with the measured error x = e − d.
  ///  - measurement_ok false: γ(k) = 0 in (4), the input channel is cut and there is no valid x;
  ///    the step returns the zero correction u = 0 (vehicle on u_d), status kMeasurementDropout.
  ///  - otherwise looks up W, α_u, K at ref.Operating(), builds A_k, B_k (4) and Φ, F (18), solves
  ///    with the configured solver and quantizes: u_quantized = q_u(u) (15).
  ///  - a non-finite x, an unusable schedule entry or a failed/non-finite solve give a status and
  ///    a safe input: K x if it is finite and the entry is usable, else u = 0.
  ///  - with config.limits, every solver minimises over the limits (input_limits.h): |δ_e| ≤ δ_max,
  ///    v_min ≤ v_e ≤ v_max over the horizon and |δ_e(k) − δ_e(k−1)| ≤ rT, the first with
  ///    `previous_steer_rad`, the steering applied at the previous sample (NaN: unknown, no rate
  ///    row on the first input). The transmitted u_quantized is kept in the first input's box
  ///    (KeepWithinLimits), so v_d + u_quantized meets every limit at this sample.
  ///  - with config.observer, a measured step also corrects the slip observer's estimate from the
  ///    last measured step (online/observer.h) and steps on it; `measured` false (the error is an
  ///    estimate, e.g. a dropout rule's prediction), a dropout, or a step whose plan meets a steering
  ///    limit holds the estimate and is not compared with the next.
  ///  - with `preview` (P samples of the reference at k+1, …, k+P; null: none), the prediction runs
  ///    along the path (MakePrediction of StageModels): stage i's A_i, B_i and limit rows at the
  ///    reference's sample k+i, W at the sample k+P (the current entry's W where the schedule has
  ///    none there); α_u, K and the quantiser stay the current entry's (internal::FillPreviewStages).
  ///    With config.prediction_step m > 1 the samples are k+1, k+1+m, …, k+1+(P−1)m and stages
  ///    1…P−1 last mT. A non-finite preview sample is kInvalidReference.
  StepResult<P, Scalar> Step(const ReferenceSample<Scalar>& ref, const StateVector<Scalar>& measured_error,
                             bool measurement_ok, Scalar previous_steer_rad = std::numeric_limits<Scalar>::quiet_NaN(),
                             bool measured = true, const ReferenceSample<Scalar>* preview = nullptr) {
    StepResult<P, Scalar> result;
    StateVector<Scalar> error = JoinError(measured_error, config_.join_distance_m);
    SlipFeedforward<Scalar> ff = internal::ApplySlip(config_, config_valid_, ref, &error);
    const bool observing = config_valid_ && config_.observer.enabled;
    const bool innovation = observing && measurement_ok && measured && internal::AllFinite(error);
    if (observing) observer_.At(config_.observer, ref.speed_mps * ref.speed_mps * ref.curvature_per_m);
    if (innovation) {
      StateVector<Scalar> model_error = error;  // ẑ(k+1) with the estimate the last step used
      model_error(2) -= observer_.heading_rad();
      observer_.Correct(config_.observer, config_.vehicle, model_error, previous_steer_rad);
    }
    if (observing) {
      error(2) -= observer_.heading_rad();
      ff.heading_rad += observer_.heading_rad();
      ff.steer_rad -= observer_.steer_rad();
      result.observer_steer_rad = observer_.steer_rad();
      result.observer_heading_rad = observer_.heading_rad();
    }
    result.steer_feedforward_rad = ff.steer_rad;
    result.heading_offset_rad = ff.heading_rad;
    SolveStep(ref, error, measurement_ok, previous_steer_rad, ff.steer_rad, preview, &result);
    internal::KeepWithinLimits(config_, internal::CommandPoint(ref, ff), previous_steer_rad, &result);
    // A step whose plan meets a steering limit is a saturated manoeuvre (a join, a rate-limited
    // swing): a physical car's transient there is not a constant disturbance, so it is not compared.
    const bool steering_free = (result.limits_active & (kLimitSteer | kLimitSteerRate)) == 0;
    if (innovation && AppliedSolverInput(result.status) && steering_free) {
      observer_.Remember(error, result.u_quantized, ref.Operating(), ref.steer_rad + ff.steer_rad);
    } else if (observing) {
      observer_.Forget();
    }
    return result;
  }

  /// The slip observer's state (online/observer.h); d̂ = 0 without config.observer.
  const DisturbanceObserver<Scalar>& observer() const { return observer_; }
  /// Starts the observer again from d̂ = 0 (a new run, a relocalised vehicle).
  void ResetObserver() { observer_.Reset(); }

 private:
  // `measured_error` is the model's (x₃ against the course with config.slip); `steer_feedforward`
  // the Δδ the limits are taken about.
  void SolveStep(const ReferenceSample<Scalar>& ref, const StateVector<Scalar>& measured_error, bool measurement_ok,
                 Scalar previous_steer_rad, Scalar steer_feedforward, const ReferenceSample<Scalar>* preview,
                 StepResult<P, Scalar>* out) {
    StepResult<P, Scalar>& result = *out;
    internal::StepFrame<Scalar> frame;
    if (!internal::BeginStep(config_, config_valid_, *schedule_, ref, measured_error, measurement_ok, &result, &frame))
      return;
    std::array<Scalar, P> speeds{}, steers{};
    speeds.fill(frame.op.speed_mps);
    steers.fill(frame.op.steer_rad + steer_feedforward);
    StageModels<P, Scalar> stages;
    if (preview != nullptr && !internal::FillPreviewStages(config_, *schedule_, P, ref, preview, steer_feedforward,
                                                           &frame, stages.A, stages.B, speeds, steers)) {
      result.status = StepStatus::kInvalidReference;
      return;
    }
    const Prediction<P, Scalar> prediction = preview != nullptr
                                                 ? MakePrediction<P, Scalar>(stages, frame.weights)
                                                 : MakePrediction<P, Scalar>(frame.A, frame.B, frame.weights);
    result.solver.lambda_lower = std::isfinite(prediction.lambda_low) ? prediction.lambda_low : Scalar(0);
    result.solver.f = std::isfinite(prediction.f) ? prediction.f : Scalar(0);
    if (prediction.valid) {
      InputConstraints<P, Scalar> rows;
      if (config_.limits.Any())
        rows = MakeInputConstraints<P, Scalar>(config_.limits, speeds, steers, config_.vehicle.sample_time_s,
                                               previous_steer_rad, preview != nullptr ? config_.prediction_step : 1);
      rows.ScaleInputs(config_.input_units);
      SolverResult<P, Scalar> solve =
          SolveMinMax(config_.solver, prediction, measured_error, options_, rows.Empty() ? nullptr : &rows, &warm_);
      // Back from u′ to u = D u′.
      solve.u = solve.u.cwiseProduct(config_.input_units);
      internal::FromInputUnits(config_.input_units, &solve.U);
      if (internal::AcceptSolve(config_, solve.status, solve.iterations, solve.clamped, internal::AllFinite(solve.U),
                                solve.u, solve.lambda, solve.cost, &result)) {
        result.U = solve.U;
        result.limits_active = solve.limits_active;
        return;
      }
    }
    if (internal::FallBack(config_, measured_error, &result)) result.U.template head<kInputDim>() = result.u;
  }

  ControllerConfig<Scalar> config_;
  Schedule<Scalar>* schedule_;
  MinMaxOptions<Scalar> options_{};
  NewtonWarmStart<Scalar> warm_{};  ///< newton: the last step's λ*
  DisturbanceObserver<Scalar> observer_{};
  bool config_valid_;
};

}  // namespace almmpc
