// almmpc tests — MinimizeOverLambda (online/lambda_search.h) on toy convex L(λ) with known
// minimisers: interior minimum (over seeded random scales), minimum at the lower end λ → λ_low⁺,
// infimum at the limit λ → ∞, a finite limit that an interior minimum beats, and an infinite
// limit value, which must never be chosen; a cap above the minimiser (the scan stopped early)
// gives the whole scan's answer.
#include "online/lambda_search.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

namespace almmpc {
namespace {

using Point = LambdaPoint<double>;
using Options = LambdaSearchOptions<double>;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// The search resolves λ* to relative_tolerance = 1e-12 by default; the bracket is refined in
/// s = log(λ − λ_low), so allow two orders of magnitude for that change of variable and the
/// rounding of exp/log.
constexpr double kLambdaTolerance = 1e-10;
/// L is evaluated by the test's own closed form at the returned offset; the returned value is
/// that same evaluation, so only rounding separates them.
constexpr double kValueTolerance = 1e-14;

TEST_CASE("lambda search: interior minimum of a/(lambda - lambda_low) + b lambda over random scales",
          "[lambda_search]") {
  // L(λ) = a/t + bλ with t = λ − λ_low: convex, L → ∞ at both ends, minimiser t* = √(a/b).
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> decades(-6, 6), low_decades(-3, 3);
  const Options options;
  double worst = 0;
  int worst_evaluations = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double a = std::pow(10.0, decades(rng)), b = std::pow(10.0, decades(rng));
    const double lambda_low = std::pow(10.0, low_decades(rng));
    const double t_star = std::sqrt(a / b);
    auto evaluate = [&](double t) { return Point{a / t + b * (lambda_low + t), -a / (t * t) + b}; };
    const LambdaSearchResult<double> r =
        MinimizeOverLambda(evaluate, lambda_low, options.upper_margin * lambda_low, kInf, options);
    INFO("trial " << trial << ": a = " << a << ", b = " << b << ", lambda_low = " << lambda_low << ", t* = " << t_star
                  << ", offset " << r.offset);
    REQUIRE(r.outcome == LambdaOutcome::kInterior);
    const double lambda_star = lambda_low + t_star, lambda = lambda_low + r.offset;
    const double error = std::abs(lambda - lambda_star) / lambda_star;
    CHECK(error <= kLambdaTolerance);
    CHECK(std::abs(r.value - evaluate(r.offset).value) <= kValueTolerance * std::abs(r.value));
    // Never above the true minimum by more than rounding (L is flat at λ*: second order in the error).
    CHECK(r.value >= evaluate(t_star).value * (1 - kValueTolerance));
    worst = std::max(worst, error);
    worst_evaluations = std::max(worst_evaluations, r.evaluations);
  }
  std::printf(
      "lambda search, interior minimum over 200 random scales: worst relative lambda error %.2e, at most %d "
      "evaluations\n",
      worst, worst_evaluations);
}

TEST_CASE("lambda search: L increasing everywhere gives the lower end", "[lambda_search]") {
  // L(λ) = λ + 1: the infimum is at λ → λ_low⁺; the answer is the smallest offset probed.
  const double lambda_low = 2.5;
  const Options options;
  auto evaluate = [&](double t) { return Point{lambda_low + t + 1, 1.0}; };
  const LambdaSearchResult<double> r = MinimizeOverLambda(evaluate, lambda_low, 1e6 * lambda_low, kInf, options);
  CHECK(r.outcome == LambdaOutcome::kAtLowerBound);
  CHECK(r.offset <= options.lowest_offset_ratio * lambda_low);  // at or below the first scan point
  CHECK(r.offset > 0);
  CHECK(r.value == evaluate(r.offset).value);
}

TEST_CASE("lambda search: L decreasing to a finite limit gives the limit at infinity", "[lambda_search]") {
  // L(λ) = 4 + 3/t: decreasing, inf = lim_{λ→∞} L = 4, never attained.
  const double lambda_low = 0.7, limit = 4.0;
  const Options options;
  auto evaluate = [&](double t) { return Point{limit + 3 / t, -3 / (t * t)}; };
  const double offset_high = 1e3;
  const LambdaSearchResult<double> r = MinimizeOverLambda(evaluate, lambda_low, offset_high, limit, options);
  CHECK(r.outcome == LambdaOutcome::kAtInfinity);
  CHECK(r.value == limit);
  CHECK(r.offset >= offset_high * (1 - 1e-12));  // the largest offset probed
}

TEST_CASE("lambda search: an interior minimum below a finite limit beats the limit", "[lambda_search]") {
  // L(λ) = 4 − t/(1 + t²): minimum 3.5 at t = 1, tends to 4 at both ends (from below at ∞).
  const double lambda_low = 1.3, limit = 4.0;
  const Options options;
  auto evaluate = [&](double t) {
    const double d = 1 + t * t;
    return Point{limit - t / d, -(1 - t * t) / (d * d)};
  };
  const LambdaSearchResult<double> r = MinimizeOverLambda(evaluate, lambda_low, 1e6 * lambda_low, limit, options);
  CHECK(r.outcome == LambdaOutcome::kInterior);
  CHECK(std::abs((lambda_low + r.offset) - (lambda_low + 1)) <= kLambdaTolerance * (lambda_low + 1));
  CHECK(r.value == Approx(3.5).epsilon(kValueTolerance));
}

TEST_CASE("lambda search: an infinite limit value is never chosen", "[lambda_search]") {
  // L(λ) = 1/t decreases to 0 at ∞, but the caller reports the limit as +∞ (as with input limits
  // that exclude U = 0): the answer must be a finite λ whose value is L there, not the limit.
  const double lambda_low = 1.0;
  const Options options;
  auto evaluate = [&](double t) { return Point{1 / t, -1 / (t * t)}; };
  const LambdaSearchResult<double> r = MinimizeOverLambda(evaluate, lambda_low, 1e6, kInf, options);
  CHECK(r.outcome != LambdaOutcome::kAtInfinity);
  CHECK(std::isfinite(r.offset));
  CHECK(std::isfinite(r.value));
  CHECK(r.value == evaluate(r.offset).value);
  // The upper extensions ran: the answer lies beyond the scan's last point.
  CHECK(r.offset > 1e6);
  // With an interior minimum present, +∞ does not win either (the interior case above uses kInf too).
  auto bowl = [&](double t) { return Point{(t - 2) * (t - 2), 2 * (t - 2)}; };
  const LambdaSearchResult<double> b = MinimizeOverLambda(bowl, lambda_low, 1e6, kInf, options);
  CHECK(b.outcome == LambdaOutcome::kInterior);
  CHECK(std::abs(b.offset - 2) <= kLambdaTolerance * (lambda_low + 2));
}

TEST_CASE("lambda search: a cap at or above the minimiser gives the whole scan's answer in fewer evaluations",
          "[lambda_search]") {
  // L(λ) = a/t + bλ (t* = √(a/b)) and the caller's knowledge dL/dλ ≥ 0 at t = cap ≥ t*: the scan stops
  // at its first point at or above the cap (SolveNewton's hand-over below the precise range). The
  // points it leaves out see L increasing, so offset, value and outcome are the whole scan's, bit
  // for bit.
  std::mt19937 rng(47);
  std::uniform_real_distribution<double> decades(-6, 6), low_decades(-3, 3), above(0, 4);
  const Options options;
  int saved = 0, full_total = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const double a = std::pow(10.0, decades(rng)), b = std::pow(10.0, decades(rng));
    const double lambda_low = std::pow(10.0, low_decades(rng));
    const double t_star = std::sqrt(a / b);
    const double cap = t_star * std::pow(10.0, above(rng));
    auto evaluate = [&](double t) { return Point{a / t + b * (lambda_low + t), -a / (t * t) + b}; };
    const double offset_high = options.upper_margin * lambda_low;
    const LambdaSearchResult<double> full = MinimizeOverLambda(evaluate, lambda_low, offset_high, kInf, options);
    const LambdaSearchResult<double> capped = MinimizeOverLambda(evaluate, lambda_low, offset_high, kInf, options, cap);
    INFO("trial " << trial << ": t* = " << t_star << ", cap " << cap << ", lambda_low " << lambda_low);
    CHECK(capped.outcome == full.outcome);
    CHECK(capped.offset == full.offset);
    CHECK(capped.value == full.value);
    CHECK(capped.evaluations <= full.evaluations);
    saved += full.evaluations - capped.evaluations;
    full_total += full.evaluations;
  }
  CHECK(saved > 0);  // the cap lies below the scan's top on most trials
  std::printf("lambda search with a cap above the minimiser: 300 trials, %d of %d evaluations saved\n", saved,
              full_total);
}

}  // namespace
}  // namespace almmpc
