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
      path_(path == HorizonPath::kAuto ? (horizon < kSparseFrom ? HorizonPath::kDense : HorizonPath::kSparse) : path),
      // Input limits and the slip observer run only on the fixed-size path (Controller<P>):
      // kInvalidConfig here.
      config_valid_(config.IsValid() && config.solver == SolverKind::kAlm && !config.limits.Any() &&
                    !config.observer.enabled && !config.first_input_uncertainty),
      status_(!HorizonInRange(horizon) ? HorizonControllerStatus::kHorizonOutOfRange
              : config_valid_          ? HorizonControllerStatus::kOk
                                       : HorizonControllerStatus::kInvalidConfig),
      // An out-of-range horizon allocates nothing (the estimator of p = 1 is a few numbers).
      norm_(HorizonInRange(horizon) ? horizon : 1),
      sequence_(Eigen::VectorXd::Zero(HorizonInRange(horizon) ? kInputDim * horizon : 0)) {
  if (!HorizonInRange(horizon)) return;
  if (path_ == HorizonPath::kDense)
    dense_ = std::make_unique<DenseHorizonAlm<double>>(horizon);
  else
    sparse_ = std::make_unique<SparseHorizonAlm>(horizon);
}

HorizonStepResult HorizonController::Step(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                                          bool measurement_ok) {
  HorizonStepResult result;
  sequence_.setZero();
  StateVector<double> error = measured_error;
  const SlipFeedforward<double> ff = internal::ApplySlip(config_, ok(), ref, &error);
  result.steer_feedforward_rad = ff.steer_rad;
  result.heading_offset_rad = ff.heading_rad;
  internal::StepFrame<double> frame;
  if (!internal::BeginStep(config_, ok(), *schedule_, ref, error, measurement_ok, &result, &frame)) return result;
  model_ = MakeHorizonModel(frame.A, frame.B, frame.weights, norm_, horizon_);
  result.solver.lambda_lower = std::isfinite(model_.lambda_low) ? model_.lambda_low : 0.0;
  result.solver.f = std::isfinite(model_.f) ? model_.f : 0.0;
  if (model_.valid) {
    const HorizonSolve<double> solve =
        dense_ ? dense_->Solve(model_, error, config_.alm) : sparse_->Solve(model_, error, config_.alm);
    const Eigen::VectorXd& u = dense_ ? dense_->U() : sparse_->U();
    const bool zero = solve.status == SolverStatus::kZeroState;  // U = 0, the kernel's U is stale
    const InputVector<double> u0 = zero ? InputVector<double>::Zero() : InputVector<double>(u.head<kInputDim>());
    if (internal::AcceptSolve(config_, solve.status, solve.iterations, solve.clamped, zero || internal::AllFinite(u),
                              u0, solve.lambda, solve.cost, &result)) {
      if (!zero) sequence_ = u;
      return result;
    }
  }
  if (internal::FallBack(config_, error, &result)) sequence_.head<kInputDim>() = result.u;
  return result;
}

}  // namespace almmpc
