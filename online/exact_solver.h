// almmpc — the exact solution of the min-max problem (27)/(30): a one-dimensional minimisation of
// L(λ) (37) to ~1e-12 relative in λ, with the limit λ → ∞ detected.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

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

/// The min-max problem in U/s for s = ‖x‖ (s = 1 at x = 0 with limits that exclude U = 0): the
/// unit state and the input limits scaled to it. Not copyable: rows() points into it.
template <int P, typename Scalar>
struct UnitProblem {
  StateVector<Scalar> unit;
  Scalar s{1};
  bool limited = false;
  InputConstraints<P, Scalar> unit_rows;
  UnitProblem() = default;
  UnitProblem(const UnitProblem&) = delete;
  UnitProblem& operator=(const UnitProblem&) = delete;
  const InputConstraints<P, Scalar>* rows() const { return limited ? &unit_rows : nullptr; }
};

/// Checks the input and scales the problem to ‖x‖ = 1. False when `result` is already the answer:
/// kInvalidProblem (invalid prediction, options or x) or kZeroState (x = 0, and U = 0 meets the limits).
template <int P, typename Scalar>
bool PrepareUnitProblem(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x, bool options_valid,
                        const InputConstraints<P, Scalar>* constraints, UnitProblem<P, Scalar>* problem,
                        SolverResult<P, Scalar>* result) {
  if (!prediction.valid || !AllFinite(x) || !options_valid) return false;
  const Scalar scale = NormalizeState(x, &problem->unit);
  problem->limited = constraints != nullptr && !constraints->Empty();
  if (scale == Scalar(0) && (!problem->limited || constraints->AdmitsZero())) {
    result->status = SolverStatus::kZeroState;
    return false;
  }
  problem->s = scale > Scalar(0) ? scale : Scalar(1);
  if (problem->limited) problem->unit_rows = constraints->Scaled(Scalar(1) / problem->s);
  return true;
}

/// Without uncertainty (f = 0, or g = 0) the problem is the nominal one and λ* = ∞.
template <int P, typename Scalar>
SolverResult<P, Scalar> NominalAtInfinity(const Prediction<P, Scalar>& prediction,
                                          const UnitProblem<P, Scalar>& problem) {
  SolverResult<P, Scalar> result = SolveNominal(prediction, problem.unit, problem.rows());
  if (result.status == SolverStatus::kOk) result.status = SolverStatus::kLambdaAtInfinity;
  return result;
}

/// The opening of the solvers over λ (exact, newton): PrepareUnitProblem, then x = 0 (kZeroState,
/// λ = λ_low) and f = 0 (the nominal problem, λ* = ∞) answered here. False when `result` is the answer.
template <int P, typename Scalar>
bool BeginLambdaSolve(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x, bool options_valid,
                      const InputConstraints<P, Scalar>* constraints, UnitProblem<P, Scalar>* problem,
                      SolverResult<P, Scalar>* result) {
  if (!PrepareUnitProblem(prediction, x, options_valid, constraints, problem, result)) {
    if (result->status == SolverStatus::kZeroState) result->lambda = prediction.lambda_low;
    return false;
  }
  if (!(prediction.f > Scalar(0))) {
    *result = NominalAtInfinity(prediction, *problem);
    result->lambda = prediction.lambda_low;
    FinishScaled(problem->s, result);
    return false;
  }
  return true;
}

