// almmpc — HorizonController (see horizon_controller.h).
#include "horizon/horizon_controller.h"

namespace almmpc {

namespace {
bool HorizonInRange(int horizon) { return horizon >= 1 && horizon <= HorizonController::kMaxHorizon; }
}  // namespace

HorizonController::HorizonController(const ControllerConfig<double>& config, Schedule<double>& schedule, int horizon,
                                     HorizonPath path)
    : config_(config),
      schedule_(&schedule),
      horizon_(horizon),
      path_(path == HorizonPath::kAuto ? (horizon < kRiccatiFrom ? HorizonPath::kDense : HorizonPath::kRiccati) : path),
      // The slip observer runs only on the fixed-size path (Controller<P>): kInvalidConfig here.
      config_valid_(config.IsValid() && (config.solver == SolverKind::kAlm || config.solver == SolverKind::kNewton) &&
                    !config.observer.enabled),
      status_(!HorizonInRange(horizon) ? HorizonControllerStatus::kHorizonOutOfRange
              : config_valid_          ? HorizonControllerStatus::kOk
                                       : HorizonControllerStatus::kInvalidConfig),
      // An out-of-range horizon allocates nothing (the estimator of p = 1 is a few numbers).
      norm_(HorizonInRange(horizon) ? horizon : 1),
      sequence_(Eigen::VectorXd::Zero(HorizonInRange(horizon) ? kInputDim * horizon : 0)) {
  if (!HorizonInRange(horizon)) return;
  if (path_ == HorizonPath::kDense)
    dense_ = std::make_unique<DenseHorizonAlm<double>>(horizon);
  else if (path_ == HorizonPath::kSparse)
    sparse_ = std::make_unique<SparseHorizonAlm>(horizon);
  else
    riccati_ = std::make_unique<RiccatiHorizonAlm>(horizon);
  if (config.limits.Any()) limits_ = std::make_unique<HorizonLimits>(horizon);
  stage_speeds_ = Eigen::VectorXd::Zero(horizon);
  stage_steers_ = Eigen::VectorXd::Zero(horizon);
  stage_A_.assign(horizon, StateMatrix<double>::Identity());
  stage_B_.assign(horizon, InputMatrix<double>::Zero());
}

HorizonStepResult HorizonController::Step(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                                          bool measurement_ok, double previous_steer_rad,
                                          const ReferenceSample<double>* preview) {
  HorizonStepResult result;
  Solve(ref, measured_error, measurement_ok, previous_steer_rad, preview, &result);
  // The slip feedforward's Δδ is part of the limits' centre (as in Controller::Step).
  SlipFeedforward<double> ff;
  ff.steer_rad = result.steer_feedforward_rad;
  internal::KeepWithinLimits(config_, internal::CommandPoint(ref, ff), previous_steer_rad, &result);
  return result;
}

void HorizonController::Solve(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                              bool measurement_ok, double previous_steer_rad, const ReferenceSample<double>* preview,
                              HorizonStepResult* out) {
  HorizonStepResult& result = *out;
  sequence_.setZero();
  StateVector<double> error = JoinError(measured_error, config_.join_distance_m);
  const SlipFeedforward<double> ff = internal::ApplySlip(config_, ok(), ref, &error);
  result.steer_feedforward_rad = ff.steer_rad;
  result.heading_offset_rad = ff.heading_rad;
  internal::StepFrame<double> frame;
  if (!internal::BeginStep(config_, ok(), *schedule_, ref, error, measurement_ok, &result, &frame)) return;
  if (preview != nullptr) {
    if (!internal::FillPreviewStages(config_, *schedule_, horizon_, ref, preview, ff.steer_rad, &frame, stage_A_,
                                     stage_B_, stage_speeds_, stage_steers_)) {
      result.status = StepStatus::kInvalidReference;
      return;
    }
  } else {  // the operating point held over the horizon, as the prediction holds it
    stage_speeds_.setConstant(frame.op.speed_mps);
    stage_steers_.setConstant(frame.op.steer_rad + ff.steer_rad);
  }
  if (limits_) {
    limits_->BeginStep(config_.limits, stage_speeds_, stage_steers_, config_.vehicle.sample_time_s, previous_steer_rad,
                       preview != nullptr ? config_.prediction_step : 1);
    limits_->ScaleInputs(config_.input_units);  // the kernels solve for U′ = D⁻¹U
  }
  model_ = preview != nullptr
               ? MakeHorizonModel(frame.A, frame.B, frame.weights, norm_, horizon_, stage_A_.data(), stage_B_.data())
               : MakeHorizonModel(frame.A, frame.B, frame.weights, norm_, horizon_);
  result.solver.lambda_lower = std::isfinite(model_.lambda_low) ? model_.lambda_low : 0.0;
  result.solver.f = std::isfinite(model_.f) ? model_.f : 0.0;
  if (model_.valid) {
    HorizonLimits* limits = limits_ && !limits_->Empty() ? limits_.get() : nullptr;
    HorizonSolve<double> solve;
    auto run = [&](auto& kernel) {
      solve = config_.solver == SolverKind::kNewton
                  ? kernel.SolveSecant(model_, error, config_.newton, limits, &warm_ratio_)
                  : kernel.Solve(model_, error, config_.alm, limits);
      return &kernel.U();
    };
    const Eigen::VectorXd& u = *(dense_ ? run(*dense_) : sparse_ ? run(*sparse_) : run(*riccati_));
    // U = 0 (the kernel's U is stale, or another λ's)
    const bool zero = solve.status == SolverStatus::kZeroState || solve.status == SolverStatus::kLambdaAtInfinity;
    // Back from u′ to u = D u′ (ControllerConfig::input_units).
    const InputVector<double> u0 =
        zero ? InputVector<double>::Zero() : InputVector<double>(u.head<kInputDim>().cwiseProduct(config_.input_units));
    if (internal::AcceptSolve(config_, solve.status, solve.iterations, solve.clamped, zero || internal::AllFinite(u),
                              u0, solve.lambda, solve.cost, &result)) {
      if (!zero) sequence_ = u;
      if (limits != nullptr) result.limits_active = limits->ActiveFlags(sequence_);  // rows and U′
      internal::FromInputUnits(config_.input_units, &sequence_);
      return;
    }
  }
  if (internal::FallBack(config_, error, &result)) sequence_.head<kInputDim>() = result.u;
}

}  // namespace almmpc
