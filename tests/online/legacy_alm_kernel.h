// almmpc tests — the condensed ALM kernel as it was before the iteration was restructured for
// speed (issue 14), kept verbatim (renamed) as the reference that the current kernel
// (online/alm_solver.h) is checked against: full 2P×2P group axpys, an in-place Cholesky
// factorisation with divisions, the 3(P+1)×2P product for β and one division per coordinate in
// the state costs. Test code only; it is not part of the library.
#pragma once

#include <array>

#include "online/alm_core.h"
#include "online/cholesky.h"
#include "online/solver_result.h"

namespace almmpc::test {

template <int P, typename Scalar>
class LegacyCondensedAlmKernel {
 public:
  static constexpr int kNu = kInputDim * P;
  static constexpr int kNc = kStateDim * (P + 1);
  static constexpr int kGroups = 2 * kStateDim;
  using System = StackedInputMatrix<P, Scalar>;
  using Inputs = StackedInput<P, Scalar>;
  using Coordinates = Eigen::Matrix<Scalar, kNc, 1>;

  /// `constraints` (may be null): the input limits; (36) becomes a strictly convex QP in U, solved
  /// exactly by RefineWithConstraints on the same Cholesky factor.
  LegacyCondensedAlmKernel(const Prediction<P, Scalar>& prediction, const StackedState<P, Scalar>& phi_x,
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

}  // namespace almmpc::test
