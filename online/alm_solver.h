// almmpc — Algorithm 1 of the paper (ALM iteration on the multiplier λ), faithful mode as
// docs/design.md §7 reads it, on the condensed system (36) with a fixed horizon.
#pragma once

#include <array>

#include "online/active_set_qp.h"
#include "online/alm_core.h"
#include "online/cholesky.h"
#include "online/solver_result.h"

namespace almmpc {

// The kernel's loops run over compile-time bounds of a few entries; unrolled, the compiler keeps
// the operands in registers and schedules the independent operations of an iteration together.
#if defined(__clang__)
#define ALMMPC_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define ALMMPC_UNROLL _Pragma("GCC unroll 16")
#else
#define ALMMPC_UNROLL
#endif

/// The condensed kernel of RunAlmLoop for a fixed horizon P. In the eigen-coordinates of the
/// blocks of γ̄Q_w (β_j = v_jᵀ b_{block(j)}), b = Φx + FU reads β = s + RU with R_j = v_jᵀF_block and
/// s_j = v_jᵀ(Φx)_block, and ω(λ) is diagonal; blocks 0…P−1 share Q1's eigenvectors, so
///   Fᵀω(λ)F = Σ_g d_g(λ) M_g,  Fᵀω(λ)Φx = Σ_g d_g(λ) n_g,  M_g = Σ_{j∈g} R_jᵀR_j,  n_g = Σ_{j∈g} R_jᵀ s_j,
/// over six groups g (three directions of Q1, three of W), with d_g = λ r_g and r_g = h_g/(λ − h_g).
///
/// Everything that does not depend on λ is formed once per solve, in the constructor. What an
/// iteration computes, and why it is no more (docs/performance.md, "The step"):
///   - six divisions r_g = h_g/((λ_low − h_g) + offset), shared by (36) and by the state costs (the
///     coordinates of a group share h_g, so the costs need no division of their own);
///   - the lower triangle of (36), P(2P+1) entries, as Q + diagonal·I + Σ_g d_g M_g summed
///     in a tree (three levels instead of a chain of six);
///   - an LDLᵀ factorisation with one reciprocal per pivot: no square roots, and the solve
///     multiplies instead of dividing (the latency of the loop is its chain of divisions);
///   - the block lower triangular F: block 0 is zero (x_0 = x), so its coordinates are s_j and their
///     squares are summed per group once; block b's rows touch u_0…u_{b−1} only, so the stage groups'
///     M_g, n_g live in the leading 2(P−1) inputs and β_j of block b costs 2b products;
///   - ‖U‖², UᵀQU from the lower triangle of Q, and the group sums Σ_{j∈g} β_j².
/// The arithmetic is Algorithm 1's; only its rounding differs from a plain Cholesky, and the
/// tests bound that difference by the rounding error of the plain form itself.
template <int P, typename Scalar>
class CondensedAlmKernel {
 public:
  static constexpr int kNu = kInputDim * P;
  static constexpr int kRows = kStateDim * P;  ///< coordinates of blocks 1…P (block 0 does not depend on U)
  static constexpr int kGroups = 2 * kStateDim;
  /// F is block lower triangular (x_b depends on u_0…u_{b−1}), so the stage groups (blocks 1…P−1)
  /// touch only the first 2(P−1) inputs: M_g and n_g of g < 3 vanish outside that leading block.
  static constexpr int kStageExtent = kInputDim * (P - 1);
  using Inputs = StackedInput<P, Scalar>;
  static_assert(kGroups == 6, "the tree sums below are written for six groups");

