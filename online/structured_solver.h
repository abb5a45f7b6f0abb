// almmpc — the structured-uncertainty solver: Y = FÛ with ‖Û‖ ≤ g‖U‖, solved exactly.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "online/exact_solver.h"

namespace almmpc {

namespace internal {

/// L(λ), dL/dλ and U(λ) of SolveStructured at λ = ‖H‖ + t, in the eigenbasis of H = VΛVᵀ:
/// r̃ = Vᵀr, Q̃ = VᵀQV, Ũ = VᵀU. Saddle-point form (Ŷ = the worst Û):
/// (Q̃ + λg²I + Λ)Ũ + ΛŶ = −r̃, (λI − Λ)Ŷ = r̃ + ΛŨ; eliminating Ũ gives
/// (S + ΛM₀⁻¹Λ)Ŷ = r̃ − ΛM₀⁻¹r̃, S = diag((λ_low − h) + t): positive definite, no 1/(λ − λ_low).
template <int P, typename Scalar>
class StructuredLagrangian {
 public:
  static constexpr int kNu = Prediction<P, Scalar>::kNu;
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;

  StructuredLagrangian(const Prediction<P, Scalar>& prediction, const Stack& phi_x,
                       const InputConstraints<P, Scalar>* rows)
      : prediction_(prediction), rows_(rows), phi_x_(phi_x), g2_(prediction.g * prediction.g) {
    const Eigen::Matrix<Scalar, Prediction<P, Scalar>::kNx, kNu> weighted_f =
        prediction.gamma_bar * (prediction.Qw * prediction.F);
    const System h_matrix = prediction.F.transpose() * weighted_f;
    const Eigen::SelfAdjointEigenSolver<System> h_eigen(Scalar(0.5) * (h_matrix + h_matrix.transpose()));
    vectors_ = h_eigen.eigenvectors();
    values_ = h_eigen.eigenvalues();
    for (int i = 0; i < kNu; ++i) values_(i) = std::max(values_(i), Scalar(0));
    lambda_low_ = values_(kNu - 1);
    r_ = vectors_.transpose() * (weighted_f.transpose() * phi_x);
    q_rot_ = vectors_.transpose() * prediction.Q * vectors_;
  }

  /// SolveOverLambda's opening: PrepareUnitProblem (as in SolveExact); g = 0 or F = 0 is the nominal
  /// problem, λ* = ∞.
  static bool Begin(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x, bool options_valid,
                    const InputConstraints<P, Scalar>* constraints, UnitProblem<P, Scalar>* problem,
                    SolverResult<P, Scalar>* result) {
    if (!PrepareUnitProblem(prediction, x, options_valid, constraints, problem, result)) return false;
    if (prediction.g > Scalar(0) && prediction.norm_F > Scalar(0)) return true;
    *result = NominalAtInfinity(prediction, *problem);
    FinishScaled(problem->s, result);
    return false;
  }

  /// ‖H‖, the lower end of λ.
  Scalar lambda_low() const { return lambda_low_; }

  /// The scale of λ* (the search's upper end before its margin).
  Scalar Asymptotic() const {
    const Scalar scale = lambda_low_ > Scalar(0) ? lambda_low_ : Scalar(1);
    return std::max(scale, (InputWeightScale(prediction_) + lambda_low_) / g2_);
  }

  LambdaPoint<Scalar> operator()(Scalar offset, Inputs* u_out) const {
    const Scalar lambda = lambda_low_ + offset;
    LambdaPoint<Scalar> point;
    point.value = std::numeric_limits<Scalar>::infinity();
    point.slope = std::numeric_limits<Scalar>::infinity();  // unusable point: towards larger λ
    System m0 = q_rot_ + lambda * g2_ * System::Identity();
    m0.diagonal() += values_;
    const Eigen::LLT<System> m0_llt(m0);
    if (m0_llt.info() != Eigen::Success) return point;
    const System x_matrix = m0_llt.solve(System(values_.asDiagonal()));  // M₀⁻¹Λ
    System schur = values_.asDiagonal() * x_matrix;
    for (int i = 0; i < kNu; ++i) schur(i, i) += (lambda_low_ - values_(i)) + offset;
    const Eigen::LLT<System> schur_llt(Scalar(0.5) * (schur + schur.transpose()));
    if (schur_llt.info() != Eigen::Success) return point;
    const Inputs m0_r = m0_llt.solve(r_);
    Inputs hat_u = schur_llt.solve(Inputs(r_ - values_.cwiseProduct(m0_r)));
    Inputs u_rot = -(m0_r + x_matrix * hat_u);
    Inputs u = vectors_ * u_rot;
    if (rows_ != nullptr && rows_->MaxViolation(u) > Scalar(0) && !Constrained(offset, &u, &u_rot, &hat_u))
      return point;
    const Stack b = phi_x_ + prediction_.F * u;
    const Inputs z = r_ + values_.cwiseProduct(u_rot);  // γ̄FᵀQ_w b, rotated
    const Scalar u2 = u_rot.squaredNorm();
    return FinishPoint<P>(prediction_.gamma_bar * prediction_.QwNormSquared(b) + hat_u.dot(z) + lambda * g2_ * u2 +
                              u_rot.dot(q_rot_ * u_rot),
                          g2_ * u2 - hat_u.squaredNorm(), u, u_out);
  }

 private:
  // The QP in U (original coordinates, where the rows are) on M = V(Q̃ + λg²I + λΛ(λI − Λ)⁻¹)Vᵀ
  // with linear term λV(λI − Λ)⁻¹r̃; then Û = (λI − Λ)⁻¹(r̃ + ΛŨ) at the constrained U. False when
  // M is not positive definite or the QP fails.
  bool Constrained(Scalar offset, Inputs* u, Inputs* u_rot, Inputs* hat_u) const {
    const Scalar lambda = lambda_low_ + offset;
    Inputs inverse_shift;
    for (int i = 0; i < kNu; ++i) inverse_shift(i) = Scalar(1) / ((lambda_low_ - values_(i)) + offset);
    System m_rot = q_rot_ + lambda * g2_ * System::Identity();
    m_rot.diagonal() += lambda * values_.cwiseProduct(inverse_shift);
    const System m = vectors_ * m_rot * vectors_.transpose();
    if (!MinimizeOverRows<P, Scalar>(System(Scalar(0.5) * (m + m.transpose())),
                                     Inputs(vectors_ * (lambda * inverse_shift.cwiseProduct(r_))), *rows_, u))
      return false;
    *u_rot = vectors_.transpose() * *u;
    *hat_u = inverse_shift.cwiseProduct(r_ + values_.cwiseProduct(*u_rot));
    return true;
  }

  const Prediction<P, Scalar>& prediction_;
  const InputConstraints<P, Scalar>* rows_;
  Stack phi_x_;
  Scalar g2_;
  System vectors_, q_rot_;
  Inputs values_, r_;
  Scalar lambda_low_{0};
};

}  // namespace internal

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
  using Lagrangian = internal::StructuredLagrangian<P, Scalar>;
  return internal::SolveOverLambda<Lagrangian>(prediction, x, options, constraints);
}

}  // namespace almmpc
