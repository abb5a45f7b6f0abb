// almmpc — the structured-uncertainty solver: Y = FÛ with ‖Û‖ ≤ g‖U‖, solved exactly.
#pragma once

#include <algorithm>
#include <cmath>

#include "online/exact_solver.h"

namespace almmpc {

/// Exact solution of min_U max_{‖Û‖ ≤ g‖U‖} E{J} with Y = FÛ (the quantization error enters
/// through the same F as U, (18)), g = Δ_u/(√α_u M_u) (16). The inner max is a trust-region
/// problem in Û with H = γ̄FᵀQ_wF (2P×2P) and linear term γ̄FᵀQ_w b, b = Φx + FU; by the S-lemma its
/// value is
///   min_{λ ≥ ‖H‖} bᵀ(γ̄Q_w + γ̄Q_wF(λI − H)^†Fᵀγ̄Q_w)b + λg²‖U‖².
/// For fixed λ > ‖H‖, with r = γ̄FᵀQ_wΦx and functions of H taken in its eigenbasis,
///   (Q + λg²I + λH(λI − H)⁻¹) U = −λ(λI − H)⁻¹ r,
///   Û = (λI − H)⁻¹(r + HU),  dL/dλ = g²‖U‖² − ‖Û‖²,
/// and L(λ) is minimised over λ by MinimizeOverLambda (limit λ → ∞: U = 0, cost ‖Φx‖²_{Q_w}).
/// `lambda` is the λ of this problem (its lower end is ‖H‖, not γ̄‖Q_w‖).
/// With `constraints` (the input limits) U(λ) is the QP on the same matrix over the rows, as in
/// SolveExact (L stays convex in λ; its λ → ∞ limit is +∞ when U = 0 is infeasible).
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveStructured(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                        const ExactOptions<Scalar>& options = {},
                                        const InputConstraints<P, Scalar>* constraints = nullptr) {
  constexpr int kNu = Prediction<P, Scalar>::kNu;
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x) || !options.IsValid()) return result;
  StateVector<Scalar> unit;
  const Scalar scale = internal::NormalizeState(x, &unit);
  const bool limited = constraints != nullptr && !constraints->Empty();
  if (scale == Scalar(0) && (!limited || constraints->AdmitsZero())) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  const Scalar s = scale > Scalar(0) ? scale : Scalar(1);  // as in SolveExact
  InputConstraints<P, Scalar> unit_rows;
  if (limited) unit_rows = constraints->Scaled(Scalar(1) / s);
  const InputConstraints<P, Scalar>* rows = limited ? &unit_rows : nullptr;
  if (!(prediction.g > Scalar(0)) || !(prediction.norm_F > Scalar(0))) {
    result = SolveNominal(prediction, unit, rows);
    if (result.status == SolverStatus::kOk) result.status = SolverStatus::kLambdaAtInfinity;
    internal::FinishScaled(s, &result);
    return result;
  }
  const Stack phi_x = prediction.Phi * unit;
  const Scalar g2 = prediction.g * prediction.g;
  const Scalar qw_phi_x = prediction.QwNormSquared(phi_x);
  const Eigen::Matrix<Scalar, Prediction<P, Scalar>::kNx, kNu> weighted_f =
      prediction.gamma_bar * (prediction.Qw * prediction.F);
  const System h_matrix = prediction.F.transpose() * weighted_f;
  const Eigen::SelfAdjointEigenSolver<System> h_eigen(Scalar(0.5) * (h_matrix + h_matrix.transpose()));
  const System vectors = h_eigen.eigenvectors();
  Inputs values = h_eigen.eigenvalues();
  for (int i = 0; i < kNu; ++i) values(i) = std::max(values(i), Scalar(0));
  const Scalar lambda_low = values(kNu - 1);
  // In the eigenbasis of H = VΛVᵀ: r̃ = Vᵀr, Q̃ = VᵀQV, Ũ = VᵀU. Saddle-point form (Ŷ = the
  // worst Û): (Q̃ + λg²I + Λ)Ũ + ΛŶ = −r̃, (λI − Λ)Ŷ = r̃ + ΛŨ; eliminating Ũ gives
  // (S + ΛM₀⁻¹Λ)Ŷ = r̃ − ΛM₀⁻¹r̃, S = diag((λ_low − h) + t): positive definite, no 1/(λ − λ_low).
  const Inputs r = vectors.transpose() * (weighted_f.transpose() * phi_x);
  const System q_rot = vectors.transpose() * prediction.Q * vectors;
  auto evaluate_with_u = [&](Scalar offset, Inputs* u_out) {
    const Scalar lambda = lambda_low + offset;
    LambdaPoint<Scalar> point;
    point.value = std::numeric_limits<Scalar>::infinity();
    point.slope = std::numeric_limits<Scalar>::infinity();  // unusable point: towards larger λ
    System m0 = q_rot + lambda * g2 * System::Identity();
    m0.diagonal() += values;
    const Eigen::LLT<System> m0_llt(m0);
    if (m0_llt.info() != Eigen::Success) return point;
    const System x_matrix = m0_llt.solve(System(values.asDiagonal()));  // M₀⁻¹Λ
    System schur = values.asDiagonal() * x_matrix;
    for (int i = 0; i < kNu; ++i) schur(i, i) += (lambda_low - values(i)) + offset;
    const Eigen::LLT<System> schur_llt(Scalar(0.5) * (schur + schur.transpose()));
    if (schur_llt.info() != Eigen::Success) return point;
    const Inputs m0_r = m0_llt.solve(r);
    Inputs hat_u = schur_llt.solve(Inputs(r - values.cwiseProduct(m0_r)));
    Inputs u_rot = -(m0_r + x_matrix * hat_u);
    Inputs u = vectors * u_rot;
    if (rows != nullptr && rows->MaxViolation(u) > Scalar(0)) {
      // The QP in U (original coordinates, where the rows are) on M = V(Q̃ + λg²I + λΛ(λI − Λ)⁻¹)Vᵀ
      // with linear term λV(λI − Λ)⁻¹r̃; then Û = (λI − Λ)⁻¹(r̃ + ΛŨ) at the constrained U.
      Inputs inverse_shift;
      for (int i = 0; i < kNu; ++i) inverse_shift(i) = Scalar(1) / ((lambda_low - values(i)) + offset);
      System m_rot = q_rot + lambda * g2 * System::Identity();
      m_rot.diagonal() += lambda * values.cwiseProduct(inverse_shift);
      const System m = vectors * m_rot * vectors.transpose();
      const Eigen::LLT<System> m_llt(Scalar(0.5) * (m + m.transpose()));
      if (m_llt.info() != Eigen::Success) return point;
      u = -m_llt.solve(Inputs(vectors * (lambda * inverse_shift.cwiseProduct(r))));
      const QpResult<kNu, Scalar> qp = RefineWithConstraints<kNu, Scalar>(
          *rows, [&](Inputs& v) { m_llt.solveInPlace(v); }, &u);
      if (!QpSolved(qp.status)) return point;
      u_rot = vectors.transpose() * u;
      hat_u = inverse_shift.cwiseProduct(r + values.cwiseProduct(u_rot));
    }
    const Stack b = phi_x + prediction.F * u;
    const Inputs z = r + values.cwiseProduct(u_rot);  // γ̄FᵀQ_w b, rotated
    const Scalar u2 = u_rot.squaredNorm();
    point.value =
        prediction.gamma_bar * prediction.QwNormSquared(b) + hat_u.dot(z) + lambda * g2 * u2 + u_rot.dot(q_rot * u_rot);
    point.slope = g2 * u2 - hat_u.squaredNorm();
    if (!std::isfinite(point.value) || !std::isfinite(point.slope)) {
      point.value = point.slope = std::numeric_limits<Scalar>::infinity();
    }
    if (u_out != nullptr) *u_out = u;
    return point;
  };
  auto evaluate = [&](Scalar offset) { return evaluate_with_u(offset, nullptr); };
  const Scalar lambda_scale = lambda_low > Scalar(0) ? lambda_low : Scalar(1);
  const Scalar asymptotic = std::max(lambda_scale, (internal::InputWeightScale(prediction) + lambda_low) / g2);
  const Scalar limit = (rows == nullptr || rows->AdmitsZero()) ? prediction.gamma_bar * qw_phi_x
                                                               : std::numeric_limits<Scalar>::infinity();
  const LambdaSearchResult<Scalar> search =
      MinimizeOverLambda(evaluate, lambda_low, asymptotic * options.search.upper_margin, limit, options.search);
  result.iterations = search.evaluations;
  const Scalar rest = (Scalar(1) - prediction.gamma_bar) * qw_phi_x;
  result.lambda = lambda_low + search.offset;
  if (search.outcome == LambdaOutcome::kAtInfinity) {
    result.U.setZero();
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
    result.cost = point.value + rest;
    result.status =
        search.outcome == LambdaOutcome::kAtLowerBound ? SolverStatus::kLambdaAtLowerBound : SolverStatus::kOk;
    if (rows != nullptr) result.limits_active = rows->ActiveFlags(result.U);
  }
  internal::FinishScaled(s, &result);
  return result;
}

}  // namespace almmpc