  /// `constraints` (may be null): the input limits; (36) becomes a strictly convex QP in U, solved
  /// exactly by RefineWithConstraints on the same factorisation.
  CondensedAlmKernel(const Prediction<P, Scalar>& prediction, const StackedState<P, Scalar>& phi_x,
                     const InputConstraints<P, Scalar>* constraints = nullptr)
      : lambda_low_(prediction.lambda_low),
        constraints_(constraints != nullptr && !constraints->Empty() ? constraints : nullptr) {
    for (int c = 0; c < kNu; ++c) {
      for (int r = c; r < kNu; ++r) q_[c][r] = prediction.Q(r, c);
    }
    for (int g = 0; g < kGroups; ++g) {
      for (int c = 0; c < kNu; ++c) {
        for (int r = 0; r < kNu; ++r) m_[g][c][r] = 0;
      }
      for (int k = 0; k < kNu; ++k) n_[g][k] = 0;
      fixed_squares_[g] = 0;
    }
    for (int b = 0; b <= P; ++b) {
      for (int i = 0; i < kStateDim; ++i) {
        const auto v = prediction.block_vectors[b].col(i);
        const int g = (b < P) ? i : kStateDim + i;
        group_h_[g] = prediction.block_values[b](i);
        const Scalar s = v.dot(phi_x.template segment<kStateDim>(kStateDim * b));
        if (b == 0) {  // F's block 0 is zero: β_j = s_j whatever U is
          fixed_squares_[g] += s * s;
          continue;
        }
        const int j = kStateDim * (b - 1) + i;
        const Eigen::Matrix<Scalar, 1, kNu> row =
            v.transpose() * prediction.F.template middleRows<kStateDim>(kStateDim * b);
        for (int k = 0; k < kNu; ++k) r_[j][k] = row(k);
        s_[j] = s;
        group_of_[j] = g;
        for (int c = 0; c < kNu; ++c) {
          for (int r = c; r < kNu; ++r) m_[g][c][r] += row(r) * row(c);
        }
        for (int k = 0; k < kNu; ++k) n_[g][k] += row(k) * s;
      }
    }
    for (int g = 0; g < kGroups; ++g) h_gap_[g] = lambda_low_ - group_h_[g];
  }

