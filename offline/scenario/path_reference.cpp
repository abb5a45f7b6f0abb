#include "offline/scenario/path_reference.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <sstream>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include "offline/scenario/input_error.h"
#include "offline/scenario/json_reader.h"

namespace almmpc {

// How waypoints are named in messages: a CSV file's "path.csv:7" / "line 7", or the
// constructor's "waypoints[6]" / "waypoints[6]"; `whole` names the input as a whole (the
// header line of a file).
struct PathReference::WaypointNames {
  std::function<std::string(std::size_t)> prefix;
  std::function<std::string(std::size_t)> ref;
  std::string whole;
};

namespace {

// Same limit as the scenario's steering rule: cos² δ_d divides B_k(3,2).
constexpr double kMaxSteerRad = 1.5;
constexpr double kMaxSpeedMps = 100;
constexpr double kMaxCoordinateM = 1e6;
constexpr double kMaxLateralAccelMps2 = 100;
constexpr double kMinWheelbaseM = 1e-3, kMaxWheelbaseM = 100;
// Shorter segments are a recording glitch, and a chord-length spline through them has
// unbounded derivatives.
constexpr double kMinSegmentM = 1e-6;
constexpr std::size_t kMinWaypoints = 4;
// The arc-length table: Δs = 0.1 m, but at least kMinSamples samples per path (a 5 m circle
// gets 2.5 mm) and at most kMaxSampleTurnRad of heading change per sample, bounded by
// kMaxSamples (then Δs grows).
constexpr double kTargetSpacingM = 0.1;
constexpr double kMinSamples = 2000;
constexpr double kMaxSampleTurnRad = 0.05;
constexpr double kMaxSamples = 1e6;
// Sub-steps of the arc-length integration per sample interval (Simpson's rule on each).
constexpr double kSubStepsPerSample = 4;

std::string Format(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

// x(u) (or y(u)) as a cubic spline in second-derivative form: knot values f_i and second
// derivatives M_i; segment i spans [u_i, u_i + h_i], closed splines wrap from knot n−1 to 0.
struct Spline {
  std::vector<double> f, m;
};

struct SplinePoint {
  double x, y, dx, dy, ddx, ddy;
};

// Solves for M: h_{i−1} M_{i−1} + 2 (h_{i−1} + h_i) M_i + h_i M_{i+1} = 6 (Δ_i − Δ_{i−1}),
// Δ_i = (f_{i+1} − f_i)/h_i; natural ends (M_0 = M_{n−1} = 0) for an open spline, indices
// modulo n for a closed one (a cyclic tridiagonal system).
Spline FitSpline(const std::vector<double>& f, const std::vector<double>& h, bool closed) {
  const int n = static_cast<int>(f.size());
  Spline spline{f, std::vector<double>(n, 0.0)};
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  auto at = [&](int i) { return f[(i + n) % n]; };
  for (int i = 0; i < n; ++i) {
    if (!closed && (i == 0 || i == n - 1)) {
      entries.emplace_back(i, i, 1.0);
      continue;
    }
    const double h0 = h[(i - 1 + n) % n], h1 = h[i];
    entries.emplace_back(i, (i - 1 + n) % n, h0);
    entries.emplace_back(i, i, 2 * (h0 + h1));
    entries.emplace_back(i, (i + 1) % n, h1);
    rhs[i] = 6 * ((at(i + 1) - at(i)) / h1 - (at(i) - at(i - 1)) / h0);
  }
  Eigen::SparseMatrix<double> a(n, n);
  a.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(a);  // strictly diagonally dominant: never singular
  const Eigen::VectorXd m = lu.solve(rhs);
  for (int i = 0; i < n; ++i) spline.m[i] = m[i];
  return spline;
}

// Value, first and second derivative of segment i at local parameter t ∈ [0, h].
void EvalSegment(const Spline& s, std::size_t i, double h, double t, double& v, double& d1, double& d2) {
  const std::size_t j = (i + 1) % s.f.size();
  const double f0 = s.f[i], f1 = s.f[j], m0 = s.m[i], m1 = s.m[j];
  const double b = (f1 - f0) / h - h * (2 * m0 + m1) / 6;
  const double d = (m1 - m0) / (6 * h);
  v = f0 + t * (b + t * (m0 / 2 + t * d));
  d1 = b + t * (m0 + 3 * d * t);
  d2 = m0 + 6 * d * t;
}

SplinePoint Eval(const Spline& sx, const Spline& sy, std::size_t i, double h, double t) {
  SplinePoint p{};
  EvalSegment(sx, i, h, t, p.x, p.dx, p.ddx);
  EvalSegment(sy, i, h, t, p.y, p.dy, p.ddy);
  return p;
}

double Speed(const SplinePoint& p) { return std::hypot(p.dx, p.dy); }
double Curvature(const SplinePoint& p) {
  const double v = Speed(p);
  return (p.dx * p.ddy - p.dy * p.ddx) / (v * v * v);
}

std::string Trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

std::string Quoted(const std::string& text) {
  return "\"" + (text.size() > 40 ? text.substr(0, 37) + "..." : text) + "\"";
}

// The arc length s(t) of the spline by Simpson's rule on sub-steps (`dense`: segment, parameter,
// s), s at each knot (`knot_s`), the whole length and the largest curvature seen.
struct DenseArc {
  std::size_t segment;
  double t, s;
};
struct ArcLength {
  std::vector<DenseArc> dense;
  std::vector<double> knot_s;
  double length = 0, max_curvature = 0;
};

ArcLength IntegrateArcLength(const Spline& sx, const Spline& sy, const std::vector<double>& h, std::size_t segments,
                             double chord) {
  const double sub_m = std::max(chord / (kMaxSamples * kSubStepsPerSample),
                                std::min(kTargetSpacingM, chord / kMinSamples) / kSubStepsPerSample);
  ArcLength out;
  std::vector<DenseArc>& dense = out.dense;
  std::vector<double>& knot_s = out.knot_s;
  knot_s.assign(segments + 1, 0.0);
  double s = 0, max_curvature = 0;
  for (std::size_t i = 0; i < segments; ++i) {
    knot_s[i] = s;
    const int steps = std::max(2, static_cast<int>(std::ceil(h[i] / sub_m)));
    const double dt = h[i] / steps;
    double speed_left = Speed(Eval(sx, sy, i, h[i], 0.0));
    dense.push_back({i, 0.0, s});
    for (int k = 0; k < steps; ++k) {
      const SplinePoint mid = Eval(sx, sy, i, h[i], (k + 0.5) * dt);
      const SplinePoint right = Eval(sx, sy, i, h[i], (k + 1) * dt);
      s += dt / 6 * (speed_left + 4 * Speed(mid) + Speed(right));
      speed_left = Speed(right);
      max_curvature = std::max({max_curvature, std::abs(Curvature(mid)), std::abs(Curvature(right))});
      dense.push_back({i, (k + 1) * dt, s});
    }
  }
  knot_s[segments] = s;
  out.length = s;
  out.max_curvature = max_curvature;
  return out;
}

}  // namespace

PathReference::PathReference(const std::vector<Waypoint>& waypoints, const PathOptions& options) {
  WaypointNames names;
  names.prefix = [](std::size_t i) { return "waypoints[" + std::to_string(i) + "]"; };
  names.ref = names.prefix;
  names.whole = "waypoints";
  Build(waypoints, options, names);
}

void PathReference::CheckWaypoints(std::vector<Waypoint>* waypoints, const PathOptions& options,
                                   const WaypointNames& names) {
  std::vector<Waypoint>& w = *waypoints;
  const bool closed = options.closed;
  const std::string& whole = names.whole;
  if (!(options.wheelbase_m >= kMinWheelbaseM && options.wheelbase_m <= kMaxWheelbaseM)) {
    throw InputError(whole + ": wheelbase " + Format(options.wheelbase_m) + " m must be in [0.001, 100]");
  }
  if (options.max_lateral_accel_mps2 &&
      !(*options.max_lateral_accel_mps2 > 0 && *options.max_lateral_accel_mps2 <= kMaxLateralAccelMps2)) {
    throw InputError(whole + ": max_lateral_accel_mps2 " + Format(*options.max_lateral_accel_mps2) +
                     " must be > 0 and <= 100");
  }
  if (options.speed_mps && !(*options.speed_mps > 0 && *options.speed_mps <= kMaxSpeedMps)) {
    throw InputError(whole + ": speed_mps " + Format(*options.speed_mps) +
                     " must be > 0 and <= 100 (v_d = 0 makes the error model uncontrollable)");
  }
  const bool waypoint_speeds = !w.empty() && w[0].speed_mps.has_value();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (!std::isfinite(w[i].x_m) || !std::isfinite(w[i].y_m) || std::abs(w[i].x_m) > kMaxCoordinateM ||
        std::abs(w[i].y_m) > kMaxCoordinateM) {
      throw InputError(names.prefix(i) + ": coordinates must be finite and |x|, |y| <= 1e+06 m");
    }
    if (w[i].speed_mps.has_value() != waypoint_speeds) {
      throw InputError(names.prefix(i) + ": every waypoint has a speed or none has");
    }
    if (waypoint_speeds && !(*w[i].speed_mps > 0 && *w[i].speed_mps <= kMaxSpeedMps)) {
      throw InputError(names.prefix(i) + ": speed_mps " + Format(*w[i].speed_mps) +
                       " must be > 0 and <= 100 (v_d = 0 makes the error model uncontrollable)");
    }
  }
  if (waypoint_speeds && options.speed_mps) {
    throw InputError(whole + ": has a speed_mps column and speed_mps is also given (give one of them)");
  }
  if (!waypoint_speeds && !options.speed_mps) {
    throw InputError(whole + ": no speed_mps column and no speed_mps given (the reference needs v_d > 0)");
  }
  for (std::size_t i = 1; i < w.size(); ++i) {
    if (w[i].x_m == w[i - 1].x_m && w[i].y_m == w[i - 1].y_m) {
      throw InputError(names.prefix(i) + ": duplicate consecutive point (same as " + names.ref(i - 1) + ")");
    }
    const double length = std::hypot(w[i].x_m - w[i - 1].x_m, w[i].y_m - w[i - 1].y_m);
    if (length < kMinSegmentM) {
      throw InputError(names.prefix(i) + ": zero-length segment from " + names.ref(i - 1) + " (" + Format(length) +
                       " m < 1e-06 m)");
    }
  }
  // A closed path may repeat its first point at the end (a recorded lap does): dropped.
  const bool repeats_first = w.size() > 1 && w.back().x_m == w.front().x_m && w.back().y_m == w.front().y_m;
  if (closed && repeats_first) w.pop_back();
  if (w.size() < kMinWaypoints) {
    throw InputError((w.empty() ? whole : names.prefix(w.size() - 1)) + ": only " + std::to_string(w.size()) +
                     " distinct waypoints, a path needs at least 4");
  }
  const std::size_t n = w.size();
  if (closed) {
    const double closing = std::hypot(w[0].x_m - w[n - 1].x_m, w[0].y_m - w[n - 1].y_m);
    if (closing < kMinSegmentM) {
      throw InputError(names.prefix(n - 1) + ": zero-length closing segment to " + names.ref(0) + " (" +
                       Format(closing) + " m < 1e-06 m)");
    }
  }
}

namespace {

// The spline parameter t in a's segment where s(t) = target: linear between the dense samples a
// and b (they lie in one segment; a knot repeats s with zero length), then one Newton step on
// s(t) = target (s by Simpson's rule from a).
double ParameterAt(const Spline& sx, const Spline& sy, const std::vector<double>& h, const DenseArc& a,
                   const DenseArc& b, double target) {
  const std::size_t segment = a.segment;
  const double t = a.t + std::clamp((target - a.s) / (b.s - a.s), 0.0, 1.0) * (b.t - a.t);
  const double s_left = Speed(Eval(sx, sy, segment, h[segment], a.t));
  const double s_mid = Speed(Eval(sx, sy, segment, h[segment], 0.5 * (a.t + t)));
  const double s_right = Speed(Eval(sx, sy, segment, h[segment], t));
  const double s_t = a.s + (t - a.t) / 6 * (s_left + 4 * s_mid + s_right);
  return std::clamp(t + (target - s_t) / s_right, a.t, b.t);
}

// The reference speed at fraction `along` of `segment`: the path's constant speed, or linear in s
// between the segment's waypoints; capped by the lateral acceleration limit at curvature κ.
double SpeedAt(const std::vector<Waypoint>& w, const PathOptions& options, std::size_t segment, double along,
               double curvature_per_m) {
  const std::size_t next = (segment + 1) % w.size();
  double v = options.speed_mps ? *options.speed_mps
                               : *w[segment].speed_mps + along * (*w[next].speed_mps - *w[segment].speed_mps);
  if (options.max_lateral_accel_mps2 && curvature_per_m != 0) {
    v = std::min(v, std::sqrt(*options.max_lateral_accel_mps2 / std::abs(curvature_per_m)));
  }
  return v;
}

// The signed curvature of the circle through three points (0 when they are collinear).
double CircleCurvature(const Waypoint& a, const Waypoint& b, const Waypoint& c) {
  const double cross = (b.x_m - a.x_m) * (c.y_m - a.y_m) - (b.y_m - a.y_m) * (c.x_m - a.x_m);
  const double ab = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m), bc = std::hypot(c.x_m - b.x_m, c.y_m - b.y_m);
  return 2 * cross / (ab * bc * std::hypot(c.x_m - a.x_m, c.y_m - a.y_m));
}

// Per waypoint, the curvature the waypoints show there: the circle through it and its two
// neighbours (an open path's end waypoints take their neighbour's).
std::vector<double> WaypointCurvatures(const std::vector<Waypoint>& w, bool closed) {
  const std::size_t n = w.size();
  std::vector<double> c(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!closed && (i == 0 || i == n - 1)) continue;
    c[i] = CircleCurvature(w[(i + n - 1) % n], w[i], w[(i + 1) % n]);
  }
  if (!closed) c[0] = c[1], c[n - 1] = c[n - 2];
  return c;
}