/// Minimises L(λ) = evaluate_with_u(λ − λ_low, &U).value over λ > λ_low (MinimizeOverLambda, upper end
/// `asymptotic` · upper_margin) and returns the solution at the minimiser — U, λ, cost L + (1 − γ̄)‖Φx‖²_{Q_w},
/// status, active limits — or the λ → ∞ limit (U = 0, cost ‖Φx‖²_{Q_w}; +∞ when U = 0 breaks the limits),
/// scaled back by s. A minimiser where L is not finite is kSingular.
template <int P, typename Scalar, typename EvaluateWithU>
SolverResult<P, Scalar> SearchLambda(const EvaluateWithU& evaluate_with_u, const Prediction<P, Scalar>& prediction,
                                     Scalar lambda_low, Scalar asymptotic, Scalar qw_phi_x,
                                     const UnitProblem<P, Scalar>& problem, const LambdaSearchOptions<Scalar>& options,
                                     Scalar offset_cap = std::numeric_limits<Scalar>::infinity()) {
  const InputConstraints<P, Scalar>* rows = problem.rows();
  auto evaluate = [&](Scalar offset) { return evaluate_with_u(offset, nullptr); };
  const Scalar limit = (rows == nullptr || rows->AdmitsZero()) ? prediction.gamma_bar * qw_phi_x
                                                               : std::numeric_limits<Scalar>::infinity();
  const LambdaSearchResult<Scalar> search =
      MinimizeOverLambda(evaluate, lambda_low, asymptotic * options.upper_margin, limit, options, offset_cap);
  SolverResult<P, Scalar> result;
  result.iterations = search.evaluations;
  result.lambda = lambda_low + search.offset;
  if (search.outcome == LambdaOutcome::kAtInfinity) {
    result.U.setZero();
    result.cost = qw_phi_x;
    result.status = SolverStatus::kLambdaAtInfinity;
  } else {
    StackedInput<P, Scalar> u;
    const LambdaPoint<Scalar> point = evaluate_with_u(search.offset, &u);
    ++result.iterations;
    if (!std::isfinite(point.value)) {
      result = SolverResult<P, Scalar>{};
      result.status = SolverStatus::kSingular;
      return result;
    }
    result.U = u;
    result.cost = point.value + (Scalar(1) - prediction.gamma_bar) * qw_phi_x;
    result.status =
        search.outcome == LambdaOutcome::kAtLowerBound ? SolverStatus::kLambdaAtLowerBound : SolverStatus::kOk;
    if (rows != nullptr) result.limits_active = rows->ActiveFlags(result.U);
  }
  FinishScaled(problem.s, &result);
  return result;
}

/// The point (L, dL/dλ) of a Lagrangian at U, with U written to `u_out` (optional); an unusable
/// point (both +∞: towards larger λ) when either is not finite.
template <int P, typename Scalar>
LambdaPoint<Scalar> FinishPoint(Scalar value, Scalar slope, const StackedInput<P, Scalar>& u,
                                StackedInput<P, Scalar>* u_out) {
  LambdaPoint<Scalar> point;
  point.value = value;
  point.slope = slope;
  if (!std::isfinite(point.value) || !std::isfinite(point.slope)) {
    point.value = point.slope = std::numeric_limits<Scalar>::infinity();
  }
  if (u_out != nullptr) *u_out = u;
  return point;
}

/// The QP min ½UᵀMU + cᵀU over the rows: U = −M⁻¹c refined by RefineWithConstraints. False when M
/// is not positive definite or the QP fails.
template <int P, typename Scalar>
bool MinimizeOverRows(const StackedInputMatrix<P, Scalar>& m, const StackedInput<P, Scalar>& c,
                      const InputConstraints<P, Scalar>& rows, StackedInput<P, Scalar>* u) {
  constexpr int kNu = Prediction<P, Scalar>::kNu;
  const Eigen::LLT<StackedInputMatrix<P, Scalar>> m_llt(m);
  if (m_llt.info() != Eigen::Success) return false;
  *u = -m_llt.solve(c);
  const QpResult<kNu, Scalar> qp = RefineWithConstraints<kNu, Scalar>(
      rows, [&](StackedInput<P, Scalar>& v) { m_llt.solveInPlace(v); }, u);
  return QpSolved(qp.status);
}

