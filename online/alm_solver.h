// almmpc — Algorithm 1 of the paper (ALM iteration on the multiplier λ), faithful mode as
// docs/design.md §7 reads it, on the condensed system (36) with a fixed horizon.
#pragma once

#include <array>

#include "online/alm_core.h"
#include "online/cholesky.h"
#include "online/solver_result.h"

namespace almmpc {

/// The condensed kernel of RunAlmLoop for a fixed horizon P. In the eigen-coordinates of the
/// blocks of γ̄Q_w (β_j = v_jᵀ b_{block(j)}), b = Φx + FU reads β = s + RU with R_j = v_jᵀF_block and
/// s_j = v_jᵀ(Φx)_block, and ω(λ) is diagonal; blocks 0…P−1 share Q1's eigenvectors, so
///   Fᵀω(λ)F = Σ_g d_g(λ) M_g,  Fᵀω(λ)Φx = Σ_g d_g(λ) n_g,  M_g = Σ_{j∈g} R_jᵀR_j,  n_g = Σ_{j∈g} R_jᵀ s_j,
/// over six groups g (three directions of Q1, three of W), d_g = λh_g/(λ − h_g). M_g and n_g are
/// formed once per solve; an iteration costs six 2P×2P axpys, one Cholesky factorisation and a
/// 3(P+1)×2P product.
template <int P, typename Scalar>
class CondensedAlmKernel {
 public:
  static constexpr int kNu = kInputDim * P;
  static constexpr int kNc = kStateDim * (P + 1);
  static constexpr int kGroups = 2 * kStateDim;
  using System = StackedInputMatrix<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using Coordinates = Eigen::Matrix<Scalar, kNc, 1>;

  /// `constraints` (may be null): the input limits; (36) becomes a strictly convex QP in U, solved
  /// exactly by RefineWithConstraints on the same Cholesky factor.
  CondensedAlmKernel(const Prediction<P, Scalar>& prediction, const StackedState<P, Scalar>& phi_x,
                     const InputConstraints<P, Scalar>* constraints = nullptr)
      : q_(prediction.Q),
        lambda_low_(prediction.lambda_low),
        constraints_(constraints != nullptr && !constraints->Empty() ? constraints : nullptr) {
    for (int g = 0; g < kGroups; ++g) {
      m_[g].setZero();
      n_[g].setZero();
    }
    for (int b = 0; b <= P; ++b) {
      for (int i = 0; i < kStateDim; ++i) {
        const int j = kStateDim * b + i;
        const auto v = prediction.block_vectors[b].col(i);
        r_.row(j) = v.transpose() * prediction.F.template middleRows<kStateDim>(kStateDim * b);
        s_(j) = v.dot(phi_x.template segment<kStateDim>(kStateDim * b));
        h_(j) = prediction.block_values[b](i);
        const int g = (b < P) ? i : kStateDim + i;
        group_h_[g] = h_(j);
        m_[g].noalias() += r_.row(j).transpose() * r_.row(j);
        n_[g].noalias() += r_.row(j).transpose() * s_(j);
      }
    }
  }

  bool Factor(Scalar offset, Scalar diagonal) {
    const Scalar lambda = lambda_low_ + offset;
    factor_ = q_;
    factor_.diagonal().array() += diagonal;
    rhs_.setZero();
    for (int g = 0; g < kGroups; ++g) {
      const Scalar d = lambda * group_h_[g] / ((lambda_low_ - group_h_[g]) + offset);
      factor_.noalias() += d * m_[g];
      rhs_.noalias() += d * n_[g];
    }
    return internal::CholeskyInPlace(factor_);
  }
  bool Solve() {
    u_ = -rhs_;
    internal::CholeskySolveInPlace(factor_, u_);
    if (constraints_ != nullptr) {
      const QpResult<kNu, Scalar> qp = RefineWithConstraints<kNu, Scalar>(
          *constraints_, [&](Inputs& v) { internal::CholeskySolveInPlace(factor_, v); }, &u_);
      if (!QpSolved(qp.status)) return false;
    }
    beta_.noalias() = s_ + r_ * u_;
    return true;
  }
  std::uint8_t LimitsActive() const {
    return constraints_ != nullptr ? constraints_->ActiveFlags(u_) : std::uint8_t{kLimitNone};
  }
  Scalar InputSquaredNorm() const { return u_.squaredNorm(); }
  Scalar InputWeightCost() const { return u_.dot(q_ * u_); }
  Scalar StateCost(Scalar offset, Scalar* worst_case_squared) const {
    Scalar cost = 0;
    StateCosts(h_, beta_, kNc, lambda_low_, offset, &cost, worst_case_squared);
    return cost;
  }
  bool Finite() const { return internal::AllFinite(u_); }
  const Inputs& U() const { return u_; }

 private:
  System q_;
  Scalar lambda_low_;
  const InputConstraints<P, Scalar>* constraints_;
  Eigen::Matrix<Scalar, kNc, kNu> r_;
  Coordinates s_, h_, beta_;
  std::array<System, kGroups> m_;
  std::array<Inputs, kGroups> n_;
  std::array<Scalar, kGroups> group_h_{};
  Inputs rhs_, u_;
  System factor_;  ///< the (36) matrix, then its Cholesky factor (lower triangle)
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
