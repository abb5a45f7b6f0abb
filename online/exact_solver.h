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
///
/// With `constraints` (the input limits) L(λ) = min over the rows of the same function of U: the
/// function of (U, λ) is jointly convex (a matrix-fractional form in (Φx + FU, λ)), so L stays
/// convex in λ and dL/dλ = f²‖U‖² − ‖Y‖² at the constrained U(λ) (Danskin; the rows do not depend
/// on λ). U(λ) is the unconstrained one where that meets the rows, else the QP on
/// Q + λf²I + Fᵀω(λ)F. As λ → ∞, U → the smallest feasible U: the limit is γ̄‖Φx‖²_{Q_w} if U = 0
/// is feasible, else +∞ (no kLambdaAtInfinity).
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveExact(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                   const ExactOptions<Scalar>& options = {},
                                   const InputConstraints<P, Scalar>* constraints = nullptr) {
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x) || !options.IsValid()) return result;
  result.lambda = prediction.lambda_low;
  StateVector<Scalar> unit;
  const Scalar scale = internal::NormalizeState(x, &unit);
  const bool limited = constraints != nullptr && !constraints->Empty();
  if (scale == Scalar(0) && (!limited || constraints->AdmitsZero())) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  // The problem in U/s for s = ‖x‖ (s = 1 at x = 0 with limits that exclude U = 0).
  const Scalar s = scale > Scalar(0) ? scale : Scalar(1);
  InputConstraints<P, Scalar> unit_rows;
  if (limited) unit_rows = constraints->Scaled(Scalar(1) / s);
  const InputConstraints<P, Scalar>* rows = limited ? &unit_rows : nullptr;
  if (!(prediction.f > Scalar(0))) {
    result = SolveNominal(prediction, unit, rows);
    if (result.status == SolverStatus::kOk) result.status = SolverStatus::kLambdaAtInfinity;
    result.lambda = prediction.lambda_low;
    internal::FinishScaled(s, &result);
    return result;
  }
  const Stack phi_x = prediction.Phi * unit;
  const Scalar f2 = prediction.f * prediction.f;
  const Scalar qw_phi_x = prediction.QwNormSquared(phi_x);
  // Everything in the eigenbasis of γ̄Q_w = VΛVᵀ (block by block): F̃ = VᵀF, φ̃ = VᵀΦx.
  constexpr int kNx = Prediction<P, Scalar>::kNx;
  constexpr int kNu = Prediction<P, Scalar>::kNu;
  Eigen::Matrix<Scalar, kNx, kNu> f_rot;
  Stack phi_rot, h_values;
  for (int blk = 0; blk <= P; ++blk) {
    f_rot.template middleRows<kStateDim>(kStateDim * blk) =
        prediction.block_vectors[blk].transpose() * prediction.F.template middleRows<kStateDim>(kStateDim * blk);
    phi_rot.template segment<kStateDim>(kStateDim * blk) =
        prediction.block_vectors[blk].transpose() * phi_x.template segment<kStateDim>(kStateDim * blk);
    h_values.template segment<kStateDim>(kStateDim * blk) = prediction.block_values[blk];
  }
  const Eigen::Matrix<Scalar, kNx, kNu> lambda_f = h_values.asDiagonal() * f_rot;  // ΛF̃
  const System ftf = f_rot.transpose() * lambda_f;                                 // F̃ᵀΛF̃
  // L, dL/dλ and U at λ = λ_low + t, from the saddle-point form of (36) without σc:
  //   [Q + λf²I + F̃ᵀΛF̃   F̃ᵀΛ] [U]   [−F̃ᵀΛφ̃]
  //   [ΛF̃               −S  ] [Ỹ] = [−Λφ̃  ],   S = λI − Λ = diag((λ_low − h) + t),
  // with Ỹ = VᵀY of (33). U is eliminated (its block is positive definite), leaving
  // (S + ΛF̃M₀⁻¹F̃ᵀΛ)Ỹ = Λφ̃ − ΛF̃M₀⁻¹F̃ᵀΛφ̃, positive definite and well conditioned as λ → λ_low⁺
  // (no 1/(λ − λ_low) is formed), which resolves the trust-region hard case.
  auto evaluate_with_u = [&](Scalar offset, Inputs* u_out) {
    const Scalar lambda = prediction.lambda_low + offset;
    LambdaPoint<Scalar> point;
    point.value = std::numeric_limits<Scalar>::infinity();
    point.slope = std::numeric_limits<Scalar>::infinity();  // unusable point: towards larger λ
    const Eigen::LLT<System> m0(prediction.Q + lambda * f2 * System::Identity() + ftf);
    if (m0.info() != Eigen::Success) return point;
    const Eigen::Matrix<Scalar, kNu, kNx> x_matrix = m0.solve(lambda_f.transpose());  // M₀⁻¹F̃ᵀΛ
    StackedStateMatrix<P, Scalar> schur = lambda_f * x_matrix;
    for (int i = 0; i < kNx; ++i) schur(i, i) += (prediction.lambda_low - h_values(i)) + offset;
    const Eigen::LLT<StackedStateMatrix<P, Scalar>> schur_llt(schur);
    if (schur_llt.info() != Eigen::Success) return point;
    Stack y = schur_llt.solve(Stack(h_values.cwiseProduct(phi_rot) - lambda_f * (x_matrix * phi_rot)));
    Inputs u = -x_matrix * (phi_rot + y);
    if (rows != nullptr && rows->MaxViolation(u) > Scalar(0)) {
      // The QP on M = Q + λf²I + F̃ᵀΩF̃, Ω = diag(λh/(λ − h)), linear term F̃ᵀΩφ̃; then Y of (33) at
      // the constrained U, Ỹ = diag(h/(λ − h)) (φ̃ + F̃U).
      Stack omega, ratio;
      for (int i = 0; i < kNx; ++i) {
        ratio(i) = h_values(i) / ((prediction.lambda_low - h_values(i)) + offset);
        omega(i) = lambda * ratio(i);
      }
      const System m = prediction.Q + lambda * f2 * System::Identity() + f_rot.transpose() * omega.asDiagonal() * f_rot;
      const Eigen::LLT<System> m_llt(m);
      if (m_llt.info() != Eigen::Success) return point;
      u = -m_llt.solve(Inputs(f_rot.transpose() * omega.cwiseProduct(phi_rot)));
      const QpResult<kNu, Scalar> qp = RefineWithConstraints<kNu, Scalar>(
          *rows, [&](Inputs& v) { m_llt.solveInPlace(v); }, &u);
      if (!QpSolved(qp.status)) return point;
      y = ratio.cwiseProduct(phi_rot + f_rot * u);
    }
    const Stack b = phi_rot + f_rot * u;
    const Scalar u2 = u.squaredNorm();
    point.value =
        b.dot(h_values.cwiseProduct(b)) + y.dot(h_values.cwiseProduct(b)) + lambda * f2 * u2 + u.dot(prediction.Q * u);
    point.slope = f2 * u2 - y.squaredNorm();
    if (!std::isfinite(point.value) || !std::isfinite(point.slope)) {
      point.value = point.slope = std::numeric_limits<Scalar>::infinity();
    }
    if (u_out != nullptr) *u_out = u;
    return point;
  };
  auto evaluate = [&](Scalar offset) { return evaluate_with_u(offset, nullptr); };
  const Scalar lambda_low = prediction.lambda_low;
  const Scalar asymptotic = std::max(
      lambda_low, (internal::InputWeightScale(prediction) + lambda_low * prediction.norm_F * prediction.norm_F) / f2);
  const Scalar limit = (rows == nullptr || rows->AdmitsZero()) ? prediction.gamma_bar * qw_phi_x
                                                               : std::numeric_limits<Scalar>::infinity();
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
    if (!std::isfinite(point.value)) {
      result = SolverResult<P, Scalar>{};
      result.status = SolverStatus::kSingular;
      return result;
    }
    result.U = u;
    result.lambda = lambda_low + search.offset;
    result.cost = point.value + rest;
    result.status =
        search.outcome == LambdaOutcome::kAtLowerBound ? SolverStatus::kLambdaAtLowerBound : SolverStatus::kOk;
    if (rows != nullptr) result.limits_active = rows->ActiveFlags(result.U);
  }
  internal::FinishScaled(s, &result);
  return result;
}

}  // namespace almmpc