/// L(λ), dL/dλ and U(λ) of SolveExact at λ = λ_low + t, in the eigenbasis of γ̄Q_w = VΛVᵀ (block by
/// block): F̃ = VᵀF, φ̃ = VᵀΦx. From the saddle-point form of (36) without σc:
///   [Q + λf²I + F̃ᵀΛF̃   F̃ᵀΛ] [U]   [−F̃ᵀΛφ̃]
///   [ΛF̃               −S  ] [Ỹ] = [−Λφ̃  ],   S = λI − Λ = diag((λ_low − h) + t),
/// with Ỹ = VᵀY of (33). U is eliminated (its block is positive definite), leaving
/// (S + ΛF̃M₀⁻¹F̃ᵀΛ)Ỹ = Λφ̃ − ΛF̃M₀⁻¹F̃ᵀΛφ̃, positive definite and well conditioned as λ → λ_low⁺
/// (no 1/(λ − λ_low) is formed), which resolves the trust-region hard case.
template <int P, typename Scalar>
class ExactLagrangian {
 public:
  static constexpr int kNx = Prediction<P, Scalar>::kNx;
  static constexpr int kNu = Prediction<P, Scalar>::kNu;
  using Stack = StackedState<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using System = StackedInputMatrix<P, Scalar>;

  ExactLagrangian(const Prediction<P, Scalar>& prediction, const Stack& phi_x, const InputConstraints<P, Scalar>* rows)
      : prediction_(prediction), rows_(rows), f2_(prediction.f * prediction.f) {
    for (int blk = 0; blk <= P; ++blk) {
      f_rot_.template middleRows<kStateDim>(kStateDim * blk) =
          prediction.block_vectors[blk].transpose() * prediction.F.template middleRows<kStateDim>(kStateDim * blk);
      phi_rot_.template segment<kStateDim>(kStateDim * blk) =
          prediction.block_vectors[blk].transpose() * phi_x.template segment<kStateDim>(kStateDim * blk);
      h_values_.template segment<kStateDim>(kStateDim * blk) = prediction.block_values[blk];
    }
    lambda_f_ = h_values_.asDiagonal() * f_rot_;  // ΛF̃
    ftf_ = f_rot_.transpose() * lambda_f_;        // F̃ᵀΛF̃
  }

  /// SolveOverLambda's opening: BeginLambdaSolve (f = 0 is the nominal problem, λ* = ∞).
  static bool Begin(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x, bool options_valid,
                    const InputConstraints<P, Scalar>* constraints, UnitProblem<P, Scalar>* problem,
                    SolverResult<P, Scalar>* result) {
    return BeginLambdaSolve(prediction, x, options_valid, constraints, problem, result);
  }

  /// γ̄‖Q_w‖, the lower end of λ.
  Scalar lambda_low() const { return prediction_.lambda_low; }

  /// The scale of λ* (the search's upper end before its margin): where λf² outweighs Q and F̃ᵀΛF̃.
  Scalar Asymptotic() const {
    const Scalar low = prediction_.lambda_low;
    return std::max(low, (InputWeightScale(prediction_) + low * prediction_.norm_F * prediction_.norm_F) / f2_);
  }

  LambdaPoint<Scalar> operator()(Scalar offset, Inputs* u_out) const {
    const Scalar lambda = prediction_.lambda_low + offset;
    LambdaPoint<Scalar> point;
    point.value = std::numeric_limits<Scalar>::infinity();
    point.slope = std::numeric_limits<Scalar>::infinity();  // unusable point: towards larger λ
    const Eigen::LLT<System> m0(prediction_.Q + lambda * f2_ * System::Identity() + ftf_);
    if (m0.info() != Eigen::Success) return point;
    const Eigen::Matrix<Scalar, kNu, kNx> x_matrix = m0.solve(lambda_f_.transpose());  // M₀⁻¹F̃ᵀΛ
    StackedStateMatrix<P, Scalar> schur = lambda_f_ * x_matrix;
    for (int i = 0; i < kNx; ++i) schur(i, i) += (prediction_.lambda_low - h_values_(i)) + offset;
    const Eigen::LLT<StackedStateMatrix<P, Scalar>> schur_llt(schur);
    if (schur_llt.info() != Eigen::Success) return point;
    Stack y = schur_llt.solve(Stack(h_values_.cwiseProduct(phi_rot_) - lambda_f_ * (x_matrix * phi_rot_)));
    Inputs u = -x_matrix * (phi_rot_ + y);
    if (rows_ != nullptr && rows_->MaxViolation(u) > Scalar(0) && !Constrained(offset, &u, &y)) return point;
    const Stack b = phi_rot_ + f_rot_ * u;
    const Scalar u2 = u.squaredNorm();
    return FinishPoint<P>(b.dot(h_values_.cwiseProduct(b)) + y.dot(h_values_.cwiseProduct(b)) + lambda * f2_ * u2 +
                              u.dot(prediction_.Q * u),
                          f2_ * u2 - y.squaredNorm(), u, u_out);
  }