// kBoundedCurvature: the spline's curvature on `segment` held between the curvatures its two
// waypoints show, which removes the spline's ringing where an arc meets a straight.
double BoundedCurvature(double curvature_per_m, const std::vector<double>& waypoint_curvature, std::size_t segment) {
  const double a = waypoint_curvature[segment], b = waypoint_curvature[(segment + 1) % waypoint_curvature.size()];
  return std::clamp(curvature_per_m, std::min(a, b), std::max(a, b));
}

// Closes a lap (the last sample is the first again; the lap's turn is exactly 2πk) and times the
// samples (trapezoidal in 1/v over Δs). Returns the turn from the first sample to the last.
double FinishSamples(std::vector<PathReference::PathSample>* samples, bool closed, double ds) {
  std::vector<PathReference::PathSample>& p = *samples;
  const std::size_t count = p.size() - 1;
  double lap_turn_rad = p[count].heading_rad - p[0].heading_rad;
  if (closed) {
    lap_turn_rad = 2 * kPi * std::round(lap_turn_rad / (2 * kPi));
    p[count].x_m = p[0].x_m;
    p[count].y_m = p[0].y_m;
    p[count].heading_rad = p[0].heading_rad + lap_turn_rad;
  }
  for (std::size_t k = 1; k <= count; ++k) {
    p[k].t_s = p[k - 1].t_s + 0.5 * ds * (1 / p[k - 1].speed_mps + 1 / p[k].speed_mps);
  }
  return lap_turn_rad;
}

}  // namespace

