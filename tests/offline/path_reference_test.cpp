// Path references: the spline's geometry (curvature of a sampled circle, a straight line, C²
// continuity), the time parametrisation, the lateral-acceleration cap, the projection used for
// the lateral error, the open path's stop, the ISO 3888-1 double lane change, the CSV rules
// and the scenario kinds `path` and `double-lane-change`.
#include "offline/scenario/path_reference.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "offline/scenario/input_error.h"
#include "offline/scenario/scenario.h"
#include "test_paths.h"

namespace almmpc {
namespace {

namespace fs = std::filesystem;

constexpr double kTwoPi = 2 * kPi;

// A temporary directory, removed with everything in it when the test ends.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("almmpc-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string Write(const std::string& file, const std::string& text) const {
    std::ofstream(path / file, std::ios::binary) << text;
    return (path / file).string();
  }
};

std::vector<Waypoint> CircleWaypoints(int count, double radius_m) {
  std::vector<Waypoint> w;
  for (int i = 0; i < count; ++i) {
    const double theta = kTwoPi * i / count;
    w.push_back({radius_m * std::cos(theta), radius_m * std::sin(theta), std::nullopt});
  }
  return w;
}

// y = 3 sin(x / 5) through unevenly spaced x: a curving open path.
std::vector<Waypoint> WigglyWaypoints(bool with_speed) {
  std::vector<Waypoint> w;
  for (int i = 0; i <= 30; ++i) {
    const double x = 2.0 * i + 0.7 * std::sin(1.3 * i);
    w.push_back({x, 3 * std::sin(x / 5), with_speed ? std::optional<double>(5 + 5.0 * i / 30) : std::nullopt});
  }
  return w;
}

PathOptions Options(bool closed, std::optional<double> speed_mps, double wheelbase_m = 2.5) {
  PathOptions o;
  o.closed = closed;
  o.speed_mps = speed_mps;
  o.wheelbase_m = wheelbase_m;
  return o;
}

