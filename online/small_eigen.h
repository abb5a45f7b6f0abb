// almmpc — symmetric eigenproblems of the step's fixed small sizes, faster than Eigen's general
// iterative solver and checked against it (tests/online/small_eigen_test.cpp):
//   - LargestEigenvalue: the largest eigenvalue of a symmetric N×N matrix by Laguerre's method
//     (‖F‖₂² = λ_max(FᵀF) of (26) at every step);
//   - DecomposeSymmetric3: the eigen-decomposition of a symmetric 3×3 matrix (the blocks Q1 and W
//     of Q_w), without iteration when the matrix is diagonal.
// Both never allocate; each falls back to Eigen's SelfAdjointEigenSolver.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace almmpc {
namespace internal {

/// LDLᵀ of a symmetric N×N matrix (L unit lower triangular): writes L and the reciprocal pivots
/// 1/d; false unless every pivot is positive and finite (numerically positive definite).
template <int N, typename Scalar>
bool FactorLdlt(const Eigen::Matrix<Scalar, N, N>& s, Eigen::Matrix<Scalar, N, N>* l,
                Eigen::Matrix<Scalar, N, 1>* inverse_pivots) {
  Eigen::Matrix<Scalar, N, 1> d;
  l->setIdentity();
  for (int j = 0; j < N; ++j) {
    Scalar dj = s(j, j);
    for (int k = 0; k < j; ++k) dj -= (*l)(j, k) * (*l)(j, k) * d(k);
    if (!(dj > Scalar(0)) || !std::isfinite(dj)) return false;
    d(j) = dj;
    const Scalar inv = Scalar(1) / dj;
    (*inverse_pivots)(j) = inv;
    for (int i = j + 1; i < N; ++i) {
      Scalar v = s(i, j);
      for (int k = 0; k < j; ++k) v -= (*l)(i, k) * (*l)(j, k) * d(k);
      (*l)(i, j) = v * inv;
    }
  }
  return true;
}

}  // namespace internal

/// Evaluations of LargestEigenvalue past which it hands over to Eigen's solver. Laguerre's method
/// converges cubically to a simple largest eigenvalue and linearly (ratio ≈ 0.27 at N = 4) to a
/// double one: 48 covers a double eigenvalue from the Gershgorin bound in double precision.
inline constexpr int kLaguerreMaxIterations = 48;