void PathReference::Build(std::vector<Waypoint> w, const PathOptions& options, const WaypointNames& names) {
  closed_ = options.closed;
  CheckWaypoints(&w, options, names);
  const std::size_t n = w.size();
  const std::size_t segments = closed_ ? n : n - 1;
  waypoint_names_.clear();
  for (std::size_t i = 0; i < n; ++i) waypoint_names_.push_back(names.prefix(i));

  // Chord-length parameter, then the two splines.
  std::vector<double> h(n, 1.0), xs(n), ys(n);
  for (std::size_t i = 0; i < n; ++i) {
    xs[i] = w[i].x_m;
    ys[i] = w[i].y_m;
  }
  for (std::size_t i = 0; i < segments; ++i) {
    const std::size_t j = (i + 1) % n;
    h[i] = std::hypot(w[j].x_m - w[i].x_m, w[j].y_m - w[i].y_m);
  }
  const Spline sx = FitSpline(xs, h, closed_), sy = FitSpline(ys, h, closed_);
  double chord = 0;
  for (std::size_t i = 0; i < segments; ++i) chord += h[i];

  // Arc length s(u) by Simpson's rule on sub-steps, and the largest curvature seen.
  const ArcLength arc = IntegrateArcLength(sx, sy, h, segments, chord);
  const std::vector<DenseArc>& dense = arc.dense;
  const std::vector<double>& knot_s = arc.knot_s;
  const double length = arc.length, max_curvature = arc.max_curvature;

  // The arc-length table: N + 1 samples at equal Δs = L/N.
  double spacing = std::min(kTargetSpacingM, length / kMinSamples);
  if (max_curvature > 0) spacing = std::min(spacing, kMaxSampleTurnRad / max_curvature);
  const std::size_t count =
      static_cast<std::size_t>(std::min(kMaxSamples, std::max(kMinSamples, std::ceil(length / spacing))));
  const double ds = length / count;
  const bool bounded = options.fit == PathFit::kBoundedCurvature;
  const std::vector<double> waypoint_curvature = bounded ? WaypointCurvatures(w, closed_) : std::vector<double>{};
  samples_.assign(count + 1, PathSample{});
  std::size_t d = 0;
  for (std::size_t k = 0; k <= count; ++k) {
    const double target = k == count ? length : k * ds;
    while (d + 2 < dense.size() && dense[d + 1].s <= target) ++d;
    // dense[d] and dense[d+1] lie in one segment (a knot repeats s with zero length): take
    // the parameter by linear interpolation, then one Newton step on s(t) = target.
    const std::size_t segment = dense[d].segment;
    const SplinePoint p = Eval(sx, sy, segment, h[segment], ParameterAt(sx, sy, h, dense[d], dense[d + 1], target));
    PathSample& out = samples_[k];
    out.s_m = target;
    out.x_m = p.x;
    out.y_m = p.y;
    out.curvature_per_m = bounded ? BoundedCurvature(Curvature(p), waypoint_curvature, segment) : Curvature(p);
    const double raw_heading = std::atan2(p.dy, p.dx);
    out.heading_rad =
        k == 0 ? raw_heading
               : UnwrapNear(raw_heading, samples_[k - 1].heading_rad +
                                             0.5 * (samples_[k - 1].curvature_per_m + out.curvature_per_m) * ds);
    // Nearest waypoint, for messages; the speed is interpolated linearly in s between knots.
    const double span = knot_s[segment + 1] - knot_s[segment];
    const double along = std::clamp((target - knot_s[segment]) / span, 0.0, 1.0);
    const std::size_t nearest = (along < 0.5 ? segment : segment + 1) % n;
    out.waypoint = nearest;
    if (std::abs(std::atan(options.wheelbase_m * out.curvature_per_m)) > kMaxSteerRad) {
      throw InputError(names.prefix(nearest) + ": curvature " + Format(out.curvature_per_m) +
                       " 1/m near this waypoint needs steering atan(l κ) = " +
                       Format(std::atan(options.wheelbase_m * std::abs(out.curvature_per_m))) +
                       " rad > 1.5 rad for wheelbase " + Format(options.wheelbase_m) + " m");
    }
    out.speed_mps = SpeedAt(w, options, segment, along, out.curvature_per_m);
  }
  lap_turn_rad_ = FinishSamples(&samples_, closed_, ds);
  points_.clear();
  for (const PathSample& q : samples_)
    points_.push_back({q.s_m, q.t_s, q.x_m, q.y_m, q.heading_rad, q.curvature_per_m, q.speed_mps});
}