std::string ErrorOf(const std::function<void()>& build) {
  try {
    build();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Straight 30 m along +x, a left arc of radius r through 90°, straight 30 m along +y, as waypoints
// every `spacing_m` of arc length from `offset_m` (0: a waypoint on each junction), both ends
// included.
std::vector<Waypoint> ArcBetweenStraights(double radius_m, double spacing_m, double offset_m) {
  const double straight = 30, arc = radius_m * kPi / 2, total = 2 * straight + arc;
  auto at = [&](double s) -> Waypoint {
    if (s <= straight) return {s, 0, std::nullopt};
    if (s <= straight + arc) {
      const double theta = (s - straight) / radius_m;
      return {straight + radius_m * std::sin(theta), radius_m * (1 - std::cos(theta)), std::nullopt};
    }
    return {straight + radius_m, radius_m + (s - straight - arc), std::nullopt};
  };
  std::vector<Waypoint> w{at(0)};
  for (double s = offset_m > 0 ? offset_m : spacing_m; s < total - 0.25 * spacing_m; s += spacing_m) w.push_back(at(s));
  w.push_back(at(total));
  return w;
}

// How far δ_d = atan(l κ) leaves [0, atan(l/r)], the range the exact path takes (straights 0, arc
// atan(l/r)): the spline's overshoot at the junctions.
double SteerOvershoot(const PathReference& path, double wheelbase_m, double radius_m) {
  const double arc_steer = std::atan(wheelbase_m / radius_m);
  double worst = 0;
  for (const auto& p : path.samples()) {
    const double steer = std::atan(wheelbase_m * p.curvature_per_m);
    worst = std::max({worst, steer - arc_steer, -steer});
  }
  return worst;
}

}  // namespace

TEST_CASE("arc meets straight: the spline's δ_d overshoots, the bounded-curvature fit does not", "[path][overshoot]") {
  // The car of issue 24 (l = 2.9 m) on arcs of 10 and 25 m, waypoints every 1 to 2 m, with and
  // without a waypoint on the junctions. The spline rings beyond [0, atan(l/r)] by more than
  // kRinging; the bounded fit stays within kBounded of it, on the same positions and headings.
  constexpr double kWheelbaseM = 2.9, kRinging = 0.01, kBounded = 1e-3;
  for (const double radius : {10.0, 25.0}) {
    for (const double spacing : {1.0, 1.5, 2.0}) {
      for (const double offset : {0.0, 0.4 * spacing}) {
        const std::vector<Waypoint> w = ArcBetweenStraights(radius, spacing, offset);
        PathOptions options = Options(false, 5.0, kWheelbaseM);
        const PathReference spline(w, options);
        options.fit = PathFit::kBoundedCurvature;
        const PathReference bounded(w, options);
        const double spline_overshoot = SteerOvershoot(spline, kWheelbaseM, radius);
        const double bounded_overshoot = SteerOvershoot(bounded, kWheelbaseM, radius);
        INFO("r " << radius << " m, spacing " << spacing << " m, offset " << offset << " m: overshoot "
                  << spline_overshoot << " rad (spline), " << bounded_overshoot << " rad (bounded)");
        CHECK(spline_overshoot > kRinging);
        CHECK(bounded_overshoot < kBounded);
        REQUIRE(bounded.samples().size() == spline.samples().size());
        // The same curve: positions to the bit, headings to rounding (their unwrapping predicts
        // from the curvature).
        double moved = 0, turned = 0;
        for (std::size_t k = 0; k < spline.samples().size(); ++k) {
          const auto &a = spline.samples()[k], &b = bounded.samples()[k];
          moved = std::max({moved, std::abs(a.x_m - b.x_m), std::abs(a.y_m - b.y_m)});
          turned = std::max(turned, std::abs(a.heading_rad - b.heading_rad));
        }
        CHECK(moved == 0);
        CHECK(turned < 1e-12);
        // The price: the bounded κ no longer integrates exactly to the heading (the spline's). Its
        // drift from φ(s) − φ(0) stays below 0.02 rad (measured 0.003 to 0.016).
        double drift = 0, integral = 0;
        const auto& p = bounded.samples();
        for (std::size_t k = 1; k < p.size(); ++k) {
          integral += 0.5 * (p[k - 1].curvature_per_m + p[k].curvature_per_m) * (p[k].s_m - p[k - 1].s_m);
          drift = std::max(drift, std::abs(integral - (p[k].heading_rad - p[0].heading_rad)));
        }
        INFO("heading drift of the bounded curvature " << drift << " rad");
        CHECK(drift < 0.02);
        // On the arc, away from the junctions, the bounded curvature is the arc's.
        const auto& mid = bounded.samples()[bounded.samples().size() / 2];
        CHECK(mid.curvature_per_m == Approx(1 / radius).epsilon(1e-9));
      }
    }
  }
}

TEST_CASE("a circle given as waypoints has curvature 1/r, length 2πr and turns 2π a lap", "[path]") {
  const double radius = 20;
  // The spline's curvature error is of the order (h/r)²/12 for waypoints h apart: 8e-4 for
  // 64 waypoints (h = 1.96 m), 16 times less for 256.
  for (const auto& [count, tolerance] : {std::pair{64, 1e-3}, std::pair{256, 1e-4}}) {
    const PathReference path(CircleWaypoints(count, radius), Options(true, 5.0));
    double worst_curvature = 0;
    for (const auto& s : path.samples())
      worst_curvature = std::max(worst_curvature, std::abs(s.curvature_per_m * radius - 1));
    const double length_error = std::abs(path.length_m() / (kTwoPi * radius) - 1);
    std::cout << "path: circle r = 20 m from " << count << " waypoints: max |κ r − 1| = " << worst_curvature
              << ", |L/(2πr) − 1| = " << length_error << ", samples " << path.samples().size() << "\n";
    CHECK(worst_curvature < tolerance);
    CHECK(length_error < tolerance / 100);
  }
  const PathReference path(CircleWaypoints(64, radius), Options(true, 5.0));
  CHECK(path.closed());
  CHECK(path.duration_s() == Approx(path.length_m() / 5.0).epsilon(1e-12));
  const double lap = path.duration_s(), l = 2.5;
  for (const double t : {0.0, 3.3, 0.5 * lap}) {
    CHECK(path.Sample(t + lap, l).heading_rad - path.Sample(t, l).heading_rad == Approx(kTwoPi).margin(1e-9));
    CHECK(path.Sample(t + 3 * lap, l).heading_rad - path.Sample(t, l).heading_rad == Approx(3 * kTwoPi).margin(1e-9));
    CHECK(path.Sample(t + lap, l).x_m == Approx(path.Sample(t, l).x_m).margin(1e-9));
  }
  // Heading continuous across the lap boundary, and φ̇ = κ v = v / r.
  CHECK(path.Sample(lap + 1e-6, l).heading_rad - path.Sample(lap - 1e-6, l).heading_rad == Approx(0).margin(1e-5));
  CHECK(path.Sample(1.0, l).heading_rate_radps == Approx(5.0 / radius).epsilon(1e-3));
  CHECK(path.Sample(1.0, l).steer_rad == Approx(std::atan(l / radius)).epsilon(1e-3));
  CHECK(path.gates().empty());
}

TEST_CASE("a straight line has κ = 0 and a constant heading", "[path]") {
  std::vector<Waypoint> w;
  double t = 0;
  for (int i = 0; i < 8; ++i) {
    w.push_back({t, t, std::nullopt});
    t += 1 + 0.5 * (i % 3);
  }
  const PathReference path(w, Options(false, 2.0));
  for (const auto& s : path.samples()) {
    CHECK(std::abs(s.curvature_per_m) < 1e-9);
    CHECK(s.heading_rad == Approx(kPi / 4).margin(1e-12));
  }
  CHECK(path.length_m() == Approx(std::sqrt(2.0) * w.back().x_m).epsilon(1e-12));
  CHECK(path.steer_range_rad(2.5).first == Approx(0).margin(1e-9));
  CHECK(path.steer_range_rad(2.5).second == Approx(0).margin(1e-9));
}

TEST_CASE("the spline is C²: curvature is continuous across the waypoints", "[path]") {
  const PathReference path(WigglyWaypoints(false), Options(false, 5.0));
  const auto& s = path.samples();
  double max_jump = 0, max_curvature = 0;
  for (std::size_t i = 1; i < s.size(); ++i) {
    max_jump = std::max(max_jump, std::abs(s[i].curvature_per_m - s[i - 1].curvature_per_m));
    max_curvature = std::max(max_curvature, std::abs(s[i].curvature_per_m));
    // Heading continuous too: at most |κ| Δs between samples.
    CHECK(std::abs(s[i].heading_rad - s[i - 1].heading_rad) < 0.05);
  }
  const double ds = s[1].s_m - s[0].s_m;
  std::cout << "path: wiggly path, Δs = " << ds << " m, max |κ| = " << max_curvature
            << " 1/m, max |Δκ| between samples = " << max_jump << " 1/m\n";
  // A jump of κ at a knot (a C¹ spline) would be of the order of κ itself; a C² spline
  // changes by |dκ/ds| Δs.
  CHECK(max_jump < 0.02 * max_curvature);
}

TEST_CASE("Sample(t) moves along the path at the speed profile", "[path]") {
  const PathReference path(WigglyWaypoints(true), Options(false, std::nullopt));
  const auto [v_min, v_max] = path.speed_range_mps();
  CHECK(v_min == Approx(5).epsilon(1e-9));
  CHECK(v_max == Approx(10).epsilon(1e-9));
  const double dt = 0.01, l = 2.5;
  double worst = 0;
  for (double t = 0; t + dt <= path.duration_s(); t += dt) {
    const auto a = path.Sample(t, l), b = path.Sample(t + dt, l);
    const double moved = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
    worst = std::max(worst, std::abs(moved / (0.5 * (a.speed_mps + b.speed_mps) * dt) - 1));
  }
  std::cout << "path: speed profile 5..10 m/s: max |distance / (v dt) − 1| = " << worst << " (dt = 0.01 s)\n";
  CHECK(worst < 1e-3);
}

TEST_CASE("the lateral-acceleration cap holds: v² |κ| ≤ a", "[path]") {
  PathOptions o = Options(true, 15.0);
  o.max_lateral_accel_mps2 = 2.0;
  const PathReference path(CircleWaypoints(40, 30), o);
  for (const auto& s : path.samples())
    CHECK(s.speed_mps * s.speed_mps * std::abs(s.curvature_per_m) <= 2.0 * (1 + 1e-12));
  CHECK(path.speed_range_mps().second == Approx(std::sqrt(2.0 * 30)).epsilon(1e-3));
  for (double t = 0; t < path.duration_s(); t += 0.37) {
    const auto r = path.Sample(t, 2.5);
    CHECK(r.speed_mps * r.speed_mps * std::abs(r.curvature_per_m) <= 2.0 * (1 + 1e-6));
    CHECK(r.speed_mps > 0);
  }
}

TEST_CASE("Project: signed lateral distance ±d along the normal, and the arc length", "[path]") {
  const PathReference open(WigglyWaypoints(false), Options(false, 5.0));
  const PathReference loop(CircleWaypoints(64, 20), Options(true, 5.0));
  for (const PathReference* path : {&open, &loop}) {
    const auto& samples = path->samples();
    double worst_lateral = 0, worst_s = 0;
    for (std::size_t k = 7; k + 7 < samples.size(); k += 97) {
      const auto& p = samples[k];
      const double nx = -std::sin(p.heading_rad), ny = std::cos(p.heading_rad);
      for (const double d : {-0.8, -0.2, 0.0, 0.3, 1.0}) {
        for (const double hint : {p.s_m + 1.0, p.s_m - 3.0, p.s_m + 0.5 * path->length_m()}) {
          const PathProjection q = path->Project(p.x_m + d * nx, p.y_m + d * ny, hint);
          worst_lateral = std::max(worst_lateral, std::abs(q.lateral_m - d));
          worst_s = std::max(worst_s, std::abs(q.s_m - p.s_m));
          CHECK(!q.beyond_end);
        }
      }
    }
    std::cout << "path: projection (" << (path->closed() ? "circle" : "open")
              << "): max |lateral − d| = " << worst_lateral << " m, max |s − s_true| = " << worst_s << " m\n";
    CHECK(worst_lateral < 1e-3);
    CHECK(worst_s < 1e-3);
  }
  // Between samples: the foot of a point offset from Sample(t).
  const auto r = open.Sample(2.345, 2.5);
  const PathProjection q =
      open.Project(r.x_m - 0.5 * std::sin(r.heading_rad), r.y_m + 0.5 * std::cos(r.heading_rad), 0);
  CHECK(q.lateral_m == Approx(0.5).margin(1e-3));
  CHECK(q.x_m == Approx(r.x_m).margin(1e-3));
  // A closed path wraps s: a point just before the start projects to s ≈ L.
  const auto& last = loop.samples()[loop.samples().size() - 2];
  CHECK(loop.Project(last.x_m, last.y_m, 0.0).s_m == Approx(last.s_m).margin(1e-6));
  CHECK(loop.Project(loop.samples()[0].x_m, loop.samples()[0].y_m, 10.0).s_m < 1e-6);
}

TEST_CASE("PathClock: the reference's time at the foot, laps counted, coasting on a loss", "[path][arc-index]") {
  const PathReference loop(CircleWaypoints(64, 20), Options(true, 5.0));
  const PathReference open(WigglyWaypoints(true), Options(false, std::nullopt));
  for (const PathReference* path : {&loop, &open}) {
    const PathView<double> view = path->View();
    const double lap_s = view.points[view.count - 1].t_s;
    PathClock<double> clock;
    CHECK(clock.Coast(0.05) == 0);  // before the first measurement: the start
    double previous = -1, worst = 0;
    const int laps = path->closed() ? 3 : 1;
    // A car driving along the path 0.7 m to its left (then right): the clock is the time the
    // reference passes its foot, over three laps of the loop.
    for (int lap = 0; lap < laps; ++lap) {
      for (double s = 0.3; s < path->length_m() - 0.3; s += 0.9) {
        const PathState<double> p = PathAtArc(view, s, 2.5);
        const double d = lap % 2 == 0 ? 0.7 : -0.7;
        const double t = clock.Measure(view, p.x_m - d * std::sin(p.heading_rad), p.y_m + d * std::cos(p.heading_rad));
        worst = std::max(worst, std::abs(t - (lap * lap_s + p.time_s)));
        CHECK(t > previous);
        previous = t;
      }
    }
    std::cout << "path: PathClock (" << (path->closed() ? "circle, 3 laps" : "open, speed profile")
              << "): max |t − t(s)| = " << worst << " s\n";
    CHECK(worst < 1e-6);
    // A loss: the clock runs on by the sample time, and the next measurement resets it.
    const double before = clock.time_s();
    CHECK(clock.Coast(0.05) == Approx(before + 0.05).margin(1e-12));
    const PathState<double> back = PathAtArc(view, path->length_m() / 2, 2.5);
    CHECK(clock.Measure(view, back.x_m, back.y_m) == Approx((laps - 1) * lap_s + back.time_s).margin(1e-6));
  }
  // An open path: before its start the clock is 0, past its end the end time.
  const PathView<double> view = open.View();
  const PathPoint<double>& first = view.points[0];
  const PathPoint<double>& end = view.points[view.count - 1];
  PathClock<double> clock;
  CHECK(clock.Measure(view, first.x_m - 3 * std::cos(first.heading_rad), first.y_m - 3 * std::sin(first.heading_rad)) ==
        Approx(0).margin(1e-12));
  CHECK(clock.Measure(view, end.x_m + 2 * std::cos(end.heading_rad), end.y_m + 2 * std::sin(end.heading_rad)) ==
        Approx(end.t_s).margin(1e-9));
}

TEST_CASE("an open path stops at its end: Sample beyond the duration holds the end point", "[path]") {
  const PathReference path(WigglyWaypoints(false), Options(false, 5.0));
  const auto& end = path.samples().back();
  const double l = 2.5, duration = path.duration_s();
  CHECK(duration == Approx(path.length_m() / 5).epsilon(1e-12));
  for (const double t : {duration, duration + 1e-3, duration + 5, 10 * duration}) {
    const auto r = path.Sample(t, l);
    CHECK(r.x_m == end.x_m);
    CHECK(r.y_m == end.y_m);
    CHECK(r.heading_rad == end.heading_rad);
    CHECK(r.speed_mps == end.speed_mps);
    CHECK(r.time_s == t);
  }
  const auto before = path.Sample(duration - 0.1, l);
  CHECK(std::hypot(before.x_m - end.x_m, before.y_m - end.y_m) == Approx(0.5).epsilon(1e-3));
  // Beyond the end, the projection says so; before it, not.
  const double tx = std::cos(end.heading_rad), ty = std::sin(end.heading_rad);
  const PathProjection past = path.Project(end.x_m + 2 * tx, end.y_m + 2 * ty + 0.0, path.length_m());
  CHECK(past.beyond_end);
  CHECK(past.s_m == Approx(path.length_m()));
  CHECK_FALSE(path.Project(end.x_m - 2 * tx, end.y_m - 2 * ty, path.length_m()).beyond_end);
}

TEST_CASE("the ISO 3888-1 double lane change passes every gate with margin", "[path]") {
  const double width = 1.8, l = 2.7;
  const PathReference dlc = PathReference::DoubleLaneChange(15.0, width, l);
  const auto gates = dlc.gates();
  REQUIRE(gates.size() == 3);
  CHECK(gates[0].width_m == Approx(1.1 * width + 0.25));
  CHECK(gates[1].width_m == Approx(1.2 * width + 0.25));
  CHECK(gates[2].width_m == Approx(1.3 * width + 0.25));
  CHECK(gates[1].x_start_m - gates[0].x_end_m == Approx(30));
  CHECK(gates[2].x_start_m - gates[1].x_end_m == Approx(25));
  CHECK(gates[0].x_end_m - gates[0].x_start_m == Approx(15));
  CHECK(gates[1].x_end_m - gates[1].x_start_m == Approx(25));
  CHECK(gates[2].x_end_m - gates[2].x_start_m == Approx(15));
  // The lateral centres, as numbers written from the source for b = 1.8 m (docs/tracking.md, ISO
  // 3888-1 as published): section 1 on the axis; section 3's near edge 3.5 m left of section 1's
  // centre, so its centre at 3.5 + 2.41/2 = 4.705 m; section 5's right edge in line with
  // section 1's, so its centre at (2.59 − 2.23)/2 = 0.18 m. Gate positions along x: 0, 45, 95 m.
  CHECK(gates[0].y_center_m == Approx(0.0).margin(1e-12));
  CHECK(gates[1].y_center_m == Approx(4.705).epsilon(1e-12));
  CHECK(gates[2].y_center_m == Approx(0.18).epsilon(1e-12));
  CHECK(gates[0].x_start_m == Approx(0.0).margin(1e-12));
  CHECK(gates[1].x_start_m == Approx(45.0));
  CHECK(gates[2].x_start_m == Approx(95.0));
  // The right edges of sections 1 and 5 in line; section 3's right edge 3.5 m left of section 1's centre.
  CHECK(gates[2].y_center_m - gates[2].width_m / 2 == Approx(gates[0].y_center_m - gates[0].width_m / 2));
  CHECK(gates[1].y_center_m - gates[1].width_m / 2 == Approx(3.5));
  CHECK_FALSE(dlc.closed());
  for (const Gate& gate : gates) {
    int inside = 0;
    double worst_margin = 1e9;
    for (const auto& s : dlc.samples()) {
      if (s.x_m < gate.x_start_m || s.x_m > gate.x_end_m) continue;
      ++inside;
      worst_margin = std::min(worst_margin, gate.width_m / 2 - (std::abs(s.y_m - gate.y_center_m) + width / 2));
    }
    INFO(gate.section);
    CHECK(inside > 100);
    CHECK(worst_margin > 0);
  }
  const auto [steer_min, steer_max] = dlc.steer_range_rad(l);
  std::cout << "path: double lane change b = 1.8 m, l = 2.7 m: δ_d in [" << steer_min << ", " << steer_max
            << "] rad, length " << dlc.length_m() << " m\n";
  CHECK(std::max(std::abs(steer_min), std::abs(steer_max)) < 1.5);
  CHECK(dlc.Sample(0, l).heading_rad == Approx(0).margin(1e-9));
  CHECK(dlc.Sample(dlc.duration_s(), l).heading_rad == Approx(0).margin(1e-6));
}

TEST_CASE("bad path files are refused with file, line and rule", "[path][validation]") {
  const TempDir dir("path-test");
  struct Case {
    const char* name;
    std::string text;
    bool closed;
    std::optional<double> speed;
    std::string expected;  // after "<file>"
  };
  const std::string square = "x_m,y_m\n0,0\n0.1,0\n0.1,0.1\n0,0.1\n";
  const std::vector<Case> cases = {
      {"empty", "", false, 1.0, ":1: no header line"},
      {"unknown column", "x_m,z_m\n0,0\n", false, 1.0, ":1: unknown column \"z_m\""},
      {"extra column", "x_m,y_m,speed_mps,heading\n", false, 1.0, ":1: unknown column \"heading\""},
      {"missing column", "\nx_m\n0\n", false, 1.0, ":2: missing column y_m"},
      {"wrong field count", "x_m,y_m\n0,0\n1,0,3\n", false, 1.0, ":3: expected 2 fields (x_m,y_m), got 3"},
      {"too few fields", "x_m , y_m , speed_mps\n0,0,1\n1,0\n", false, std::nullopt, ":3: expected 3 fields"},
      {"not a number", "x_m,y_m\n0,0\n1,abc\n", false, 1.0, ":3: y_m: \"abc\" is not a finite number"},
      {"empty field", "x_m,y_m\n0,0\n,1\n", false, 1.0, ":3: x_m: \"\" is not a finite number"},
      {"NaN", "x_m,y_m\n0,0\nnan,1\n", false, 1.0, ":3: x_m: \"nan\" is not a finite number"},
      {"inf", "x_m,y_m\n0,0\n1,inf\n", false, 1.0, ":3: y_m: \"inf\" is not a finite number"},
      {"overflow", "x_m,y_m\n0,0\n1e400,1\n", false, 1.0, ":3: x_m: \"1e400\" is not a finite number"},
      {"three points", "x_m,y_m\n0,0\n1,0\n2,0\n", false, 1.0,
       ":4: only 3 distinct waypoints, a path needs at least 4"},
      {"duplicate", "x_m,y_m\n0,0\n1,0\n2,0\n3,0\n4,0\n5,1\n5,1\n6,2\n", false, 1.0,
       ":8: duplicate consecutive point (same as line 7)"},
      {"zero-length segment", "x_m,y_m\n0,0\n1,0\n1.0000000001,0\n2,0\n3,0\n", false, 1.0,
       ":4: zero-length segment from line 3"},
      {"speed 0", "x_m,y_m,speed_mps\n0,0,1\n1,0,0\n2,0,1\n3,0,1\n", false, std::nullopt,
       ":3: speed_mps 0 must be > 0 and <= 100"},
      {"negative speed", "x_m,y_m,speed_mps\n0,0,1\n1,0,1\n2,0,-2\n3,0,1\n", false, std::nullopt,
       ":4: speed_mps -2 must be > 0"},
      {"absurd speed", "x_m,y_m,speed_mps\n0,0,1\n1,0,1\n2,0,1\n3,0,1000\n", false, std::nullopt,
       ":5: speed_mps 1000 must be > 0 and <= 100"},
      {"no speed", "x_m,y_m\n0,0\n1,0\n2,0\n3,0\n", false, std::nullopt,
       ":1: no speed_mps column and no speed_mps given"},
      {"speed twice", "x_m,y_m,speed_mps\n0,0,1\n1,0,1\n2,0,1\n3,0,1\n", false, 2.0,
       ":1: has a speed_mps column and speed_mps is also given"},
      {"curvature beyond the steering limit", square, true, 1.0, "needs steering atan(l κ) = "},
      {"closed path repeating its first point twice", "x_m,y_m\n0,0\n10,0\n10,10\n0,10\n0,0\n0,0\n", true, 1.0,
       ":7: duplicate consecutive point (same as line 6)"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    const std::string file = dir.Write("bad" + std::to_string(k) + ".csv", c.text);
    const std::string message = ErrorOf([&] { PathReference::FromCsv(file, c.closed, c.speed, std::nullopt, 2.5); });
    INFO(c.name << ": " << message);
    CHECK(message.rfind(file + ":", 0) == 0);
    CHECK(message.find(c.expected) != std::string::npos);
    CHECK(message.find('\n') == std::string::npos);
  }
  // The steering message names the line of a waypoint of the square (lines 2..5).
  const std::string file = dir.Write("square.csv", square);
  const std::string steering = ErrorOf([&] { PathReference::FromCsv(file, true, 1.0, std::nullopt, 2.5); });
  CHECK(steering.find("> 1.5 rad for wheelbase 2.5 m") != std::string::npos);
  const char line = steering.at(file.size() + 1);
  CHECK((line >= '2' && line <= '5'));
  // A missing file names the file.
  const std::string missing = (dir.path / "absent.csv").string();
  CHECK(ErrorOf([&] {
          PathReference::FromCsv(missing, false, 1.0, std::nullopt, 2.5);
        }).rfind(missing + ": cannot open path file", 0) == 0);
  // The constructor names waypoints by index.
  std::vector<Waypoint> w = CircleWaypoints(8, 5);
  w[3].speed_mps = 2.0;
  CHECK(ErrorOf([&] {
          PathReference(w, Options(true, std::nullopt));
        }).find("waypoints[3]: every waypoint has a speed or none has") == 0);
}

TEST_CASE("CSV paths: spaces, blank lines and a closing repeat of the first point are accepted", "[path]") {
  const TempDir dir("path-csv");
  std::string loop = " x_m , y_m \n\n";
  std::string repeated = "x_m,y_m\n";
  for (int i = 0; i < 16; ++i) {
    const double theta = kTwoPi * i / 16;
    const std::string row =
        std::to_string(10 * std::cos(theta)) + " , " + std::to_string(10 * std::sin(theta)) + "\r\n";
    loop += row;
    repeated += row;
  }
  repeated += std::to_string(10.0) + "," + std::to_string(0.0) + "\n";
  const PathReference a = PathReference::FromCsv(dir.Write("a.csv", loop), true, 3.0, std::nullopt, 2.5);
  const PathReference b = PathReference::FromCsv(dir.Write("b.csv", repeated), true, 3.0, std::nullopt, 2.5);
  CHECK(a.length_m() == Approx(2 * kPi * 10).epsilon(1e-3));
  CHECK(b.length_m() == a.length_m());
  CHECK(b.samples().size() == a.samples().size());
}

TEST_CASE("the shipped car loop: closed, a few hundred metres, κ ≤ 0.05, v²κ ≤ 3", "[path]") {
  const std::string file = test::SourcePath("configs/paths/car-loop.csv");
  const PathReference loop = PathReference::FromCsv(file, true, std::nullopt, std::nullopt, 2.7);
  // The independent reference, from the file's own waypoints (read here, not by the library): the
  // closed polygon's length and the curvature of the circle through each three consecutive points
  // (1/R = 4·area/(abc)), with the speed column.
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::array<double, 3>> w;
  while (std::getline(in, line)) {
    std::array<double, 3> p{};
    REQUIRE(std::sscanf(line.c_str(), "%lf,%lf,%lf", &p[0], &p[1], &p[2]) == 3);
    w.push_back(p);
  }
  REQUIRE(w.size() > 100);
  const std::size_t n = w.size();
  double polygon = 0, polygon_curvature = 0, polygon_accel = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = w[(i + n - 1) % n];
    const auto& b = w[i];
    const auto& c = w[(i + 1) % n];
    polygon += std::hypot(c[0] - b[0], c[1] - b[1]);
    const double ab = std::hypot(b[0] - a[0], b[1] - a[1]), bc = std::hypot(c[0] - b[0], c[1] - b[1]);
    const double ca = std::hypot(a[0] - c[0], a[1] - c[1]);
    const double cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);  // twice the area
    const double curvature = 2 * std::abs(cross) / (ab * bc * ca);
    polygon_curvature = std::max(polygon_curvature, curvature);
    polygon_accel = std::max(polygon_accel, b[2] * b[2] * curvature);
  }
  double max_curvature = 0, max_accel = 0;
  for (const auto& sample : loop.samples()) {
    max_curvature = std::max(max_curvature, std::abs(sample.curvature_per_m));
    max_accel = std::max(max_accel, sample.speed_mps * sample.speed_mps * std::abs(sample.curvature_per_m));
  }
  std::cout << "path: car-loop.csv: length " << loop.length_m() << " m (polygon " << polygon << "), lap "
            << loop.duration_s() << " s, max κ " << max_curvature << " 1/m (three-point circles " << polygon_curvature
            << "), max v²κ " << max_accel << " m/s² (" << polygon_accel << "), v in [" << loop.speed_range_mps().first
            << ", " << loop.speed_range_mps().second << "] m/s\n";
  // A smooth curve through the waypoints is at least the polygon and, at this spacing (3 m against
  // radii of 20 m and more), longer by well under 1 %.
  CHECK(loop.length_m() >= polygon);
  CHECK(loop.length_m() <= polygon * 1.01);
  // The spline's curvature follows the three-point circles within 15 % at the peak (the spline's
  // second derivative is continuous, the circles' estimate is piecewise).
  CHECK(max_curvature == Approx(polygon_curvature).epsilon(0.15));
  CHECK(max_accel == Approx(polygon_accel).epsilon(0.15));
  // The shipped limits of the file's claim, on both.
  CHECK(polygon > 300);
  CHECK(polygon < 600);
  CHECK(std::max(max_curvature, polygon_curvature) <= 0.05);
  CHECK(std::max(max_accel, polygon_accel) <= 3.0);
}