/// The largest eigenvalue of the symmetric matrix `m` (symmetry is not checked: the factorisation
/// reads the lower triangle), by Laguerre's method on det(λI − m):
///   with R = (λI − m)⁻¹, G = tr R = Σ 1/(λ − λ_i), H = tr R² = Σ 1/(λ − λ_i)²,
///   λ ← λ − N / (G + √((N − 1)(N H − G²))).
/// Started at the smaller of the Gershgorin bound max_i Σ_j |m_ij| and ‖m‖_F (each above every
/// eigenvalue), the iterates of a
/// real-rooted polynomial decrease monotonically to its largest root, never below it, so every
/// iterate at which λI − m factors is an upper bound; the iteration stops when the step is below
/// 4ε times the starting bound (≥ ‖m‖₂: an eigenvalue is accurate to ε‖m‖, not to ε|λ|) or λI − m
/// no longer factors (λ within rounding of λ_max). The result is accurate to a few
/// ε·‖m‖, as an eigenvalue of a symmetric matrix can be. A cluster of eigenvalues is reached in one
/// step from far (the step is exact for an N-fold root). Falls back to Eigen's solver past
/// kLaguerreMaxIterations or if the bound does not factor; `*iterations` (optional) receives the
/// number of factorisations, or −1 on the fallback. Non-finite input gives NaN.
template <int N, typename Scalar>
Scalar LargestEigenvalue(const Eigen::Matrix<Scalar, N, N>& m, int* iterations = nullptr) {
  using std::abs;
  using std::sqrt;
  using Matrix = Eigen::Matrix<Scalar, N, N>;
  constexpr Scalar kEps = std::numeric_limits<Scalar>::epsilon();
  // Two bounds on |λ| of a symmetric matrix: Gershgorin's largest absolute row sum, and ‖m‖_F
  // (close to λ_max when one eigenvalue dominates, as in FᵀF).
  Scalar bound = Scalar(0);
  for (int i = 0; i < N; ++i) {
    Scalar row = Scalar(0);
    for (int j = 0; j < N; ++j) row += abs(m(i, j));
    bound = row > bound ? row : bound;
  }
  const Scalar frobenius = m.norm();
  bound = frobenius < bound ? frobenius : bound;
  if (!std::isfinite(bound)) {
    if (iterations != nullptr) *iterations = 0;
    return std::numeric_limits<Scalar>::quiet_NaN();
  }
  if (bound == Scalar(0)) {
    if (iterations != nullptr) *iterations = 0;
    return Scalar(0);
  }
  // Strictly above the bound, so that λI − m is positive definite even at equality.
  Scalar lambda = bound * (Scalar(1) + Scalar(4 * N) * kEps) + std::numeric_limits<Scalar>::min();
  Matrix l, shifted, x, r;
  Eigen::Matrix<Scalar, N, 1> inverse_pivots;
  for (int it = 1; it <= kLaguerreMaxIterations; ++it) {
    shifted = -m;
    shifted.diagonal().array() += lambda;
    if (!internal::FactorLdlt<N, Scalar>(shifted, &l, &inverse_pivots)) {
      if (it == 1) break;  // the bound itself did not factor: rounding far beyond the model
      if (iterations != nullptr) *iterations = it;
      return lambda;  // within rounding of λ_max: Laguerre's iterates do not overshoot
    }
    // X = L⁻¹ (unit lower triangular) by forward substitution; R = Xᵀ D⁻¹ X.
    x.setIdentity();
    for (int j = 0; j < N; ++j)
      for (int i = j + 1; i < N; ++i) {
        Scalar v = Scalar(0);
        for (int k = j; k < i; ++k) v -= l(i, k) * x(k, j);
        x(i, j) = v;
      }
    r.noalias() = x.transpose() * inverse_pivots.asDiagonal() * x;
    const Scalar g = r.trace();        // tr R
    const Scalar h = r.squaredNorm();  // tr R² = ‖R‖²_F (R symmetric)
    const Scalar disc = Scalar(N - 1) * (Scalar(N) * h - g * g);
    const Scalar step = Scalar(N) / (g + sqrt(disc > Scalar(0) ? disc : Scalar(0)));
    if (!std::isfinite(step)) break;
    lambda -= step;
    if (step <= Scalar(4) * kEps * bound) {
      if (iterations != nullptr) *iterations = it;
      return lambda;
    }
  }
  if (iterations != nullptr) *iterations = -1;
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(m, Eigen::EigenvaluesOnly);
  return eigen.eigenvalues()(N - 1);
}

/// Eigen-decomposition of the symmetric 3×3 matrix `s`: s = V diag(d) Vᵀ with V orthogonal. A
/// diagonal s (the stage weight Q1 of every shipped config) gives V = I and d = diag(s) exactly,
/// without an iteration; any other s goes to Eigen's iterative solver (its closed form,
/// computeDirect, loses up to 1e-8 on clustered eigenvalues). Eigenvalues are not sorted.
template <typename Scalar>
void DecomposeSymmetric3(const Eigen::Matrix<Scalar, 3, 3>& s, Eigen::Matrix<Scalar, 3, 3>* vectors,
                         Eigen::Matrix<Scalar, 3, 1>* values) {
  if (s(1, 0) == Scalar(0) && s(2, 0) == Scalar(0) && s(2, 1) == Scalar(0) && s(0, 1) == Scalar(0) &&
      s(0, 2) == Scalar(0) && s(1, 2) == Scalar(0)) {
    vectors->setIdentity();
    *values = s.diagonal();
    return;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<Scalar, 3, 3>> eigen(s);
  *vectors = eigen.eigenvectors();
  *values = eigen.eigenvalues();
}

}  // namespace almmpc
