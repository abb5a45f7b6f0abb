// almmpc — stacked prediction matrices of (18) and the robust weight ω(λ) of (33)–(35).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "online/model.h"
#include "online/small_eigen.h"

namespace almmpc {

inline constexpr int kStateDim = 3;
inline constexpr int kInputDim = 2;

/// Stacked predicted states X = [x(k|k); …; x(k+P|k)]: 3(P+1)×1.
template <int P, typename Scalar>
using StackedState = Eigen::Matrix<Scalar, kStateDim*(P + 1), 1>;
/// Stacked inputs U = [u(k|k); …; u(k+P−1|k)] of (18): 2P×1.
template <int P, typename Scalar>
using StackedInput = Eigen::Matrix<Scalar, kInputDim * P, 1>;
/// 3(P+1)×3(P+1), e.g. Q_w and ω(λ).
template <int P, typename Scalar>
using StackedStateMatrix = Eigen::Matrix<Scalar, kStateDim*(P + 1), kStateDim*(P + 1)>;
/// 2P×2P, e.g. Q and the system matrix of (36).
template <int P, typename Scalar>
using StackedInputMatrix = Eigen::Matrix<Scalar, kInputDim * P, kInputDim * P>;
/// 2×2 input weight, e.g. Q2.
template <typename Scalar>
using InputWeight = Eigen::Matrix<Scalar, kInputDim, kInputDim>;

/// Everything besides A_k and B_k that the min-max problem (27) depends on.
template <typename Scalar>
struct PredictionWeights {
  StateMatrix<Scalar> Q1 = StateMatrix<Scalar>::Identity() * Scalar(2);     ///< stage state weight (3×3).
  InputWeight<Scalar> Q2 = InputWeight<Scalar>::Identity() * Scalar(0.05);  ///< stage input weight (2×2).
  StateMatrix<Scalar> W = StateMatrix<Scalar>::Identity();  ///< terminal weight W = W̄⁻¹ of (19) (3×3).
  Scalar gamma_bar{0.9};  ///< γ̄ = E{γ(k)}, probability of a successful measurement.
  Scalar error_bound{1};  ///< Δ_u, quantization error bound of (5).
  Scalar range{10};       ///< M_u, quantization range of (5)–(6).
  Scalar alpha_u{0.5};    ///< α_u of (15), 0 < α_u < 1.
  /// The quantisation error the min-max guards against: false (the paper's (26)), every input of
  /// U quantised, ‖FÛ‖ ≤ g‖F‖₂‖U‖, so f = g‖F‖₂; true, only the transmitted first input u(k|k),
  /// ‖F_0 û_0‖ ≤ g‖F_0‖₂‖u_0‖ ≤ g‖F_0‖₂‖U‖ with F_0 = F's first block column, so f = g‖F_0‖₂.
  /// Both bound the perturbation they model; the first is what a receding horizon transmits and
  /// grows far more slowly with P (docs/tracking.md "Preview").
  bool first_input_only{false};
};

/// The data of the min-max problem (27) at one operating point, eq. (18):
///   Φ = [I; A; A²; …; A^P] (3(P+1)×3),
///   F (3(P+1)×2P) block lower triangular, first block row zero, block (i, j) = A^{i−1−j} B for i > j,
///   Q_w = diag(Q1, …, Q1 (P times), W), Q = diag(Q2, …, Q2 (P times)),
///   g = Δ_u / (√α_u M_u) (the gain of (16)), f = g ‖F‖₂ (26; docs/design.md §3: the paper misprints
///   √(α_u M_u)), λ_low = γ̄ ‖Q_w‖ (the lower end of (37)).
/// The per-block eigen-decompositions of γ̄Q_w are kept so that ω(λ) is evaluated block by block in
/// closed form, with the shifts λ − h computed as (λ_low − h) + t from the offset t = λ − λ_low
/// (no cancellation near λ_low).
template <int P, typename Scalar>
struct Prediction {
  static_assert(P >= 1, "the horizon P must be at least 1");
  static constexpr int kNx = kStateDim * (P + 1);
  static constexpr int kNu = kInputDim * P;
  using StateStack = StackedState<P, Scalar>;
  using InputStack = StackedInput<P, Scalar>;

