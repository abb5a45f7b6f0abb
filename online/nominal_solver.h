// almmpc — the nominal solver: the expectation over γ only, no quantization uncertainty.
#pragma once

#include "online/solver_result.h"

namespace almmpc {

/// Nominal solution (baseline): with Y = 0, E{J} = γ̄‖Φx + FU‖²_{Q_w} + (1−γ̄)‖Φx‖²_{Q_w} + ‖U‖²_Q
/// (29 with Y = 0) is minimised by
///   U = −(Q + γ̄FᵀQ_wF)⁻¹ γ̄FᵀQ_wΦx.
/// `cost` is E{J} at U; `lambda` is 0. With `constraints` (input_limits.h) U minimises the same
/// E{J} over the rows c_iᵀU ≥ b_i (RefineWithConstraints on the same system matrix).
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveNominal(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                     const InputConstraints<P, Scalar>* constraints = nullptr) {
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x)) return result;
  const StackedState<P, Scalar> phi_x = prediction.Phi * x;
  const StackedStateMatrix<P, Scalar> weight = prediction.gamma_bar * prediction.Qw;
  const StackedInputMatrix<P, Scalar> system = prediction.Q + prediction.F.transpose() * weight * prediction.F;
  Eigen::LLT<StackedInputMatrix<P, Scalar>> llt(system);
  if (llt.info() != Eigen::Success) {
    result.status = SolverStatus::kSingular;
    return result;
  }
  result.U = -llt.solve(prediction.F.transpose() * (weight * phi_x));
  if (constraints != nullptr && !constraints->Empty()) {
    const QpResult<kInputDim * P, Scalar> qp = RefineWithConstraints<kInputDim * P, Scalar>(
        *constraints, [&](StackedInput<P, Scalar>& v) { llt.solveInPlace(v); }, &result.U);
    if (!QpSolved(qp.status)) {
      result.U.setZero();
      result.status = SolverStatus::kLimitsFailed;
      return result;
    }
    result.limits_active = constraints->ActiveFlags(result.U);
  }
  result.u = result.U.template head<kInputDim>();
  const StackedState<P, Scalar> b = phi_x + prediction.F * result.U;
  result.cost = prediction.gamma_bar * prediction.QwNormSquared(b) +
                (Scalar(1) - prediction.gamma_bar) * prediction.QwNormSquared(phi_x) +
                result.U.dot(prediction.Q * result.U);
  result.iterations = 1;
  result.status =
      internal::AllFinite(result.U) && std::isfinite(result.cost)
          ? (x.isZero(Scalar(0)) && result.U.isZero(Scalar(0)) ? SolverStatus::kZeroState : SolverStatus::kOk)
          : SolverStatus::kNonFinite;
  return result;
}

}  // namespace almmpc