PathView<double> PathReference::View() const {
  return {points_.data(), static_cast<int>(points_.size()), closed_, lap_turn_rad_};
}

ReferenceSample<double> PathReference::Sample(double t_s, double wheelbase_m) const {
  return ToReferenceSample(PathAtTime(View(), t_s, wheelbase_m));
}

PathProjection PathReference::Project(double x_m, double y_m, double s_hint_m) const {
  return PathProject(View(), x_m, y_m, s_hint_m, kPathProjectWindowM);
}

std::pair<double, double> PathReference::speed_range_mps() const {
  const auto [lo, hi] =
      std::minmax_element(samples_.begin(), samples_.end(),
                          [](const PathSample& a, const PathSample& b) { return a.speed_mps < b.speed_mps; });
  return {lo->speed_mps, hi->speed_mps};
}

std::pair<double, double> PathReference::steer_range_rad(double wheelbase_m) const {
  const auto [lo, hi] = std::minmax_element(
      samples_.begin(), samples_.end(),
      [](const PathSample& a, const PathSample& b) { return a.curvature_per_m < b.curvature_per_m; });
  return {std::atan(wheelbase_m * lo->curvature_per_m), std::atan(wheelbase_m * hi->curvature_per_m)};
}

PathReference PathReference::FromCsv(const std::string& path, bool closed, std::optional<double> speed_mps,
                                     std::optional<double> max_lateral_accel_mps2, double wheelbase_m, PathFit fit) {
  const std::string text = ReadInputFile(path, "path");
  std::istringstream in(text);
  std::vector<Waypoint> waypoints;
  std::vector<int> lines;
  std::vector<std::string> columns;
  int header_line = 0, line_number = 0;
  const std::vector<std::string> kColumns = {"x_m", "y_m", "speed_mps"};
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (Trim(line).empty()) continue;
    const std::string where = path + ":" + std::to_string(line_number);
    const std::vector<std::string> fields = SplitFields(line);
    if (columns.empty()) {
      header_line = line_number;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (i >= kColumns.size() || fields[i] != kColumns[i]) {
          throw InputError(where + ": unknown column " + Quoted(fields[i]) +
                           " (the header is x_m,y_m or x_m,y_m,speed_mps)");
        }
      }
      if (fields.size() < 2) {
        throw InputError(where + ": missing column y_m (the header is x_m,y_m or x_m,y_m,speed_mps)");
      }
      columns = fields;
      continue;
    }
    if (fields.size() != columns.size()) {
      throw InputError(where + ": expected " + std::to_string(columns.size()) + " fields (" +
                       (columns.size() == 2 ? "x_m,y_m" : "x_m,y_m,speed_mps") + "), got " +
                       std::to_string(fields.size()));
    }
    double values[3] = {0, 0, 0};
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const char* begin = fields[i].c_str();
      char* end = nullptr;
      errno = 0;
      values[i] = std::strtod(begin, &end);
      if (fields[i].empty() || *end != '\0' || !std::isfinite(values[i])) {
        throw InputError(where + ": " + columns[i] + ": " + Quoted(fields[i]) + " is not a finite number");
      }
    }
    Waypoint waypoint{values[0], values[1], std::nullopt};
    if (columns.size() == 3) waypoint.speed_mps = values[2];
    waypoints.push_back(waypoint);
    lines.push_back(line_number);
  }
  if (columns.empty()) {
    throw InputError(path + ":1: no header line (the header is x_m,y_m or x_m,y_m,speed_mps)");
  }
  WaypointNames names;
  names.prefix = [&](std::size_t i) { return path + ":" + std::to_string(lines[i]); };
  names.ref = [&](std::size_t i) { return "line " + std::to_string(lines[i]); };
  names.whole = path + ":" + std::to_string(header_line);
  PathOptions options;
  options.closed = closed;
  options.speed_mps = speed_mps;
  options.max_lateral_accel_mps2 = max_lateral_accel_mps2;
  options.wheelbase_m = wheelbase_m;
  options.fit = fit;
  PathReference reference;
  reference.Build(std::move(waypoints), options, names);
  return reference;
}