  bool Factor(Scalar offset, Scalar diagonal) {
    lambda_ = lambda_low_ + offset;
    Scalar d[kGroups];
    ALMMPC_UNROLL
    for (int g = 0; g < kGroups; ++g) {
      ratio_[g] = group_h_[g] / (h_gap_[g] + offset);
      d[g] = lambda_ * ratio_[g];
    }
    Scalar a[kNu][kNu];  // a[c][r], r ≥ c: column c of the lower triangle
    ALMMPC_UNROLL
    for (int c = 0; c < kNu; ++c) {
      ALMMPC_UNROLL
      for (int r = c; r < kNu; ++r) {
        const Scalar terminal = (d[3] * m_[3][c][r] + d[4] * m_[4][c][r]) + d[5] * m_[5][c][r];
        if (r < kStageExtent) {
          a[c][r] = (q_[c][r] + ((d[0] * m_[0][c][r] + d[1] * m_[1][c][r]) + d[2] * m_[2][c][r])) + terminal;
        } else {
          a[c][r] = q_[c][r] + terminal;
        }
      }
      a[c][c] += diagonal;
    }
    ALMMPC_UNROLL
    for (int k = 0; k < kNu; ++k) {
      const Scalar terminal = (d[3] * n_[3][k] + d[4] * n_[4][k]) + d[5] * n_[5][k];
      rhs_(k) = k < kStageExtent ? ((d[0] * n_[0][k] + d[1] * n_[1][k]) + d[2] * n_[2][k]) + terminal : terminal;
    }
    return FactorLdlt(a);
  }
  /// v ← (36)⁻¹ v with the last factorisation.
  void SolveInPlace(Inputs& v) const {
    ALMMPC_UNROLL
    for (int i = 1; i < kNu; ++i) {
      Scalar sum = v(i);
      ALMMPC_UNROLL
      for (int m = 0; m < i; ++m) sum -= l_[i][m] * v(m);
      v(i) = sum;
    }
    ALMMPC_UNROLL
    for (int i = 0; i < kNu; ++i) v(i) *= inverse_pivot_[i];
    ALMMPC_UNROLL
    for (int i = kNu - 2; i >= 0; --i) {
      Scalar sum = v(i);
      ALMMPC_UNROLL
      for (int m = i + 1; m < kNu; ++m) sum -= l_[m][i] * v(m);
      v(i) = sum;
    }
  }
  bool Solve() {
    u_ = -rhs_;
    SolveInPlace(u_);
    if (constraints_ != nullptr) {
      const QpResult<kNu, Scalar> qp = RefineWithConstraints<kNu, Scalar>(
          *constraints_, [&](Inputs& v) { SolveInPlace(v); }, &u_);
      if (!QpSolved(qp.status)) return false;
      active_count_ = qp.active_count;
      for (int k = 0; k < qp.active_count; ++k) active_[k] = qp.active[k];
    }
    ALMMPC_UNROLL
    for (int g = 0; g < kGroups; ++g) squares_[g] = fixed_squares_[g];
    ALMMPC_UNROLL
    for (int j = 0; j < kRows; ++j) {
      Scalar beta = s_[j];
      ALMMPC_UNROLL
      for (int k = 0; k < kInputDim * (j / kStateDim + 1); ++k) beta += r_[j][k] * u_(k);
      squares_[group_of_[j]] += beta * beta;
    }
    return true;
  }
  std::uint8_t LimitsActive() const {
    return constraints_ != nullptr ? constraints_->ActiveFlags(u_) : std::uint8_t{kLimitNone};
  }
  Scalar InputSquaredNorm() const { return u_.squaredNorm(); }
  Scalar InputWeightCost() const {
    Scalar diagonal = 0, off = 0;
    ALMMPC_UNROLL
    for (int c = 0; c < kNu; ++c) {
      diagonal += q_[c][c] * u_(c) * u_(c);
      ALMMPC_UNROLL
      for (int r = c + 1; r < kNu; ++r) off += q_[c][r] * u_(r) * u_(c);
    }
    return diagonal + Scalar(2) * off;
  }
  /// bᵀω(λ)b = λ Σ_g r_g Σ_{j∈g} β_j² and ‖Y‖² = Σ_g r_g² Σ_{j∈g} β_j² (StateCosts, grouped), at the
  /// offset of the last Factor (RunAlmLoop always passes that one).
  Scalar StateCost(Scalar /*offset*/, Scalar* worst_case_squared) const {
    Scalar cost = 0, y2 = 0;
    ALMMPC_UNROLL
    for (int g = 0; g < kGroups; ++g) {
      cost += ratio_[g] * squares_[g];
      y2 += ratio_[g] * ratio_[g] * squares_[g];
    }
    *worst_case_squared = y2;
    return lambda_ * cost;
  }
  bool Finite() const { return internal::AllFinite(u_); }
  const Inputs& U() const { return u_; }