 private:
  // U(λ) where the unconstrained one breaks the limits: the QP on M = Q + λf²I + F̃ᵀΩF̃,
  // Ω = diag(λh/(λ − h)), linear term F̃ᵀΩφ̃; then Y of (33) at the constrained U,
  // Ỹ = diag(h/(λ − h)) (φ̃ + F̃U). False when M is not positive definite or the QP fails.
  bool Constrained(Scalar offset, Inputs* u, Stack* y) const {
    const Scalar lambda = prediction_.lambda_low + offset;
    Stack omega, ratio;
    for (int i = 0; i < kNx; ++i) {
      ratio(i) = h_values_(i) / ((prediction_.lambda_low - h_values_(i)) + offset);
      omega(i) = lambda * ratio(i);
    }
    const System m =
        prediction_.Q + lambda * f2_ * System::Identity() + f_rot_.transpose() * omega.asDiagonal() * f_rot_;
    if (!MinimizeOverRows<P, Scalar>(m, Inputs(f_rot_.transpose() * omega.cwiseProduct(phi_rot_)), *rows_, u))
      return false;
    *y = ratio.cwiseProduct(phi_rot_ + f_rot_ * *u);
    return true;
  }

  const Prediction<P, Scalar>& prediction_;
  const InputConstraints<P, Scalar>* rows_;
  Scalar f2_;
  Eigen::Matrix<Scalar, kNx, kNu> f_rot_, lambda_f_;
  Stack phi_rot_, h_values_;
  System ftf_;
};

/// The solvers over λ (exact, structured): `Lagrangian::Begin` checks and scales the problem and
/// answers its special cases; the Lagrangian built on Φx and the scaled rows gives L(λ), its lower
/// end lambda_low() and the upper end Asymptotic() of the search; SearchLambda minimises it.
/// `offset_cap` (optional): the scan stops at its first point at or above it (a caller that knows
/// dL/dλ ≥ 0 there, MinimizeOverLambda).
template <typename Lagrangian, int P, typename Scalar>
SolverResult<P, Scalar> SolveOverLambda(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                        const ExactOptions<Scalar>& options,
                                        const InputConstraints<P, Scalar>* constraints,
                                        Scalar offset_cap = std::numeric_limits<Scalar>::infinity()) {
  SolverResult<P, Scalar> result;
  UnitProblem<P, Scalar> problem;
  if (!Lagrangian::Begin(prediction, x, options.IsValid(), constraints, &problem, &result)) return result;
  const StackedState<P, Scalar> phi_x = prediction.Phi * problem.unit;
  const Lagrangian lagrangian(prediction, phi_x, problem.rows());
  return SearchLambda(lagrangian, prediction, lagrangian.lambda_low(), lagrangian.Asymptotic(),
                      prediction.QwNormSquared(phi_x), problem, options.search, offset_cap);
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
/// `offset_cap`: the scan stops at its first point at or above λ_low + offset_cap (SolveNewton, which
/// hands over a minimiser it has bracketed below it; the answer is the whole scan's).
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveExact(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                   const ExactOptions<Scalar>& options = {},
                                   const InputConstraints<P, Scalar>* constraints = nullptr,
                                   Scalar offset_cap = std::numeric_limits<Scalar>::infinity()) {
  return internal::SolveOverLambda<internal::ExactLagrangian<P, Scalar>>(prediction, x, options, constraints,
                                                                         offset_cap);
}

}  // namespace almmpc