PathReference PathReference::DoubleLaneChange(double speed_mps, double vehicle_width_m, double wheelbase_m,
                                              double run_in_m, double run_out_m) {
  if (!(vehicle_width_m > 0 && vehicle_width_m <= 10)) {
    throw InputError("double lane change: vehicle width " + Format(vehicle_width_m) + " m must be > 0 and <= 10");
  }
  if (!(run_in_m >= 1 && run_in_m <= 1000) || !(run_out_m >= 1 && run_out_m <= 1000)) {
    throw InputError("double lane change: run-in and run-out must be in [1, 1000] m");
  }
  // ISO 3888-1 track (docs/tracking.md "Double lane change" names the source of each number):
  // section lengths 15 / 30 / 25 / 25 / 15 m; gate widths 1.1 b + 0.25, 1.2 b + 0.25,
  // 1.3 b + 0.25 m; the near (right) edge of section 3 lies 3.5 m left of the centre of
  // section 1; the right edge of section 5 is in line with the right edge of section 1.
  const double b = vehicle_width_m;
  const double w1 = 1.1 * b + 0.25, w3 = 1.2 * b + 0.25, w5 = 1.3 * b + 0.25;
  const double y1 = 0, y3 = 3.5 + w3 / 2, y5 = (w5 - w1) / 2;
  const double x1 = 0, x2 = 15, x3 = 45, x4 = 70, x5 = 95, x6 = 110;
  // Quintic smoothstep q(r) = 10r³ − 15r⁴ + 6r⁵: y, y', y'' continuous at both ends, so the
  // curvature is continuous and zero inside the gates.
  auto blend = [](double x, double from_x, double to_x, double from_y, double to_y) {
    const double r = std::clamp((x - from_x) / (to_x - from_x), 0.0, 1.0);
    return from_y + (to_y - from_y) * r * r * r * (10 - 15 * r + 6 * r * r);
  };
  auto centre = [&](double x) {
    if (x <= x2) return y1;
    if (x <= x3) return blend(x, x2, x3, y1, y3);
    if (x <= x4) return y3;
    if (x <= x5) return blend(x, x4, x5, y3, y5);
    return y5;
  };
  constexpr double kStepM = 0.5;
  std::vector<Waypoint> waypoints;
  const int steps = static_cast<int>(std::ceil((run_in_m + x6 + run_out_m) / kStepM));
  for (int k = 0; k <= steps; ++k) {
    const double x = -run_in_m + (run_in_m + x6 + run_out_m) * k / steps;
    waypoints.push_back({x, centre(x), std::nullopt});
  }
  PathOptions options;
  options.closed = false;
  options.speed_mps = speed_mps;
  options.wheelbase_m = wheelbase_m;
  PathReference reference(waypoints, options);
  reference.gates_ = {{"section 1", x1, x2, y1, w1}, {"section 3", x3, x4, y3, w3}, {"section 5", x5, x6, y5, w5}};
  reference.vehicle_width_m_ = b;
  return reference;
}

}  // namespace almmpc
