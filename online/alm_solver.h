// almmpc — Algorithm 1 of the paper (ALM iteration on the multiplier λ), faithful mode as
// DESIGN.md §2 reads it.
#pragma once

#include <cmath>
#include <limits>

#include "online/solver_result.h"

namespace almmpc {

/// Parameters of Algorithm 1 (the scenario's `alm` block).
template <typename Scalar>
struct AlmOptions {
  int max_iterations{100};  ///< H of Algorithm 1 (the paper: 100).
  Scalar sigma0{1};         ///< σ₀, initial penalty/step ("iteration step size 1" in Section 4).
  /// ρ, σ_h = ρσ_{h−1}. The paper gives no value; 1 keeps the step constant, so the λ update stays a
  /// plain gradient step on L (dL/dλ = −c(Y)) and does not grow into overshoot.
  Scalar rho{1};
  Scalar eta{Scalar(0.01)};  ///< η, stop when L_{h−1} − L_h < η (the paper: 0.01).
  /// λ₁ = γ̄‖Q_w‖ (1 + lambda_start_offset): strictly above the lower end, where λI − γ̄Q_w is
  /// singular and the result would depend on a pseudo-inverse threshold.
  Scalar lambda_start_offset{Scalar(1e-6)};

  bool IsValid() const {
    return max_iterations >= 1 && std::isfinite(sigma0) && sigma0 > Scalar(0) && std::isfinite(rho) &&
           rho > Scalar(0) && std::isfinite(eta) && eta >= Scalar(0) && std::isfinite(lambda_start_offset) &&
           lambda_start_offset > Scalar(0);
  }
};

/// Algorithm 1, faithful mode. With λ₁ = γ̄‖Q_w‖(1 + lambda_start_offset), σ₁ = σ₀ and c = 0 before
/// the first Y, iteration h = 1, 2, … computes
///   U_h from (36): (Q + [λ_h − σ_h c]f²I + Fᵀω(λ_h)F) U_h = −Fᵀω(λ_h)Φx,
///   L_h from (37): L_h = f²[λ_h − σ_h c]‖U_h‖² + ‖U_h‖²_Q + ‖Φx + FU_h‖²_{ω(λ_h)},
/// stops when L_{h−1} − L_h < η (status kOk) or h = H (kMaxIterations), else
///   Y_h = (λ_h I − γ̄Q_w)⁻¹ γ̄Q_w (Φx + FU_h)   (33, block by block),
///   c = ‖Y_h‖² − f²‖U_h‖²                       (34),
///   λ_{h+1} = λ_h + σ_h c,  σ_{h+1} = ρσ_h.
/// Safeguards (each sets `clamped`): λ is projected back onto [λ₁, ∞) if the step would take it to
/// or below λ_low; if the regulariser [λ − σc]f² makes the (36) matrix indefinite (its Cholesky
/// factorisation fails), the regulariser is set to 0 for that iteration (Q + Fᵀω F ≻ 0 always).
/// The loop is not scale-invariant (η and the λ step are absolute), so it runs on the raw x.
/// `cost` = L_h + (1−γ̄)‖Φx‖²_{Q_w}; `lambda` = λ_h; `iterations` = h.
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveAlm(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                 const AlmOptions<Scalar>& options = {}) {
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x) || !options.IsValid()) return result;
  const Scalar lambda_low = prediction.lambda_low;
  const Scalar offset_floor = lambda_low * options.lambda_start_offset;  // λ₁ − λ_low
  result.lambda = lambda_low + offset_floor;
  if (x.isZero(Scalar(0))) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  const Stack phi_x = prediction.Phi * x;
  const Scalar f2 = prediction.f * prediction.f;
  const Scalar rest = (Scalar(1) - prediction.gamma_bar) * prediction.QwNormSquared(phi_x);
  Scalar offset = offset_floor;  // λ_h − λ_low, kept separately so that λ_h − h is exact near λ_low
  Scalar sigma = options.sigma0;
  Scalar constraint = 0;  // c(Y) of the last Y; 0 before the first
  Scalar previous_cost = std::numeric_limits<Scalar>::infinity();
  for (int h = 1; h <= options.max_iterations; ++h) {
    const Scalar lambda = lambda_low + offset;
    const StackedStateMatrix<P, Scalar> omega = prediction.OmegaAtOffset(offset);
    const Eigen::Matrix<Scalar, Prediction<P, Scalar>::kNx, Prediction<P, Scalar>::kNu> omega_f = omega * prediction.F;
    const System base = prediction.Q + prediction.F.transpose() * omega_f;
    Scalar regularizer = lambda - sigma * constraint;
    Eigen::LLT<System> llt(base + regularizer * f2 * System::Identity());
    if (llt.info() != Eigen::Success || !std::isfinite(regularizer)) {
      regularizer = 0;
      result.clamped = true;
      llt.compute(base);
      if (llt.info() != Eigen::Success) {
        result.status = SolverStatus::kSingular;
        return result;
      }
    }
    const Inputs u = -llt.solve(omega_f.transpose() * phi_x);
    const Stack b = phi_x + prediction.F * u;
    const Scalar cost = f2 * regularizer * u.squaredNorm() + u.dot(prediction.Q * u) + b.dot(omega * b);
    result.U = u;
    result.u = u.template head<kInputDim>();
    result.lambda = lambda;
    result.cost = cost + rest;
    result.iterations = h;
    if (!internal::AllFinite(u) || !std::isfinite(result.cost)) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
    if (previous_cost - cost < options.eta) {
      result.status = SolverStatus::kOk;
      return result;
    }
    if (h == options.max_iterations) break;
    const Stack y = prediction.WorstCaseYAtOffset(offset, b);
    constraint = y.squaredNorm() - f2 * u.squaredNorm();
    Scalar next_offset = offset + sigma * constraint;
    if (!(next_offset >= offset_floor)) {  // also catches NaN
      next_offset = offset_floor;
      result.clamped = true;
    }
    if (!std::isfinite(next_offset)) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
    offset = next_offset;
    sigma *= options.rho;
    previous_cost = cost;
  }
  result.status = SolverStatus::kMaxIterations;
  return result;
}

}  // namespace almmpc