  /// The second derivative of L(λ) (37) and the rate of ‖U‖², at the λ of the last
  /// Factor(offset, λf²) and Solve() (the exact U(λ) of (36) without the σc term; newton_solver.h).
  /// With ℓ(U, λ) = ‖U‖²_Q + λf²‖U‖² + Σ_j λr_jβ_j², r_j = h_j/(λ − h_j), L(λ) = min_U ℓ over the
  /// rows, and by the envelope theorem (docs/controller.md, "The exact multiplier"):
  ///   L'(λ) = f²‖U‖² − ‖Y‖²,  dU/dλ = −Z(ZᵀMZ)⁻¹Zᵀg,  g = f²U − Σ_j r_j²β_j R_jᵀ,
  ///   L''(λ) = 2[Σ_j r_j²β_j²/(λ − h_j) − gᵀZ(ZᵀMZ)⁻¹Zᵀg],  d‖U‖²/dλ = 2Uᵀ dU/dλ (and dU/dλ itself),
  /// M the matrix of (36) and Z a basis of the null space of the QP's active rows (held with
  /// equality for λ near this one: the active set is locally constant). Z(ZᵀMZ)⁻¹Zᵀ is formed as
  /// M⁻¹ − M⁻¹Cᵀ(CM⁻¹Cᵀ)⁻¹CM⁻¹ with C the active rows. False if that small system is singular.
  bool Derivatives(Scalar f2, Scalar offset, Scalar* curvature, Scalar* input_norm_rate,
                   Inputs* input_rate = nullptr) const {
    Inputs g = f2 * u_;
    Scalar pole_terms = 0;
    ALMMPC_UNROLL
    for (int gr = 0; gr < kGroups; ++gr) pole_terms += ratio_[gr] * ratio_[gr] * squares_[gr] / (h_gap_[gr] + offset);
    ALMMPC_UNROLL
    for (int j = 0; j < kRows; ++j) {
      const int extent = kInputDim * (j / kStateDim + 1);
      Scalar beta = s_[j];
      for (int k = 0; k < extent; ++k) beta += r_[j][k] * u_(k);
      const Scalar ratio = ratio_[group_of_[j]];
      const Scalar weight = ratio * ratio * beta;
      for (int k = 0; k < extent; ++k) g(k) -= weight * r_[j][k];
    }
    Inputs z = g;
    SolveInPlace(z);
    if (active_count_ > 0 && constraints_ != nullptr) {
      Eigen::Matrix<Scalar, kNu, kNu> w;  // column k: M⁻¹c_k
      Eigen::Matrix<Scalar, kNu, kNu> s;  // C M⁻¹ Cᵀ
      Inputs r = Inputs::Zero();
      const int q = active_count_;
      for (int k = 0; k < q; ++k) {
        Inputs c = Inputs::Zero();
        constraints_->AddRow(active_[k], Scalar(1), c);
        SolveInPlace(c);
        w.col(k) = c;
      }
      for (int k = 0; k < q; ++k) r(k) = constraints_->Apply(active_[k], z);
      if (!internal::FactorActiveSchur(*constraints_, active_, q, w, &s)) return false;
      internal::CholeskySolveInPlace(s, r, q);
      for (int k = 0; k < q; ++k) z.noalias() -= r(k) * w.col(k);
    }
    *curvature = Scalar(2) * (pole_terms - g.dot(z));
    *input_norm_rate = Scalar(-2) * u_.dot(z);
    if (input_rate != nullptr) *input_rate = -z;
    return std::isfinite(*curvature) && std::isfinite(*input_norm_rate);
  }
  /// bᵀΛ² b summed over every coordinate at U = 0 (‖γ̄Q_w Φx‖²) and ‖FᵀΛΦx‖² in the kernel's
  /// coordinates: the two terms of the λ → ∞ slope λ²L'(λ) → ‖FᵀγQ_wΦx‖²/f² − ‖γ̄Q_wΦx‖²
  /// (newton_solver.h).
  void AsymptoticTerms(Scalar* state_term, Scalar* input_term) const {
    Scalar state = 0;
    for (int gr = 0; gr < kGroups; ++gr) state += group_h_[gr] * group_h_[gr] * fixed_squares_[gr];
    Inputs n = Inputs::Zero();
    for (int j = 0; j < kRows; ++j) {
      const Scalar h = group_h_[group_of_[j]];
      state += h * h * s_[j] * s_[j];
      for (int k = 0; k < kNu; ++k) n(k) += r_[j][k] * h * s_[j];
    }
    *state_term = state;
    *input_term = n.squaredNorm();
  }

