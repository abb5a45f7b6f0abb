#include "online/quantizer.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

namespace almmpc {
namespace {

// q(x) − x is computed in floating point: allow a few ulps of the quantities involved.
constexpr double kRoundoff = 1e-12;

TEST_CASE("static quantizer satisfies (5) and (6), saturation detected", "[quantizer]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int config = 0; config < 50; ++config) {
    const UniformQuantizer<double> q{0.05 + 2 * unit(rng), 1 + 20 * unit(rng)};
    REQUIRE(q.IsValid());
    for (int i = 0; i < 200; ++i) {
      const double x = (2 * unit(rng) - 1) * 3 * q.range;
      const QuantizedScalar<double> out = q.Quantize(x);
      if (std::abs(x) <= q.range) {
        CHECK_FALSE(out.saturated);
        CHECK(std::abs(out.value - x) <= q.error_bound * (1 + kRoundoff));  // (5)
      } else {
        CHECK(out.saturated);
        CHECK(std::abs(out.value) > q.range - q.error_bound);  // (6)
      }
    }
  }
  // Half-integer M/(2Δ): ties go away from zero, so (6) stays strict.
  const UniformQuantizer<double> tie{1, 3};
  CHECK(std::abs(tie.Quantize(100).value) > tie.range - tie.error_bound);
  CHECK(tie.Quantize(std::nan("")).saturated);
  CHECK(tie.Quantize(std::nan("")).value == 0);
}

TEST_CASE("dynamic scalar quantizer satisfies (8)", "[quantizer]") {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < 2000; ++i) {
    const UniformQuantizer<double> q{0.05 + 2 * unit(rng), 1 + 20 * unit(rng)};
    const double mu = std::exp(8 * unit(rng) - 4);
    const double x = (2 * unit(rng) - 1) * 4 * mu * q.range;
    const QuantizedScalar<double> out = DynamicQuantize(x, mu, q);
    if (std::abs(x) <= mu * q.range) {
      CHECK(std::abs(out.value - x) <= mu * q.error_bound * (1 + kRoundoff));  // (8), first line
    } else {
      CHECK(out.saturated);
      // (8), second line, holds once |x| is beyond the saturation level by more than Δ: right above
      // μM no quantizer can meet it together with (6) (docs/controller.md).
      if (std::abs(x) > mu * (q.SaturationLevel() + q.error_bound)) CHECK(std::abs(out.value - x) > mu * q.error_bound);
    }
  }
}

TEST_CASE("input quantizer q_u satisfies (16) in the Euclidean norm", "[quantizer]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> normal(0, 1);
  for (int i = 0; i < 5000; ++i) {
    const double alpha = 0.01 + 0.98 * unit(rng), delta = 0.05 + 3 * unit(rng), range = 1 + 20 * unit(rng);
    const double scale = std::exp(20 * unit(rng) - 10);
    const InputVector<double> u(scale * normal(rng), scale * normal(rng));
    const VectorQuantization<double, 2> out = QuantizeInput(u, alpha, delta, range);
    const double bound = delta * u.norm() / (std::sqrt(alpha) * range);  // (16)
    CHECK_FALSE(out.saturated);                                          // |u_i/μ| ≤ √α_u M_u < M_u
    CHECK(out.mu == Approx(u.norm() / (std::sqrt(alpha) * range)).epsilon(1e-14));
    CHECK(out.error.norm() <= bound * (1 + kRoundoff));
    CHECK((out.quantized - u - out.error).norm() == 0);
  }
  // μ = 0 ⇒ output 0; huge input stays finite; NaN is reported as saturated with output 0.
  const VectorQuantization<double, 2> zero = QuantizeInput(InputVector<double>(0, 0), 0.5, 1.0, 10.0);
  CHECK(zero.mu == 0);
  CHECK(zero.quantized.isZero(0));
  const VectorQuantization<double, 2> huge = QuantizeInput(InputVector<double>(1e300, -1e300), 0.5, 1.0, 10.0);
  CHECK(std::isfinite(huge.quantized(0)));
  CHECK(std::isfinite(huge.quantized(1)));
  CHECK(std::isfinite(huge.mu));
  const VectorQuantization<double, 2> nan = QuantizeInput(InputVector<double>(std::nan(""), 1), 0.5, 1.0, 10.0);
  CHECK(nan.saturated);
  CHECK(nan.quantized.isZero(0));
}

