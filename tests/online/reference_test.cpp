// The analytic references of online/reference.h: the figure-eight's period from its frequency
// ratio, and its unwrapped heading, which counts whole periods at once (a bounded loop) and is
// checked here against the heading followed continuously along fine steps, an independent way.
#include "online/reference.h"

#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

namespace almmpc {
namespace {

Reference<double> FigureEight(double w1, double w2) {
  Reference<double> r;
  r.kind = ReferenceKind::kFigureEight;
  r.amplitude_x_m = 1.0;
  r.amplitude_y_m = 0.7;
  r.frequency_x_radps = w1;
  r.frequency_y_radps = w2;
  return r;
}

}  // namespace

TEST_CASE("a figure-eight's frequency ratio p : q and its period", "[reference]") {
  int p = 0, q = 0;
  REQUIRE(FigureEightRatio(0.1, 0.2, &p, &q));  // Example 2
  CHECK((p == 1 && q == 2));
  REQUIRE(FigureEightRatio(0.3, 0.2, &p, &q));  // 3 : 2, not an integer ratio
  CHECK((p == 3 && q == 2));
  REQUIRE(FigureEightRatio(0.4, 0.2, &p, &q));
  CHECK((p == 2 && q == 1));
  CHECK_FALSE(FigureEightRatio(0.1, 0.1 * std::sqrt(2.0), &p, &q));  // irrational: never closes
  CHECK_FALSE(FigureEightRatio(0.1, 1.7, &p, &q));                   // 1 : 17, beyond the terms' bound
  CHECK_FALSE(FigureEightRatio(0.0, 0.2, &p, &q));
  CHECK_FALSE(FigureEightRatio(std::numeric_limits<double>::infinity(), 0.2, &p, &q));
  CHECK_FALSE(FigureEightRatio(std::nan(""), 0.2, &p, &q));
  // The period closes the curve: position and velocity return, and no shorter multiple of
  // 2π/gcd does (half the period is not a period).
  for (const auto& [w1, w2] : {std::pair{0.1, 0.2}, std::pair{0.3, 0.2}, std::pair{0.2, 0.3}}) {
    INFO(w1 << " : " << w2);
    const Reference<double> r = FigureEight(w1, w2);
    const double period = r.PeriodS();
    REQUIRE(period > 0);
    const ReferenceSample<double> a = r.Sample(1.3, 0.1), b = r.Sample(1.3 + period, 0.1);
    CHECK(b.x_m == Approx(a.x_m).margin(1e-9));
    CHECK(b.y_m == Approx(a.y_m).margin(1e-9));
    CHECK(b.steer_rad == Approx(a.steer_rad).margin(1e-9));
    const ReferenceSample<double> half = r.Sample(1.3 + 0.5 * period, 0.1);
    CHECK(std::hypot(half.x_m - a.x_m, half.y_m - a.y_m) > 1e-3);
  }
  CHECK(FigureEight(0.1, 0.1 * std::sqrt(2.0)).PeriodS() == 0);
}

TEST_CASE("the figure-eight's heading is continuous over many periods, and total", "[reference]") {
  for (const auto& [w1, w2] : {std::pair{0.1, 0.2}, std::pair{0.3, 0.2}, std::pair{0.2, 0.3}}) {
    INFO(w1 << " : " << w2);
    const Reference<double> r = FigureEight(w1, w2);
    // Follow the heading by small wrapped increments (each well below π) over five periods: the
    // sampled unwrapped heading must equal it, with no 2π jump anywhere.
    const double period = r.PeriodS(), dt = period / 20000;
    double followed = r.Sample(0.0, 0.1).heading_rad, worst = 0;
    for (int i = 1; i <= 5 * 20000; ++i) {
      const double t = dt * i;
      const double previous = r.Sample(t - dt, 0.1).heading_rad;
      const double heading = r.Sample(t, 0.1).heading_rad;
      followed += std::remainder(heading - previous, 2 * kPi);
      worst = std::max(worst, std::abs(heading - followed));
    }
    CHECK(worst < 1e-9);
  }
  // Non-finite time: a NaN heading (the controller's kInvalidReference), not an endless loop.
  const Reference<double> r = FigureEight(0.1, 0.2);
  CHECK(std::isnan(r.Sample(std::numeric_limits<double>::infinity(), 0.1).heading_rad));
  CHECK(std::isnan(r.Sample(std::nan(""), 0.1).heading_rad));
  // Far in time (10⁹ s, 1.6·10⁷ periods): one bounded evaluation, finite.
  CHECK(std::isfinite(r.Sample(1e9, 0.1).heading_rad));
  // No period: the heading is NaN (the scenario refuses such a reference).
  CHECK(std::isnan(FigureEight(0.1, 0.1 * std::sqrt(2.0)).Sample(3.0, 0.1).heading_rad));
}

}  // namespace almmpc