  Eigen::Matrix<Scalar, kNx, kStateDim> Phi = Eigen::Matrix<Scalar, kNx, kStateDim>::Zero();
  Eigen::Matrix<Scalar, kNx, kNu> F = Eigen::Matrix<Scalar, kNx, kNu>::Zero();
  StackedStateMatrix<P, Scalar> Qw = StackedStateMatrix<P, Scalar>::Zero();
  StackedInputMatrix<P, Scalar> Q = StackedInputMatrix<P, Scalar>::Zero();
  /// Eigenvectors (columns) and eigenvalues h ≥ 0 of block b of γ̄Q_w (b = 0…P).
  std::array<StateMatrix<Scalar>, P + 1> block_vectors{};
  std::array<StateVector<Scalar>, P + 1> block_values{};
  Scalar gamma_bar{0};
  Scalar norm_F{0};      ///< ‖F‖₂, largest singular value.
  Scalar g{0};           ///< Δ_u / (√α_u M_u), eq. (16).
  Scalar f{0};           ///< Δ_u ‖F‖₂ / (√α_u M_u), eq. (26) corrected (‖F_0‖₂ with first_input_only).
  Scalar lambda_low{0};  ///< γ̄ ‖Q_w‖.
  bool valid{false};     ///< false if an input was non-finite or a weight not positive (semi)definite.

  /// ω(λ) v for λ = λ_low + offset, offset > 0, eq. (35) corrected (docs/design.md §6):
  ///   ω(λ) = γ̄Q_w + γ̄Q_w (λI − γ̄Q_w)⁻¹ γ̄Q_w, block by block λH_b(λI − H_b)⁻¹ with H_b = γ̄·block b.
  StateStack ApplyOmegaAtOffset(Scalar offset, const StateStack& v) const {
    return ApplyBlockFunction(offset, v, [](Scalar lambda, Scalar shift, Scalar h) { return lambda * h / shift; });
  }
  /// Y = (λI − γ̄Q_w)⁻¹ γ̄Q_w v for λ = λ_low + offset: the worst-case perturbation of (33) for b = v.
  StateStack WorstCaseYAtOffset(Scalar offset, const StateStack& v) const {
    return ApplyBlockFunction(offset, v, [](Scalar, Scalar shift, Scalar h) { return h / shift; });
  }
  /// ω(λ) as a matrix (3(P+1)×3(P+1), block diagonal), for λ = λ_low + offset.
  StackedStateMatrix<P, Scalar> OmegaAtOffset(Scalar offset) const {
    StackedStateMatrix<P, Scalar> omega = StackedStateMatrix<P, Scalar>::Zero();
    for (int b = 0; b <= P; ++b) {
      StateVector<Scalar> d;
      for (int i = 0; i < kStateDim; ++i) {
        const Scalar h = block_values[b](i);
        d(i) = (lambda_low + offset) * h / ((lambda_low - h) + offset);
      }
      omega.template block<kStateDim, kStateDim>(kStateDim * b, kStateDim * b) =
          block_vectors[b] * d.asDiagonal() * block_vectors[b].transpose();
    }
    return omega;
  }
  /// ω(λ) for λ > λ_low.
  StackedStateMatrix<P, Scalar> Omega(Scalar lambda) const { return OmegaAtOffset(lambda - lambda_low); }

  /// ‖v‖²_{Q_w}.
  Scalar QwNormSquared(const StateStack& v) const { return v.dot(Qw * v); }