TEST_CASE("scenario kinds path and double-lane-change", "[path][scenario]") {
  const TempDir dir("path-scenario");
  std::ifstream in(test::Example1());
  nlohmann::json base = nlohmann::json::parse(in);
  std::string csv = "x_m,y_m,speed_mps\n";
  for (int i = 0; i < 24; ++i) {
    const double theta = kTwoPi * i / 24;
    csv += std::to_string(3 * std::cos(theta)) + "," + std::to_string(3 * std::sin(theta)) + ",0.5\n";
  }
  dir.Write("loop.csv", csv);
  fs::create_directories(dir.path / "sub");
  dir.Write("sub/open.csv", "x_m,y_m\n0,0\n1,0\n2,0.1\n3,0.3\n4,0.6\n");

  SECTION("a closed path relative to the scenario file") {
    nlohmann::json doc = base;
    doc["reference"] = {{"kind", "path"}, {"file", "loop.csv"}, {"closed", true}};
    const std::string file = dir.Write("s.json", doc.dump());
    const Scenario s = LoadScenario(file);
    REQUIRE(s.path);
    CHECK(s.path->closed());
    CHECK(!s.EndTime_s());
    const auto r = s.Sample(1.5);
    const auto p = s.path->Sample(1.5, s.vehicle.wheelbase_m);
    CHECK(r.x_m == p.x_m);
    CHECK(r.heading_rad == p.heading_rad);
    const auto op = s.DefaultOperatingPoint(kPi);
    CHECK(op.speed_mps == Approx(0.5));
    CHECK(op.steer_rad == Approx(std::atan(0.2 / 3)).epsilon(1e-2));  // 24 waypoints: κ within 0.6 %
  }
  SECTION("an open path ends; max_lateral_accel_mps2 caps the speed") {
    nlohmann::json doc = base;
    doc["reference"] = {{"kind", "path"},
                        {"file", "sub/open.csv"},
                        {"closed", false},
                        {"speed_mps", 1.0},
                        {"max_lateral_accel_mps2", 0.01}};
    const Scenario s = ParseScenario(doc, (dir.path / "s.json").string());
    REQUIRE(s.EndTime_s());
    CHECK(*s.EndTime_s() == s.path->duration_s());
    for (const auto& sample : s.path->samples())
      CHECK(sample.speed_mps * sample.speed_mps * std::abs(sample.curvature_per_m) <= 0.01 + 1e-12);
  }
  SECTION("double lane change") {
    nlohmann::json doc = base;
    doc["vehicle"]["wheelbase_m"] = 2.7;
    doc["reference"] = {{"kind", "double-lane-change"}, {"speed_mps", 10.0}, {"vehicle_width_m", 1.8}};
    const Scenario s = ParseScenario(doc, "s.json");
    REQUIRE(s.path);
    CHECK(s.path->gates().size() == 3);
    CHECK(s.EndTime_s());
    CHECK(s.Sample(0).x_m == Approx(-20));
  }
  SECTION("the analytic references are unchanged") {
    const Scenario s = LoadScenario(test::Example1());
    CHECK(!s.path);
    CHECK(!s.EndTime_s());
    for (const double t : {0.0, 1.7, 100.0}) {
      CHECK(s.Sample(t).x_m == s.reference.Sample(t, s.vehicle.wheelbase_m).x_m);
      CHECK(s.Sample(t).heading_rad == s.reference.Sample(t, s.vehicle.wheelbase_m).heading_rad);
    }
  }
  SECTION("bad files and keys name reference.file or the key") {
    dir.Write("dup.csv", "x_m,y_m\n0,0\n1,0\n1,0\n2,0\n3,0\n");
    struct Case {
      nlohmann::json reference;
      std::string expected;
    };
    const std::vector<Case> cases = {
        {{{"kind", "path"}, {"file", "dup.csv"}, {"closed", false}, {"speed_mps", 1.0}},
         "s.json: reference.file: " + (dir.path / "dup.csv").string() +
             ":4: duplicate consecutive point (same as line 3)"},
        {{{"kind", "path"}, {"file", "absent.csv"}, {"closed", false}, {"speed_mps", 1.0}},
         "reference.file: " + (dir.path / "absent.csv").string() + ": cannot open path file"},
        {{{"kind", "path"}, {"file", "loop.csv"}, {"closed", "yes"}}, "reference.closed: expected true or false"},
        {{{"kind", "path"}, {"file", "loop.csv"}}, "reference.closed: missing required key"},
        {{{"kind", "path"}, {"file", "loop.csv"}, {"closed", true}, {"speed_mps", 2.0}},
         "has a speed_mps column and speed_mps is also given"},
        {{{"kind", "path"}, {"file", "loop.csv"}, {"closed", true}, {"max_lateral_accel_mps2", 0.0}},
         "reference.max_lateral_accel_mps2: 0.0 violates the rule: must be > 0"},
        {{{"kind", "path"}, {"file", "loop.csv"}, {"closed", true}, {"speeed_mps", 1.0}},
         "reference.speeed_mps: unknown key (did you mean \"speed_mps\"?)"},
        {{{"kind", "double-lane-change"}, {"speed_mps", 10.0}}, "reference.vehicle_width_m: missing required key"},
        {{{"kind", "double-lane-change"}, {"speed_mps", 0.0}, {"vehicle_width_m", 1.8}},
         "reference.speed_mps: 0.0 violates"},
        {{{"kind", "double-lane-change"}, {"speed_mps", 10.0}, {"vehicle_width_m", 1.8}, {"run_in_m", 0.0}},
         "reference.run_in_m: 0.0 violates the rule: must be in [1, 1000]"},
    };
    for (const Case& c : cases) {
      nlohmann::json doc = base;
      doc["reference"] = c.reference;
      const std::string message = ErrorOf([&] { ParseScenario(doc, (dir.path / "s.json").string()); });
      INFO(message);
      CHECK(message.find(c.expected) != std::string::npos);
      CHECK(message.find('\n') == std::string::npos);
    }
  }
}

}  // namespace almmpc
