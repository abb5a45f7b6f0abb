// almmpc — the uniform static quantizer (5)–(6), the dynamic quantizer (7), (15)–(16) and the
// paper's synthetic quantization error of Section 4.
#pragma once

#include <cmath>

#include <Eigen/Core>

#include "online/model.h"

namespace almmpc {

template <typename Scalar>
struct QuantizedScalar {
  Scalar value{0};
  bool saturated{false};  ///< |x| > M (or x not finite): the output is the saturation level.
};

/// Uniform mid-tread quantizer with error bound Δ (step 2Δ, levels 2Δk) and range M:
///   q(x) = 2Δ round(x / 2Δ)          for |x| ≤ M   ⇒ |q(x) − x| ≤ Δ         (5),
///   q(x) = sign(x) q(M), saturated    for |x| > M   ⇒ |q(x)| = |q(M)| > M − Δ (6)
/// (q(M) is within Δ of M, and equals M + Δ when M/2Δ is a half-integer because round() breaks ties
/// away from zero, so the inequality of (6) is strict). A non-finite x gives 0, saturated.
/// Δ = 0 is the identity inside the range and ±M outside.
template <typename Scalar>
struct UniformQuantizer {
  Scalar error_bound{1};  ///< Δ.
  Scalar range{10};       ///< M.

  bool IsValid() const {
    return std::isfinite(error_bound) && error_bound >= Scalar(0) && std::isfinite(range) && range > Scalar(0);
  }
  /// |q(x)| for |x| > M.
  Scalar SaturationLevel() const { return Level(range); }

  QuantizedScalar<Scalar> Quantize(Scalar x) const {
    using std::abs;
    QuantizedScalar<Scalar> out;
    if (std::isnan(x)) {
      out.saturated = true;
      return out;
    }
    if (abs(x) > range) {
      out.value = x > Scalar(0) ? SaturationLevel() : -SaturationLevel();
      out.saturated = true;
      return out;
    }
    out.value = Level(x);
    return out;
  }

 private:
  Scalar Level(Scalar x) const {
    using std::round;
    if (!(error_bound > Scalar(0))) return x;
    const Scalar step = Scalar(2) * error_bound;
    const Scalar q = step * round(x / step);
    if (std::isfinite(q)) return q;
    // Δ at an end of the double range: x/step overflows (a denormal Δ: the levels are finer than
    // any double, q(x) = x) or step does (Δ near the largest double: q(x) = 0); both within Δ of x.
    return std::isfinite(step) ? x : Scalar(0);
  }
};

/// Scalar dynamic quantizer (7): q_x(x) = μ q(x/μ), μ > 0; q_x(x) = 0 for μ = 0.
/// By (5), |q_x(x) − x| ≤ μΔ for |x| ≤ μM (8, first line).
template <typename Scalar>
QuantizedScalar<Scalar> DynamicQuantize(Scalar x, Scalar mu, const UniformQuantizer<Scalar>& quantizer) {
  QuantizedScalar<Scalar> out;
  if (!(mu > Scalar(0))) return out;
  out = quantizer.Quantize(x / mu);
  out.value *= mu;
  return out;
}

/// The result of quantizing an input vector.
template <typename Scalar, int N>
struct VectorQuantization {
  Eigen::Matrix<Scalar, N, 1> quantized = Eigen::Matrix<Scalar, N, 1>::Zero();  ///< q_u(u).
  Eigen::Matrix<Scalar, N, 1> error = Eigen::Matrix<Scalar, N, 1>::Zero();      ///< û = q_u(u) − u, (9).
  Scalar mu{0};                                                                 ///< μ of (15).
  bool saturated{false};                                                        ///< any component saturated.
};

/// Dynamic quantizer of the input, (7) and (15)–(16):
///   μ = ‖u‖ / (√α_u M_u),  q_u(u) = μ q(u/μ) componentwise  (μ = 0 ⇒ q_u(u) = 0).
/// (16) bounds the Euclidean norm, ‖û‖ ≤ μΔ_u = Δ_u‖u‖/(√α_u M_u). A scalar quantizer with bound
/// Δ_u per component would only give ‖û‖ ≤ √N μΔ_u, so each component is quantized with the
/// bound Δ_u/√N (step 2Δ_u/√N) and range M_u: then ‖û‖ ≤ √N · μΔ_u/√N = μΔ_u, (16) as stated, and
/// (5)–(6) hold per component with the smaller bound. Since |u_i/μ| ≤ ‖u‖/μ = √α_u M_u < M_u, the
/// quantizer never saturates for 0 < α_u < 1; saturation is still detected and reported. A
/// non-finite u (or μ), or a q_u(u) that would overflow, gives q_u = 0, saturated.
template <typename Scalar, int N>
VectorQuantization<Scalar, N> QuantizeVector(const Eigen::Matrix<Scalar, N, 1>& u, Scalar alpha_u, Scalar error_bound,
                                             Scalar range) {
  using std::sqrt;
  VectorQuantization<Scalar, N> out;
  Scalar largest = 0;
  bool finite = true;
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(u(i)))
      finite = false;
    else if (std::abs(u(i)) > largest)
      largest = std::abs(u(i));
  }
  if (!finite || !std::isfinite(alpha_u) || !(alpha_u > Scalar(0))) {
    out.saturated = true;
    return out;
  }
  if (largest == Scalar(0)) return out;
  const Scalar norm = largest * (u / largest).norm();  // no overflow for huge u
  out.mu = norm / (sqrt(alpha_u) * range);
  if (!std::isfinite(out.mu) || !(out.mu > Scalar(0))) {
    out.mu = 0;
    out.saturated = true;
    return out;
  }
  const UniformQuantizer<Scalar> component{error_bound / sqrt(Scalar(N)), range};
  for (int i = 0; i < N; ++i) {
    const QuantizedScalar<Scalar> q = DynamicQuantize(u(i), out.mu, component);
    out.quantized(i) = q.value;
    out.saturated = out.saturated || q.saturated;
  }
  // μ q(u/μ) can exceed the largest Scalar for a u near it (the level q(u/μ) is up to Δ above
  // u/μ): such an input is not representable, and gives q_u = 0, saturated, as a non-finite u does.
  bool representable = true;
  for (int i = 0; i < N; ++i) representable = representable && std::isfinite(out.quantized(i));
  if (!representable) {
    out.quantized.setZero();
    out.mu = 0;
    out.saturated = true;
    return out;
  }
  out.error = out.quantized - u;
  return out;
}

/// The input quantizer q_u of (15)–(16) for u ∈ ℝ².
template <typename Scalar>
VectorQuantization<Scalar, 2> QuantizeInput(const InputVector<Scalar>& u, Scalar alpha_u, Scalar error_bound,
                                            Scalar range) {
  return QuantizeVector<Scalar, 2>(u, alpha_u, error_bound, range);
}

/// The paper's synthetic quantization error of Section 4 (used instead of q_u in its simulations):
///   û(k) = Δ_u cos(k) u(k) / (√α_u M_u),   k the sample index.
/// It meets (16) with equality when |cos k| = 1.
template <typename Scalar>
InputVector<Scalar> SyntheticQuantizationError(long sample_index, const InputVector<Scalar>& u, Scalar alpha_u,
                                               Scalar error_bound, Scalar range) {
  using std::cos;
  using std::sqrt;
  return (error_bound * cos(Scalar(sample_index)) / (sqrt(alpha_u) * range)) * u;
}

}  // namespace almmpc