TEST_CASE("saturation of the vector quantizer is detected (α_u ≥ 1 is outside the design)", "[quantizer]") {
  // With α_u = 4 the scaled input reaches 2M: one component must saturate.
  const VectorQuantization<double, 2> out = QuantizeInput(InputVector<double>(1, 0), 4.0, 1.0, 10.0);
  CHECK(out.saturated);
}

TEST_CASE("error bounds at the ends of the double range quantize to finite values (fuzzing regression)",
          "[quantizer]") {
  // fuzz_step found u_quantized = (inf, inf) with Δ_u = 5e-317 (the level index u/(2Δ)
  // overflowed) and (NaN, NaN) with Δ_u = DBL_MAX (the step 2Δ overflowed: inf · 0).
  struct Finding {
    double error_bound, alpha_u;
    InputVector<double> u;
  };
  for (const Finding& f : {Finding{4.9654595419649877e-317, 0.78428778779247155,
                                   InputVector<double>(2.5425138919440708e-310, 5.1824431496318877e-310)},
                           Finding{1.7976931348623157e308, 0.76634669652804854,
                                   InputVector<double>(0.7116135461715658, 0.82025338566850636)}}) {
    INFO("error bound " << f.error_bound);
    const double range = 10;
    const auto q = QuantizeInput(f.u, f.alpha_u, f.error_bound, range);
    CHECK(q.quantized.allFinite());
    CHECK(q.mu > 0);
    const UniformQuantizer<double> scalar{f.error_bound, range};
    CHECK(std::isfinite(scalar.Quantize(4.0).value));
    CHECK(std::abs(scalar.Quantize(4.0).value - 4.0) <= f.error_bound);  // (5)
    CHECK(std::isfinite(scalar.SaturationLevel()));
    CHECK(scalar.Quantize(20.0).saturated);
  }
}

TEST_CASE("an input near the largest double quantizes to zero, saturated, never to infinity (fuzzing regression)",
          "[quantizer]") {
  // fuzz_step (fuzz/regressions/fuzz_step/nonfinite-input.bin) found u_quantized = inf: a fallback
  // u = K x of 1.797e308, whose level μ q(u/μ) lies up to Δ above u and overflows.
  // With α_u = 0.4096, u/μ = √α_u M_u = 6.4 on the axis, whose level is 5 steps of √2 = 7.07:
  // the level is 10 % above u/μ, so μ q(u/μ) overflows for u = DBL_MAX.
  const double huge = std::numeric_limits<double>::max(), alpha = 0.4096;
  const auto overflowing = QuantizeInput(InputVector<double>(huge, 0.0), alpha, 1.0, 10.0);
  CHECK(overflowing.quantized.isZero(0));
  CHECK(overflowing.saturated);
  CHECK(overflowing.mu == 0);
  for (const InputVector<double>& u : {InputVector<double>(huge, 0.0), InputVector<double>(-huge, huge),
                                       InputVector<double>(0.9 * huge, 1.0), InputVector<double>(0.5 * huge, 1.0)}) {
    INFO("u = " << u.transpose());
    const auto q = QuantizeInput(u, alpha, 1.0, 10.0);
    CHECK(q.quantized.allFinite());
    CHECK(q.error.allFinite());
    CHECK(std::isfinite(q.mu));
    if (!q.quantized.isZero(0))
      CHECK((q.quantized - u).stableNorm() <= q.mu * 1.0 * (1 + 1e-12));  // (16)
    else
      CHECK(q.saturated);
  }
  // Far from the largest double nothing changes: (16) holds and nothing saturates.
  const auto ok = QuantizeInput(InputVector<double>(1e300, -1e300), alpha, 1.0, 10.0);
  CHECK_FALSE(ok.saturated);
  CHECK_FALSE(ok.quantized.isZero(0));
  CHECK(ok.error.stableNorm() <= ok.mu * 1.0 * (1 + 1e-12));
}

TEST_CASE("synthetic quantization error of Section 4 meets (16)", "[quantizer]") {
  std::mt19937 rng(8);
  std::normal_distribution<double> normal(0, 1);
  for (long k = 0; k < 200; ++k) {
    const InputVector<double> u(normal(rng), normal(rng));
    const InputVector<double> e = SyntheticQuantizationError(k, u, 0.5, 1.0, 10.0);
    CHECK(e.norm() <= 1.0 * u.norm() / (std::sqrt(0.5) * 10.0) * (1 + kRoundoff));
    CHECK((e - std::cos(double(k)) / (std::sqrt(0.5) * 10.0) * u).norm() <= kRoundoff * u.norm());
  }
}

}  // namespace
}  // namespace almmpc