 private:
  template <typename Function>
  StateStack ApplyBlockFunction(Scalar offset, const StateStack& v, const Function& function) const {
    StateStack out;
    const Scalar lambda = lambda_low + offset;
    for (int b = 0; b <= P; ++b) {
      StateVector<Scalar> coordinates = block_vectors[b].transpose() * v.template segment<kStateDim>(kStateDim * b);
      for (int i = 0; i < kStateDim; ++i) {
        const Scalar h = block_values[b](i);
        coordinates(i) *= function(lambda, (lambda_low - h) + offset, h);
      }
      out.template segment<kStateDim>(kStateDim * b) = block_vectors[b] * coordinates;
    }
    return out;
  }
};

namespace internal {

/// ‖v‖ computed without overflow for huge entries (scaled by the largest magnitude).
template <typename Vector>
typename Vector::Scalar SafeNorm(const Vector& v) {
  using Scalar = typename Vector::Scalar;
  const Scalar largest = v.cwiseAbs().maxCoeff();
  if (!(largest > Scalar(0)) || !std::isfinite(largest)) return largest;
  return largest * (v / largest).norm();
}

/// True if every input of (27) is finite and γ̄ ∈ (0, 1], α_u ∈ (0, 1), Δ_u ≥ 0, M_u > 0.
template <typename Scalar>
bool InputsUsable(const StateMatrix<Scalar>& A, const InputMatrix<Scalar>& B,
                  const PredictionWeights<Scalar>& weights) {
  const bool scalars_ok = std::isfinite(weights.gamma_bar) && weights.gamma_bar > Scalar(0) &&
                          weights.gamma_bar <= Scalar(1) && std::isfinite(weights.alpha_u) &&
                          weights.alpha_u > Scalar(0) && weights.alpha_u < Scalar(1) &&
                          std::isfinite(weights.error_bound) && weights.error_bound >= Scalar(0) &&
                          std::isfinite(weights.range) && weights.range > Scalar(0);
  return scalars_ok && AllFinite(A) && AllFinite(B) && AllFinite(weights.Q1) && AllFinite(weights.Q2) &&
         AllFinite(weights.W);
}

/// Eigen-decomposition of γ̄·(symmetric 3×3 weight): eigenvectors (columns) and eigenvalues ≥ 0.
/// Negative rounding noise of a semidefinite weight is clipped to 0; returns false if an
/// eigenvalue is clearly negative (the weight is not positive semidefinite).
template <typename Scalar>
bool DecomposeBlock(const StateMatrix<Scalar>& symmetric, Scalar gamma_bar, StateMatrix<Scalar>* vectors,
                    StateVector<Scalar>* values) {
  DecomposeSymmetric3(symmetric, vectors, values);
  *values *= gamma_bar;
  const Scalar scale = values->cwiseAbs().maxCoeff();
  bool psd = true;
  for (int i = 0; i < kStateDim; ++i) {
    if ((*values)(i) < Scalar(0)) {
      if ((*values)(i) < -Scalar(64) * std::numeric_limits<Scalar>::epsilon() * scale) psd = false;
      (*values)(i) = Scalar(0);
    }
  }
  return psd;
}

}  // namespace internal

namespace internal {

/// ‖F_0‖₂ from the 2×2 Gram matrix F_0ᵀF_0 (symmetric, positive semidefinite): the square root of
/// its largest eigenvalue, in closed form (0 when that is not positive).
template <typename Scalar>
Scalar NormFromGram2x2(const InputWeight<Scalar>& g0) {
  using std::sqrt;
  const Scalar half_trace = Scalar(0.5) * (g0(0, 0) + g0(1, 1));
  const Scalar half_gap = Scalar(0.5) * (g0(0, 0) - g0(1, 1));
  const Scalar largest = half_trace + sqrt(half_gap * half_gap + g0(0, 1) * g0(1, 0));
  return largest > Scalar(0) ? sqrt(largest) : Scalar(0);
}

/// Q_w, Q, their eigen-decompositions, ‖F‖₂, f and λ_low of a prediction whose Φ and F are set
/// (MakePrediction of the held operating point and of the stages along the path).
template <int P, typename Scalar>
void CompletePrediction(const PredictionWeights<Scalar>& weights, Prediction<P, Scalar>* out) {
  using std::sqrt;
  constexpr int kNu = Prediction<P, Scalar>::kNu;
  Prediction<P, Scalar>& p = *out;
  p.gamma_bar = weights.gamma_bar;
  // Q_w and Q; symmetrised so that the eigen-decompositions see symmetric data.
  const StateMatrix<Scalar> q1 = Scalar(0.5) * (weights.Q1 + weights.Q1.transpose());
  const StateMatrix<Scalar> w = Scalar(0.5) * (weights.W + weights.W.transpose());
  const InputWeight<Scalar> q2 = Scalar(0.5) * (weights.Q2 + weights.Q2.transpose());
  for (int i = 0; i <= P; ++i)
    p.Qw.template block<kStateDim, kStateDim>(kStateDim * i, kStateDim * i) = (i < P) ? q1 : w;
  for (int i = 0; i < P; ++i) p.Q.template block<kInputDim, kInputDim>(kInputDim * i, kInputDim * i) = q2;
  Eigen::LLT<InputWeight<Scalar>> q2_llt(q2);
  if (q2_llt.info() != Eigen::Success) return;
  // Blocks of γ̄Q_w, eigen-decomposed once; ‖Q_w‖ = max over blocks.
  StateMatrix<Scalar> q1_vectors, w_vectors;
  StateVector<Scalar> q1_values, w_values;
  const bool q1_psd = internal::DecomposeBlock(q1, weights.gamma_bar, &q1_vectors, &q1_values);
  const bool w_psd = internal::DecomposeBlock(w, weights.gamma_bar, &w_vectors, &w_values);
  const bool psd = q1_psd && w_psd;
  for (int b = 0; b <= P; ++b) {
    p.block_vectors[b] = (b < P) ? q1_vectors : w_vectors;
    p.block_values[b] = (b < P) ? q1_values : w_values;
  }
  const Scalar largest = std::max(q1_values.maxCoeff(), w_values.maxCoeff());
  if (!psd || !(largest > Scalar(0))) return;
  p.lambda_low = largest;
  // ‖F‖₂ = √(largest eigenvalue of FᵀF), by Laguerre's method (small_eigen.h).
  const Eigen::Matrix<Scalar, kNu, kNu> ftf = p.F.transpose() * p.F;
  const Scalar ftf_max = LargestEigenvalue<kNu, Scalar>(ftf);
  // NaN (FᵀF overflowed) stays NaN, so that `valid` is false.
  p.norm_F = ftf_max > Scalar(0) ? sqrt(ftf_max) : (std::isnan(ftf_max) ? ftf_max : Scalar(0));
  p.g = weights.error_bound / (sqrt(weights.alpha_u) * weights.range);
  p.f = p.g * p.norm_F;
  if (weights.first_input_only) {
    // ‖F_0‖₂ of the 3(P+1)×2 first block column.
    const InputWeight<Scalar> g0 = p.F.template leftCols<kInputDim>().transpose() * p.F.template leftCols<kInputDim>();
    p.f = p.g * NormFromGram2x2(g0);
  }
  p.valid = std::isfinite(p.f) && std::isfinite(p.lambda_low) && internal::AllFinite(p.F);
}

}  // namespace internal

/// Builds Φ, F, Q_w, Q, ‖F‖₂, f and λ_low of (18), (26), (37) from A_k, B_k (4) and the weights.
/// Never throws; `valid` is false if an input is non-finite, γ̄ ∉ (0, 1], α_u ∉ (0, 1), Δ_u < 0,
/// M_u ≤ 0, Q2 is not positive definite, Q1 or W not positive semidefinite, or Q1 = W = 0.
template <int P, typename Scalar>
Prediction<P, Scalar> MakePrediction(const StateMatrix<Scalar>& A, const InputMatrix<Scalar>& B,
                                     const PredictionWeights<Scalar>& weights) {
  Prediction<P, Scalar> p;
  if (!internal::InputsUsable(A, B, weights)) return p;
  // Φ and F of (18).
  StateMatrix<Scalar> power = StateMatrix<Scalar>::Identity();  // A^i
  std::array<StateMatrix<Scalar>, P + 1> powers{};
  for (int i = 0; i <= P; ++i) {
    powers[i] = power;
    p.Phi.template block<kStateDim, kStateDim>(kStateDim * i, 0) = power;
    power = A * power;
  }
  for (int i = 1; i <= P; ++i)
    for (int j = 0; j < i; ++j)
      p.F.template block<kStateDim, kInputDim>(kStateDim * i, kInputDim * j) = powers[i - 1 - j] * B;
  internal::CompletePrediction(weights, &p);
  return p;
}

/// A_i and B_i of every stage i = 0…P−1 of a prediction along the path (preview): the error model
/// (4) at the reference's own sample k+i, x(k+i+1) = A_i x(k+i) + B_i u(k+i).
template <int P, typename Scalar>
struct StageModels {
  std::array<StateMatrix<Scalar>, P> A{};
  std::array<InputMatrix<Scalar>, P> B{};
};

/// The prediction (18) along the path (linear time-varying): Φ = [I; A_0; A_1A_0; …; A_{P−1}⋯A_0],
/// F block (i, j) = A_{i−1}⋯A_{j+1}B_j for i > j (B_j when i = j + 1), the weights as MakePrediction.
/// With every stage equal it is the held prediction (18) up to the rounding of the products' order.
/// Never throws; `valid` false under the conditions of MakePrediction, for any stage.
template <int P, typename Scalar>
Prediction<P, Scalar> MakePrediction(const StageModels<P, Scalar>& stages, const PredictionWeights<Scalar>& weights) {
  Prediction<P, Scalar> p;
  for (int i = 0; i < P; ++i)
    if (!internal::InputsUsable(stages.A[i], stages.B[i], weights)) return p;
  StateMatrix<Scalar> chain = StateMatrix<Scalar>::Identity();  // A_{i−1}⋯A_0
  p.Phi.template block<kStateDim, kStateDim>(0, 0) = chain;
  for (int i = 0; i < P; ++i) {
    chain = stages.A[i] * chain;
    p.Phi.template block<kStateDim, kStateDim>(kStateDim * (i + 1), 0) = chain;
  }
  for (int j = 0; j < P; ++j) {  // block column j: B_j at row j + 1, then A_i times the row above
    InputMatrix<Scalar> column = stages.B[j];
    p.F.template block<kStateDim, kInputDim>(kStateDim * (j + 1), kInputDim * j) = column;
    for (int i = j + 1; i < P; ++i) {
      column = stages.A[i] * column;
      p.F.template block<kStateDim, kInputDim>(kStateDim * (i + 1), kInputDim * j) = column;
    }
  }
  internal::CompletePrediction(weights, &p);
  return p;
}

}  // namespace almmpc
