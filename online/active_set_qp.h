// almmpc — the constrained inner problem of every solver: a strictly convex QP in U with the
// actuator limits (input_limits.h), solved exactly by the dual active-set method of Goldfarb and
// Idnani (1983), started from the unconstrained minimiser each solver already has.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "online/cholesky.h"
#include "online/input_limits.h"

namespace almmpc {

enum class QpStatus : std::uint8_t {
  kUnconstrained = 0,   ///< the unconstrained minimiser satisfies every row: U unchanged.
  kSolved = 1,          ///< U is the constrained minimiser (KKT holds to the tolerance).
  kInfeasible = 2,      ///< the rows admit no U (cannot happen for MakeInputConstraints' rows).
  kIterationLimit = 3,  ///< more active-set changes than the bound (numerical trouble).
};

inline bool QpSolved(QpStatus status) { return status == QpStatus::kUnconstrained || status == QpStatus::kSolved; }

/// What RefineWithConstraints reports besides U.
template <int N, typename Scalar>
struct QpResult {
  QpStatus status{QpStatus::kUnconstrained};
  int active_count{0};      ///< |A|, rows held with equality.
  int active[N]{};          ///< their row indices
  Scalar multipliers[N]{};  ///< and their multipliers μ ≥ 0: GU + a = Σ μ_i c_i.
  int iterations{0};        ///< active-set changes.
};

namespace internal {

/// C_A G⁻¹C_Aᵀ of the q rows `active` (the lower triangle of s's leading q×q block), from the
/// columns G⁻¹c_{A_k} of `g_inv_c`, factorised in place (CholeskyInPlace). False when it is not
/// positive definite (dependent rows).
template <typename Rows, typename Active, typename Columns, typename Matrix>
bool FactorActiveSchur(const Rows& rows, const Active& active, int q, const Columns& g_inv_c, Matrix* s) {
  for (int k = 0; k < q; ++k)
    for (int l = 0; l <= k; ++l) (*s)(k, l) = rows.Apply(active[k], g_inv_c.col(l));
  return CholeskyInPlace(*s, q);
}

/// The direction of adding row p, from w = G⁻¹c_p: r = −(C_A G⁻¹C_Aᵀ)⁻¹C_A w (in `s`, formed and
/// factorised here) and z = w + G⁻¹C_Aᵀ r (z = w on entry). False when C_A G⁻¹C_Aᵀ is not positive
/// definite.
template <typename Rows, typename Result, typename Matrix, typename Vector>
bool DualStepDirection(const Rows& rows, const Result& result, const Matrix& g_inv_c, const Vector& w, Matrix* s,
                       Vector* r, Vector* z) {
  const int q = result.active_count;
  if (q == 0) return true;
  if (!FactorActiveSchur(rows, result.active, q, g_inv_c, s)) return false;
  for (int k = 0; k < q; ++k) (*r)(k) = -rows.Apply(result.active[k], w);
  CholeskySolveInPlace(*s, *r, q);
  for (int k = 0; k < q; ++k) z->noalias() += (*r)(k)*g_inv_c.col(k);
  return true;
}

/// The partial step t₁ = min_{r_j<0} μ_j/(−r_j) (+∞ when no multiplier falls) and the row j that
/// leaves at it.
template <typename Scalar, typename Result, typename Vector>
Scalar PartialStep(const Result& result, const Vector& r, int* leaving) {
  Scalar partial_step = std::numeric_limits<Scalar>::infinity();
  for (int k = 0; k < result.active_count; ++k) {
    if (r(k) < Scalar(0)) {
      const Scalar t = result.multipliers[k] / -r(k);
      if (t < partial_step) partial_step = t, *leaving = k;
    }
  }
  return partial_step;
}

/// Removes active row k, with its multiplier and its column of G⁻¹C_Aᵀ.
template <typename Result, typename Matrix>
void DropActiveRow(int k, Result* result, Matrix* g_inv_c) {
  int& q = result->active_count;
  for (; k + 1 < q; ++k) {
    result->active[k] = result->active[k + 1];
    result->multipliers[k] = result->multipliers[k + 1];
    g_inv_c->col(k) = g_inv_c->col(k + 1);
  }
  --q;
}

/// The storage of the dual active-set method: G⁻¹C_Aᵀ (column k: G⁻¹c_{A_k}), C_A G⁻¹C_Aᵀ and its
/// factor, and the vectors of one change. Fixed-size on the stack (RefineWithConstraints), or
/// allocated once for a horizon chosen at run time (horizon/).
template <typename Vector, typename Matrix>
struct DualWorkspace {
  Matrix g_inv_c;
  Matrix s;
  Vector w, c_p, r, z;
};

/// The iteration of RefineWithConstraints from the state in *result: its active set A (rows held
/// with equality, multipliers μ_A ≥ 0, their columns G⁻¹c in work->g_inv_c) with *u the minimiser
/// on it. At most `max_active` rows are active at once and `max_changes` changes are taken.
template <typename Scalar, typename Rows, typename SolveG, typename Vector, typename Matrix, typename Result>
void RunDualActiveSet(const Rows& rows, SolveG&& solve_g, int max_active, int max_changes, Vector* u,
                      DualWorkspace<Vector, Matrix>* work, Result* result) {
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  // A row is met when b_i − c_iᵀU ≤ tolerance_i; scaled by the size of the terms compared.
  auto tolerance = [&](int i) {
    return Scalar(64) * eps * (Scalar(1) + std::abs(rows.rows[i].bound) + u->template lpNorm<Eigen::Infinity>());
  };
  auto most_violated = [&]() {
    int worst = -1;
    Scalar worst_violation = 0;
    for (int i = 0; i < rows.count; ++i) {
      const Scalar violation = rows.rows[i].bound - rows.Apply(i, *u);
      if (violation > tolerance(i) && violation > worst_violation) worst = i, worst_violation = violation;
    }
    return worst;
  };
  int p = most_violated();
  if (p < 0) return;
  result->status = QpStatus::kSolved;
  Vector& w = work->w;  // G⁻¹c_p
  Vector& r = work->r;
  Vector& z = work->z;
  int& q = result->active_count;
  Scalar mu_p = 0;  // multiplier of the row being added
  while (p >= 0) {
    if (++result->iterations > max_changes) {
      result->status = QpStatus::kIterationLimit;
      return;
    }
    w.setZero();
    rows.AddRow(p, Scalar(1), w);
    work->c_p = w;
    solve_g(w);
    r.setZero();
    z = w;
    if (!DualStepDirection(rows, *result, work->g_inv_c, w, &work->s, &r, &z)) {  // cannot happen for independent rows
      result->status = QpStatus::kIterationLimit;
      return;
    }
    // c_pᵀz = c_pᵀG⁻¹c_p − (C_A w)ᵀ(C_A G⁻¹C_Aᵀ)⁻¹(C_A w) ≥ 0, zero when c_p ∈ span C_A.
    const Scalar curvature = work->c_p.dot(z);
    const bool dependent = !(curvature > Scalar(1e3) * eps * work->c_p.dot(w));
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    const Scalar full_step = dependent ? inf : (rows.rows[p].bound - rows.Apply(p, *u)) / curvature;
    int leaving = -1;
    const Scalar partial_step = PartialStep<Scalar>(*result, r, &leaving);
    const Scalar step = std::min(full_step, partial_step);
    if (!(step < inf)) {
      result->status = QpStatus::kInfeasible;
      return;
    }
    if (!dependent) u->noalias() += step * z;
    for (int k = 0; k < q; ++k) result->multipliers[k] += step * r(k);
    mu_p += step;
    if (full_step <= partial_step) {
      if (q >= max_active) {  // as many independent rows as unknowns are already active
        result->status = QpStatus::kIterationLimit;
        return;
      }
      result->active[q] = p;
      result->multipliers[q] = mu_p;
      work->g_inv_c.col(q) = w;
      ++q;
      mu_p = 0;
      p = most_violated();
    } else {
      DropActiveRow(leaving, result, &work->g_inv_c);
    }
  }
}

}  // namespace internal

/// min ½UᵀGU + aᵀU subject to c_iᵀU ≥ b_i (the rows of `rows`), G ≻ 0 (N×N).
/// On entry *u is the unconstrained minimiser −G⁻¹a; `solve_g(v)` overwrites an N-vector v with
/// G⁻¹v (the caller's factorisation). The dual method keeps the KKT stationarity
/// GU + a = Σ_{i∈A} μ_i c_i with μ ≥ 0 and C_A U = b_A, and adds the most violated row p by
/// moving along U(t) = U + t z, μ_A(t) = μ_A + t r, μ_p = t, where
///   G z = C_Aᵀ r + c_p,  C_A z = 0   ⇒   (C_A G⁻¹C_Aᵀ) r = −C_A G⁻¹c_p,  z = G⁻¹(c_p + C_Aᵀ r),
/// up to the full step t₂ = (b_p − c_pᵀU)/(c_pᵀz) (row p met, p joins A) or the partial step
/// t₁ = min_{r_j<0} μ_j/(−r_j) (row j leaves A). Every step raises the dual objective, so no active
/// set repeats and the method ends in finitely many steps with the exact minimiser (Goldfarb and
/// Idnani's theorem). The small systems are re-formed from G⁻¹c_i at each change (N ≤ 2P is
/// small); no heap, no exceptions.
template <int N, typename Scalar, typename Rows, typename SolveG>
QpResult<N, Scalar> RefineWithConstraints(const Rows& rows, SolveG&& solve_g, Eigen::Matrix<Scalar, N, 1>* u) {
  QpResult<N, Scalar> result;
  if (rows.count == 0) return result;
  internal::DualWorkspace<Eigen::Matrix<Scalar, N, 1>, Eigen::Matrix<Scalar, N, N>> work;
  internal::RunDualActiveSet<Scalar>(rows, solve_g, N, 4 * Rows::kMaxRows + 2 * N, u, &work, &result);
  return result;
}

}  // namespace almmpc
