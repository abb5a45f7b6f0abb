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

// The kinematic bicycle (1) from `pose` under a constant (v, δ) for t: a circular arc, exactly.
struct Pose {
  double x, y, heading;
};
Pose DriveArc(const Pose& pose, double v, double steer, double wheelbase, double t) {
  const double s = v * t, turn = s * std::tan(steer) / wheelbase, half = turn / 2;
  const double chord = std::abs(half) > 1e-9 ? s * std::sin(half) / half : s;
  return {pose.x + chord * std::cos(pose.heading + half), pose.y + chord * std::sin(pose.heading + half),
          pose.heading + turn};
}

}  // namespace

TEST_CASE("the interval input carries the kinematic bicycle along the reference over a sample", "[reference]") {
  // Example 2's figure-eight accelerates and changes its curvature everywhere. Driven from the
  // reference's pose at t for one sample, the sample's own (v_d(t), δ_d(t)) miss the reference at
  // t + T by O(T²); the interval input reaches its heading exactly and its position to O(T³).
  const Reference<double> eight = FigureEight(0.1, 0.2);
  const double l = 0.2;
  double misses[2][2] = {};  // [T = 0.5, T = 0.1][held, interval]
  for (int which = 0; which < 2; ++which) {
    const double t_sample = which == 0 ? 0.5 : 0.1;
    double worst_sample = 0, worst_interval = 0, worst_heading = 0;
    for (int k = 0; k < 200; ++k) {
      const double t = 0.37 * k;
      const ReferenceSample<double> now = eight.Sample(t, l), next = eight.Sample(t + t_sample, l);
      const ReferenceSample<double> input = IntervalInput(now, next, l);
      const Pose start{now.x_m, now.y_m, now.heading_rad};
      const Pose held = DriveArc(start, now.speed_mps, now.steer_rad, l, t_sample);
      const Pose carried = DriveArc(start, input.speed_mps, input.steer_rad, l, t_sample);
      worst_sample = std::max(worst_sample, std::hypot(held.x - next.x_m, held.y - next.y_m));
      worst_interval = std::max(worst_interval, std::hypot(carried.x - next.x_m, carried.y - next.y_m));
      worst_heading = std::max(worst_heading, std::abs(carried.heading - next.heading_rad));
      // Only the input changes: pose and time stay the sample's.
      CHECK(input.x_m == now.x_m);
      CHECK(input.heading_rad == now.heading_rad);
      CHECK(input.time_s == now.time_s);
    }
    INFO("T = " << t_sample << ": position miss over one sample, held sample " << worst_sample << " m, interval "
                << worst_interval << " m; heading miss " << worst_heading);
    CHECK(worst_heading < 1e-12);
    CHECK(worst_interval < 0.1 * worst_sample);
    misses[which][0] = worst_sample;
    misses[which][1] = worst_interval;
  }
  // The orders: a fifth of the sample time divides the held input's miss by about 5² and the
  // interval input's by about 5³.
  INFO("miss ratios T = 0.5 over T = 0.1: held " << misses[0][0] / misses[1][0] << ", interval "
                                                 << misses[0][1] / misses[1][1]);
  CHECK(misses[0][0] / misses[1][0] < std::pow(5.0, 2.2));
  CHECK(misses[0][1] / misses[1][1] > std::pow(5.0, 2.8));
  // On a circle at constant speed it is the sample's own input.
  Reference<double> circle;
  const ReferenceSample<double> c0 = circle.Sample(1.0, l), c1 = circle.Sample(1.1, l);
  const ReferenceSample<double> same = IntervalInput(c0, c1, l);
  CHECK(same.speed_mps == Approx(c0.speed_mps).epsilon(1e-12));
  CHECK(same.steer_rad == Approx(c0.steer_rad).epsilon(1e-12));
  CHECK(same.curvature_per_m == Approx(c0.curvature_per_m).epsilon(1e-12));
  // A standing or broken reference keeps the sample's input.
  ReferenceSample<double> broken = c1;
  broken.x_m = std::nan("");
  CHECK(IntervalInput(c0, broken, l).speed_mps == c0.speed_mps);
  CHECK(IntervalInput(c0, c0, l).steer_rad == c0.steer_rad);  // no time passes, no chord
}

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
