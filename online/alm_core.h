// almmpc — the iteration of Algorithm 1 written once, for every linear-algebra path: the
// fixed-size condensed path (alm_solver.h), the runtime-horizon dense path (horizon/horizon_dense.h) and
// the sparse KKT path (horizon/sparse_kkt.h). The paths differ only in how they solve (36) for U.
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

/// What the ALM loop reports besides U (which stays in the kernel).
template <typename Scalar>
struct AlmLoopResult {
  SolverStatus status{SolverStatus::kInvalidProblem};
  Scalar lambda{0};
  Scalar cost{0};  ///< L_h (without the (1−γ̄)‖Φx‖²_{Q_w} rest).
  int iterations{0};
  bool clamped{false};
};

/// Costs of the predicted states in the eigen-coordinates of the blocks of γ̄Q_w: with β_j the
/// coordinate of b = Φx + FU along eigenvector j of its block and h_j ≥ 0 its eigenvalue,
///   bᵀω(λ)b = Σ_j λ h_j/(λ − h_j) β_j²   and   ‖Y‖² = Σ_j (h_j/(λ − h_j))² β_j²   (33)–(35),
/// with λ − h_j computed as (λ_low − h_j) + offset (no cancellation near λ_low).
/// `h` and `beta` are any indexable vectors of length `count`.
template <typename Scalar, typename HValues, typename Coordinates>
void StateCosts(const HValues& h, const Coordinates& beta, int count, Scalar lambda_low, Scalar offset,
                Scalar* weighted_cost, Scalar* worst_case_squared) {
  const Scalar lambda = lambda_low + offset;
  Scalar cost = 0, y2 = 0;
  for (int j = 0; j < count; ++j) {
    const Scalar ratio = h[j] / ((lambda_low - h[j]) + offset);
    const Scalar b2 = beta[j] * beta[j];
    cost += lambda * ratio * b2;
    y2 += ratio * ratio * b2;
  }
  *weighted_cost = cost;
  *worst_case_squared = y2;
}

/// Algorithm 1, faithful mode. With λ₁ = γ̄‖Q_w‖(1 + lambda_start_offset), σ₁ = σ₀ and c = 0 before
/// the first Y, iteration h = 1, 2, … computes
///   U_h from (36): (Q + [λ_h − σ_h c]f²I + Fᵀω(λ_h)F) U_h = −Fᵀω(λ_h)Φx,
///   L_h from (37): L_h = f²[λ_h − σ_h c]‖U_h‖² + ‖U_h‖²_Q + ‖Φx + FU_h‖²_{ω(λ_h)},
/// stops when L_{h−1} − L_h < η (status kOk) or h = H (kMaxIterations), else
///   Y_h = (λ_h I − γ̄Q_w)⁻¹ γ̄Q_w (Φx + FU_h)   (33, block by block),
///   c = ‖Y_h‖² − f²‖U_h‖²                       (34),
///   λ_{h+1} = λ_h + σ_h c,  σ_{h+1} = ρσ_h.
/// Safeguards (each sets `clamped`): λ is projected back onto [λ₁, ∞) if the step would take it to
/// or below λ_low; if the regulariser [λ − σc]f² makes the (36) matrix indefinite (the kernel's
/// factorisation fails), the regulariser is set to 0 for that iteration (Q + Fᵀω F ≻ 0 always).
///
/// The kernel solves (36) and owns U and the coordinates β of b = Φx + FU:
///   bool Factor(Scalar offset, Scalar diagonal)   // factor Q + diagonal·I + Fᵀω(λ_low+offset)F; false if not ≻ 0
///   bool Solve()                                   // U = −(…)⁻¹Fᵀω Φx (or the QP of the limits) and β of Φx + FU; false if the QP failed
///   Scalar InputSquaredNorm() const, Scalar InputWeightCost() const   // ‖U‖², UᵀQU
///   Scalar StateCost(Scalar offset, Scalar* worst_case_squared) const  // bᵀωb and ‖Y‖² (StateCosts)
///   bool Finite() const                            // U finite
template <typename Scalar, typename Kernel>
AlmLoopResult<Scalar> RunAlmLoop(Kernel& kernel, Scalar lambda_low, Scalar f, const AlmOptions<Scalar>& options) {
  AlmLoopResult<Scalar> result;
  const Scalar offset_floor = lambda_low * options.lambda_start_offset;  // λ₁ − λ_low
  const Scalar f2 = f * f;
  Scalar offset = offset_floor;  // λ_h − λ_low, kept separately so that λ_h − h is exact near λ_low
  Scalar sigma = options.sigma0;
  Scalar constraint = 0;  // c(Y) of the last Y; 0 before the first
  Scalar previous_cost = std::numeric_limits<Scalar>::infinity();
  result.lambda = lambda_low + offset;
  for (int h = 1; h <= options.max_iterations; ++h) {
    const Scalar lambda = lambda_low + offset;
    Scalar regularizer = lambda - sigma * constraint;
    if (!std::isfinite(regularizer) || !kernel.Factor(offset, regularizer * f2)) {
      regularizer = 0;
      result.clamped = true;
      if (!kernel.Factor(offset, Scalar(0))) {
        result.status = SolverStatus::kSingular;
        return result;
      }
    }
    if (!kernel.Solve()) {
      result.status = SolverStatus::kLimitsFailed;
      return result;
    }
    const Scalar u2 = kernel.InputSquaredNorm();
    Scalar y2 = 0;
    const Scalar cost = f2 * regularizer * u2 + kernel.InputWeightCost() + kernel.StateCost(offset, &y2);
    result.lambda = lambda;
    result.cost = cost;
    result.iterations = h;
    if (!kernel.Finite() || !std::isfinite(cost)) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
    if (previous_cost - cost < options.eta) {
      result.status = SolverStatus::kOk;
      return result;
    }
    if (h == options.max_iterations) break;
    constraint = y2 - f2 * u2;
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
