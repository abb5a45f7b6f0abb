// almmpc — the iteration of Algorithm 1 written once, for every linear-algebra path: the
// fixed-size condensed path (alm_solver.h), the runtime-horizon dense path (horizon/horizon_dense.h) and
// the sparse KKT path (horizon/sparse_kkt.h). The paths differ only in how they solve (36) for U.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "online/enum_names.h"
#include "online/solver_result.h"

namespace almmpc {

/// How Algorithm 1 guards its multiplier (the scenario's `alm.safeguard`).
enum class AlmSafeguard : std::uint8_t {
  kNone = 0,     ///< the paper's Algorithm 1 (faithful mode), bit for bit.
  kBracket = 1,  ///< λ kept in the bracket of the slope's sign; an update that raises L is backtracked.
};
inline constexpr std::array<const char*, 2> kAlmSafeguardNames{"none", "bracket"};
static_assert(NamesEveryValue(kAlmSafeguardNames, AlmSafeguard::kBracket));
inline const char* AlmSafeguardName(AlmSafeguard s) { return EnumName(s, kAlmSafeguardNames, "unknown"); }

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
  AlmSafeguard safeguard{AlmSafeguard::kNone};

  bool IsValid() const {
    return (safeguard == AlmSafeguard::kNone || safeguard == AlmSafeguard::kBracket) && max_iterations >= 1 &&
           std::isfinite(sigma0) && sigma0 > Scalar(0) && std::isfinite(rho) && rho > Scalar(0) && std::isfinite(eta) &&
           eta >= Scalar(0) && std::isfinite(lambda_start_offset) && lambda_start_offset > Scalar(0);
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

namespace internal {

/// One iterate of the ALM loop at λ = λ_low + t: the kernel factorised and solved there, the
/// Lagrangian L = f²λ‖U‖² + ‖U‖²_Q + (the state cost) into `cost` and c = ‖Y‖² − f²‖U‖² into
/// `constraint`; ‖U‖² and ‖Y‖² into `input_squared` and `worst_squared` where not null.
template <typename Scalar, typename Kernel>
SolverStatus EvaluateAlmIterate(Kernel& kernel, Scalar lambda_low, Scalar f2, Scalar t, Scalar* cost,
                                Scalar* constraint, Scalar* input_squared = nullptr, Scalar* worst_squared = nullptr) {
  const Scalar lambda = lambda_low + t;
  if (!kernel.Factor(t, lambda * f2)) return SolverStatus::kSingular;
  if (!kernel.Solve()) return SolverStatus::kLimitsFailed;
  const Scalar u2 = kernel.InputSquaredNorm();
  Scalar y2 = 0;
  *cost = f2 * lambda * u2 + kernel.InputWeightCost() + kernel.StateCost(t, &y2);
  if (input_squared != nullptr) *input_squared = u2;
  if (worst_squared != nullptr) *worst_squared = y2;
  *constraint = y2 - f2 * u2;
  if (!kernel.Finite() || !std::isfinite(*cost) || !std::isfinite(*constraint)) return SolverStatus::kNonFinite;
  return SolverStatus::kOk;
}

/// Inside the bracket (lo, hi) of the offset: its geometric midpoint, or a factor 16 towards an
/// open end.
template <typename Scalar>
Scalar BracketMidpoint(Scalar lo, Scalar hi) {
  using std::sqrt;
  if (lo > 0 && std::isfinite(hi)) return sqrt(lo * hi);
  if (std::isfinite(hi)) return hi / Scalar(16);
  return lo * Scalar(16);
}

}  // namespace internal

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
/// Algorithm 1 with AlmSafeguard::kBracket (RunAlmLoop dispatches here). Each iteration h:
///   U_h = U(λ_h) from (36) without the σc term (the minimiser of ℓ(·, λ_h), so that L_h is L(λ_h)
///   of (37) and c_h = ‖Y_h‖² − f²‖U_h‖² = −dL/dλ exactly);
///   the bracket (lo, hi) of offsets λ − λ_low: c_h > 0 ⇒ λ* > λ_h (lo = λ_h), else hi = λ_h
///   (L is unimodal on λ > λ_low: docs/controller.md, "The exact multiplier");
///   an iterate whose L_h is above the best L so far is not accepted: the next λ backtracks to the
///   geometric mean of the best λ and λ_h (inside the updated bracket);
///   otherwise it is accepted, and the loop stops (kOk) when the accepted L fell by less than η;
///   the next λ is Algorithm 1's λ_h + σ_h c_h, σ_{h+1} = ρσ_h, replaced by the bracket's geometric
///   midpoint (or a factor 16 towards an open end) when it would leave the bracket.
/// The result is the best accepted iterate: U, λ and L are re-evaluated there if the last iterate
/// was rejected (counted in `iterations`); `clamped` reports that a step was replaced or rejected.
template <typename Scalar, typename Kernel>
AlmLoopResult<Scalar> RunBracketedAlmLoop(Kernel& kernel, Scalar lambda_low, Scalar f,
                                          const AlmOptions<Scalar>& options) {
  using std::sqrt;
  AlmLoopResult<Scalar> result;
  const Scalar f2 = f * f;
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  Scalar lo = 0, hi = inf;
  Scalar offset = lambda_low * options.lambda_start_offset;
  Scalar sigma = options.sigma0;
  Scalar best_offset = offset, best_cost = inf;
  bool evaluated_best = false;  // the kernel holds the best iterate
  auto evaluate = [&](Scalar t, Scalar* cost, Scalar* constraint) {
    return internal::EvaluateAlmIterate(kernel, lambda_low, f2, t, cost, constraint);
  };
  result.status = SolverStatus::kMaxIterations;
  for (int h = 1; h <= options.max_iterations; ++h) {
    Scalar cost = 0, constraint = 0;
    const SolverStatus status = evaluate(offset, &cost, &constraint);
    result.iterations = h;
    if (status != SolverStatus::kOk) {
      if (h == 1 || status == SolverStatus::kLimitsFailed) {
        result.status = status;
        result.lambda = lambda_low + offset;
        return result;
      }
      hi = offset;  // too close to the pole for the arithmetic: λ* is further out
      evaluated_best = false;
      offset = std::isfinite(hi) ? sqrt((lo > 0 ? lo : best_offset) * hi) : best_offset;
      result.clamped = true;
      continue;
    }
    if (constraint > 0)
      lo = offset;
    else
      hi = offset;
    const bool accepted = cost <= best_cost;
    if (accepted) {
      const Scalar decrease = best_cost - cost;
      best_cost = cost;
      best_offset = offset;
      evaluated_best = true;
      if (decrease < options.eta) {
        result.status = SolverStatus::kOk;
        break;
      }
    } else {
      evaluated_best = false;
      result.clamped = true;
    }
    if (h == options.max_iterations) break;
    Scalar next = accepted ? offset + sigma * constraint : sqrt(best_offset * offset);
    if (!(next > lo && next < hi)) {
      result.clamped = true;
      next = internal::BracketMidpoint(lo, hi);
    }
    if (!std::isfinite(next) || !(next > 0)) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
    offset = next;
    if (accepted) sigma *= options.rho;
  }
  if (!std::isfinite(best_cost)) {
    result.status = SolverStatus::kNonFinite;
    return result;
  }
  if (!evaluated_best) {
    Scalar cost = 0, constraint = 0;
    if (evaluate(best_offset, &cost, &constraint) != SolverStatus::kOk) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
    ++result.iterations;
  }
  result.lambda = lambda_low + best_offset;
  result.cost = best_cost;
  return result;
}

template <typename Scalar, typename Kernel>
AlmLoopResult<Scalar> RunAlmLoop(Kernel& kernel, Scalar lambda_low, Scalar f, const AlmOptions<Scalar>& options) {
  if (options.safeguard == AlmSafeguard::kBracket) return RunBracketedAlmLoop(kernel, lambda_low, f, options);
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