 private:
  /// a = L D Lᵀ (L unit lower, D > 0), left-looking; false if a pivot is not positive and finite
  /// (the (36) matrix is not numerically positive definite; the same test as a Cholesky's).
  bool FactorLdlt(const Scalar (&a)[kNu][kNu]) {
    Scalar c[kNu][kNu];  // c[i][m] = l_im d_m, the unscaled column entries
    ALMMPC_UNROLL
    for (int k = 0; k < kNu; ++k) {
      Scalar pivot = a[k][k];
      ALMMPC_UNROLL
      for (int m = 0; m < k; ++m) pivot -= c[k][m] * l_[k][m];
      if (!(pivot > Scalar(0)) || !std::isfinite(pivot)) return false;
      const Scalar inverse = Scalar(1) / pivot;
      inverse_pivot_[k] = inverse;
      ALMMPC_UNROLL
      for (int i = k + 1; i < kNu; ++i) {
        Scalar sum = a[k][i];
        ALMMPC_UNROLL
        for (int m = 0; m < k; ++m) sum -= c[i][m] * l_[k][m];
        c[i][k] = sum;
        l_[i][k] = sum * inverse;
      }
    }
    return true;
  }

  Scalar lambda_low_;
  const InputConstraints<P, Scalar>* constraints_;
  // Lower triangles stored by column, [c][r] with r ≥ c (the rest unused).
  Scalar q_[kNu][kNu]{};
  Scalar m_[kGroups][kNu][kNu];
  Scalar n_[kGroups][kNu];
  Scalar group_h_[kGroups]{}, h_gap_[kGroups]{}, fixed_squares_[kGroups]{};
  Scalar r_[kRows][kNu]{};
  Scalar s_[kRows]{};
  int group_of_[kRows]{};
  // Per iteration.
  Scalar lambda_{0};
  Scalar ratio_[kGroups]{}, squares_[kGroups]{};
  Scalar l_[kNu][kNu]{};  ///< strict lower triangle of L
  Scalar inverse_pivot_[kNu]{};
  Inputs rhs_ = Inputs::Zero(), u_ = Inputs::Zero();
  int active_count_{0};  ///< the QP's active rows at the last Solve (with constraints)
  int active_[kNu]{};
};

/// Algorithm 1 (RunAlmLoop, alm_core.h) on the condensed system (36) with horizon P.
/// The loop is not scale-invariant (η and the λ step are absolute), so it runs on the raw x.
/// `cost` = L_h + (1−γ̄)‖Φx‖²_{Q_w}; `lambda` = λ_h; `iterations` = h.
/// With `constraints` every iteration's (36) is the QP min ½UᵀMU + rhsᵀU over the limits; the λ
/// update is unchanged (dL/dλ = −c(Y) still holds at the constrained U: the rows do not depend on λ).
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveAlm(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                 const AlmOptions<Scalar>& options = {},
                                 const InputConstraints<P, Scalar>* constraints = nullptr) {
  SolverResult<P, Scalar> result;
  if (!prediction.valid || !internal::AllFinite(x) || !options.IsValid()) return result;
  result.lambda = prediction.lambda_low * (Scalar(1) + options.lambda_start_offset);
  const bool limited = constraints != nullptr && !constraints->Empty();
  if (x.isZero(Scalar(0)) && (!limited || constraints->AdmitsZero())) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  const StackedState<P, Scalar> phi_x = prediction.Phi * x;
  CondensedAlmKernel<P, Scalar> kernel(prediction, phi_x, constraints);
  const AlmLoopResult<Scalar> loop = RunAlmLoop(kernel, prediction.lambda_low, prediction.f, options);
  if (loop.iterations > 0) {
    result.U = kernel.U();
    result.u = result.U.template head<kInputDim>();
  }
  result.lambda = loop.lambda;
  result.cost = loop.cost + (Scalar(1) - prediction.gamma_bar) * prediction.QwNormSquared(phi_x);
  result.iterations = loop.iterations;
  result.status = loop.status;
  result.clamped = loop.clamped;
  if (loop.iterations > 0) result.limits_active = kernel.LimitsActive();
  return result;
}

}  // namespace almmpc
