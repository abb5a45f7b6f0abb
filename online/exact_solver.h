// almmpc — the exact solution of the min-max problem (27)/(30): a one-dimensional minimisation of
// L(λ) (37) to ~1e-12 relative in λ, with the limit λ → ∞ detected.
#pragma once

#include <algorithm>
#include <cmath>

#include "online/lambda_search.h"
#include "online/nominal_solver.h"
#include "online/solver_result.h"

namespace almmpc {

template <typename Scalar>
struct ExactOptions {
  LambdaSearchOptions<Scalar> search{};
  bool IsValid() const { return search.IsValid(); }
};

namespace internal {

/// Frobenius norm of Q, an upper bound of ‖Q‖₂ (only used to place the scan's upper end).
template <int P, typename Scalar>
Scalar InputWeightScale(const Prediction<P, Scalar>& prediction) {
  return prediction.Q.norm();
}

/// Scales x to unit norm: the min-max problem is homogeneous (U*(sx) = sU*(x), cost s², λ*
/// unchanged), so the solvers work on x/‖x‖ and cannot overflow inside for huge x.
template <typename Scalar>
Scalar NormalizeState(const StateVector<Scalar>& x, StateVector<Scalar>* unit) {
  const Scalar scale = SafeNorm(x);
  *unit = scale > Scalar(0) ? StateVector<Scalar>(x / scale) : StateVector<Scalar>::Zero();
  return scale;
}

template <int P, typename Scalar>
void FinishScaled(Scalar scale, SolverResult<P, Scalar>* result) {
  result->U *= scale;
  result->cost *= scale * scale;
  result->u = result->U.template head<kInputDim>();
  if (!AllFinite(result->U) || !std::isfinite(result->cost) || !std::isfinite(result->lambda))
    result->status = SolverStatus::kNonFinite;
}

}  // namespace internal

/// Exact solution of (30). For fixed λ > λ_low = γ̄‖Q_w‖ (36 without the σc term)
///   U(λ) = −(Q + λf²I + Fᵀω(λ)F)⁻¹ Fᵀω(λ)Φx,
///   L(λ) = ‖Φx + FU‖²_{ω(λ)} + λf²‖U‖² + ‖U‖²_Q   (37),
///   dL/dλ = −c(Y(λ)) = f²‖U‖² − ‖Y‖², Y = (λI − γ̄Q_w)⁻¹γ̄Q_w(Φx + FU)   (33), (34),
/// and the robust cost is min_λ L(λ) + (1−γ̄)‖Φx‖²_{Q_w} (S-lemma; docs/controller.md).
/// λ is found by MinimizeOverLambda; L(λ) → γ̄‖Φx‖²_{Q_w} as λ → ∞ (U → 0), and when that limit is
/// the infimum the result is U = 0, cost ‖Φx‖²_{Q_w}, status kLambdaAtInfinity.
/// Special cases: x = 0 gives kZeroState; f = 0 (Δ_u = 0 or F = 0) is the nominal problem, λ* = ∞.
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveExact(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                   const ExactOptions<Scalar>& options = {}) {
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x) || !options.IsValid()) return result;
  result.lambda = prediction.lambda_low;
  StateVector<Scalar> unit;
  const Scalar scale = internal::NormalizeState(x, &unit);
  if (scale == Scalar(0)) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  if (!(prediction.f > Scalar(0))) {
    result = SolveNominal(prediction, unit);
    if (result.status == SolverStatus::kOk) result.status = SolverStatus::kLambdaAtInfinity;
    result.lambda = prediction.lambda_low;
    internal::FinishScaled(scale, &result);
    return result;
  }
  const Stack phi_x = prediction.Phi * unit;
  const Scalar f2 = prediction.f * prediction.f;
  const Scalar qw_phi_x = prediction.QwNormSquared(phi_x);
  bool singular = false;
  // L, dL/dλ and U at λ = λ_low + t.
  auto evaluate_with_u = [&](Scalar offset, Inputs* u_out) {
    const Scalar lambda = prediction.lambda_low + offset;
    const StackedStateMatrix<P, Scalar> omega = prediction.OmegaAtOffset(offset);
    const Eigen::Matrix<Scalar, Prediction<P, Scalar>::kNx, Prediction<P, Scalar>::kNu> omega_f = omega * prediction.F;
    const System system = prediction.Q + lambda * f2 * System::Identity() + prediction.F.transpose() * omega_f;
    Eigen::LLT<System> llt(system);
    LambdaPoint<Scalar> point;
    if (llt.info() != Eigen::Success) {
      singular = true;
      point.value = std::numeric_limits<Scalar>::infinity();
      point.slope = Scalar(0);
      return point;
    }
    const Inputs u = -llt.solve(omega_f.transpose() * phi_x);
    const Stack b = phi_x + prediction.F * u;
    const Stack y = prediction.WorstCaseYAtOffset(offset, b);
    const Scalar u2 = u.squaredNorm();
    point.value = b.dot(omega * b) + lambda * f2 * u2 + u.dot(prediction.Q * u);
    point.slope = f2 * u2 - y.squaredNorm();
    if (u_out != nullptr) *u_out = u;
    return point;
  };
  auto evaluate = [&](Scalar offset) { return evaluate_with_u(offset, nullptr); };
  const Scalar lambda_low = prediction.lambda_low;
  const Scalar asymptotic = std::max(
      lambda_low, (internal::InputWeightScale(prediction) + lambda_low * prediction.norm_F * prediction.norm_F) / f2);
  const Scalar limit = prediction.gamma_bar * qw_phi_x;
  const LambdaSearchResult<Scalar> search =
      MinimizeOverLambda(evaluate, lambda_low, asymptotic * options.search.upper_margin, limit, options.search);
  result.iterations = search.evaluations;
  const Scalar rest = (Scalar(1) - prediction.gamma_bar) * qw_phi_x;
  if (search.outcome == LambdaOutcome::kAtInfinity) {
    result.U.setZero();
    result.lambda = lambda_low + search.offset;
    result.cost = qw_phi_x;
    result.status = SolverStatus::kLambdaAtInfinity;
  } else {
    Inputs u;
    const LambdaPoint<Scalar> point = evaluate_with_u(search.offset, &u);
    ++result.iterations;
    result.U = u;
    result.lambda = lambda_low + search.offset;
    result.cost = point.value + rest;
    result.status =
        search.outcome == LambdaOutcome::kAtLowerBound ? SolverStatus::kLambdaAtLowerBound : SolverStatus::kOk;
  }
  if (singular) {
    result = SolverResult<P, Scalar>{};
    result.status = SolverStatus::kSingular;
    return result;
  }
  internal::FinishScaled(scale, &result);
  return result;
}

}  // namespace almmpc
