// almmpc — recorded paths as references: a C² cubic spline through waypoints, resampled by arc
// length, with a speed profile, a time parametrisation and closest-point projection; the ISO
// 3888-1 double lane change as a built-in path.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "online/path_sample.h"
#include "online/path_table.h"
#include "online/reference.h"

namespace almmpc {

/// One waypoint of a path; `speed_mps` is the desired speed there (all waypoints have one, or
/// none has).
struct Waypoint {
  double x_m = 0;
  double y_m = 0;
  std::optional<double> speed_mps;
};

/// How the curvature of a path follows its waypoints (scenario key `reference.fit`).
/// kSpline: the C² spline's own curvature; where an arc meets a straight it rings, above the arc's
/// and below the straight's (docs/tracking.md "Fit"). kBoundedCurvature: the same spline (positions
/// and headings), its curvature bounded on each segment by the three-point-circle curvatures of
/// the segment's two waypoints, so it stays within what the waypoints show.
enum class PathFit { kSpline, kBoundedCurvature };

/// How a path is built from its waypoints.
struct PathOptions {
  /// A closed path joins the last waypoint to the first with a periodic spline and is driven
  /// lap after lap; an open path ends in a stop at its last waypoint.
  bool closed = false;
  /// Constant speed, when the waypoints carry none (giving both is an error).
  std::optional<double> speed_mps;
  /// Optional cap on the lateral acceleration: v(s) ≤ sqrt(a / |κ(s)|).
  std::optional<double> max_lateral_accel_mps2;
  /// l, to check that the path's steering δ_d = atan(l κ) stays below 1.5 rad.
  double wheelbase_m = 0.2;
  PathFit fit = PathFit::kSpline;
};

/// The closest point of a path to a position (online/path_table.h: one type for the simulator and
/// the firmware's route table).
using PathProjection = PathFoot<double>;

/// One gate of a cone track: the vehicle's body must stay inside |y − y_center| ≤ width / 2
/// for x in [x_start, x_end].
struct Gate {
  std::string section;
  double x_start_m = 0;
  double x_end_m = 0;
  double y_center_m = 0;
  double width_m = 0;
};

/// A path through waypoints, travelled at a speed profile v(s) > 0.
///
/// Geometry: cubic splines x(u), y(u) through the waypoints in the chord-length parameter u
/// (natural end conditions for an open path, periodic for a closed one), so the path is C²;
/// it is then resampled at equal arc-length steps Δs ≈ 0.1 m (finer for short or tightly
/// curved paths) into a table of s_i, x_i, y_i, φ_i = atan2(y', x') (unwrapped),
/// κ_i = (x'y'' − y'x'')/(x'² + y'²)^{3/2}, v_i.
///
/// Speed: waypoint speeds interpolated linearly in s, or the constant speed, then capped by
/// v ≤ sqrt(a/|κ|) when a lateral-acceleration limit is given.
///
/// Time: t(s) = ∫₀ˢ ds'/v(s') by the trapezoid rule over the table. A closed path repeats
/// with period duration_s(), its heading growing by the lap's total turn (2πk) per lap. An
/// open path ends in a stop: for t ≥ duration_s() Sample returns the end sample (position,
/// heading, speed, curvature and steering of the last point, never extrapolated); the caller
/// stops there (Scenario::EndTime_s).
class PathReference {
 public:
  /// Builds the path; throws InputError naming the waypoint ("waypoints[6]") and the rule.
  PathReference(const std::vector<Waypoint>& waypoints, const PathOptions& options);

  /// Reads a CSV file of waypoints: a header `x_m,y_m` or `x_m,y_m,speed_mps` (spaces around
  /// names and numbers allowed, blank lines skipped), then one waypoint per line. A closed
  /// path may repeat its first point as its last line: that repeat is dropped. Every problem
  /// is an InputError "<file>:<line>: <rule>".
  static PathReference FromCsv(const std::string& path, bool closed, std::optional<double> speed_mps,
                               std::optional<double> max_lateral_accel_mps2, double wheelbase_m,
                               PathFit fit = PathFit::kSpline);

  /// The ISO 3888-1 double lane change for a vehicle of width b at constant speed, as an open
  /// path along +x: a straight run-in of `run_in_m` before the first gate (x = 0), the five
  /// sections (15, 30, 25, 25, 15 m), a straight run-out of `run_out_m`; quintic blends in
  /// the two transition sections. See docs/tracking.md "Double lane change" for the sources.
  static PathReference DoubleLaneChange(double speed_mps, double vehicle_width_m, double wheelbase_m,
                                        double run_in_m = 20.0, double run_out_m = 20.0);

  /// The reference at time t for a vehicle of wheelbase l: x, y, φ_d (unwrapped), v_d,
  /// κ, δ_d = atan(l κ), φ̇_d = κ v_d.
  ReferenceSample<double> Sample(double t_s, double wheelbase_m) const;
  /// The closest point of the path to (x, y): the nearest sample within ±5 m of arc length
  /// around `s_hint_m` (the whole path when that window's best is at its edge), then the
  /// foot on the neighbouring segments.
  PathProjection Project(double x_m, double y_m, double s_hint_m) const;

  double length_m() const { return samples_.back().s_m; }
  /// Time to the end (open path) or of one lap (closed path).
  double duration_s() const { return samples_.back().t_s; }
  bool closed() const { return closed_; }
  /// (min, max) of v over the path.
  std::pair<double, double> speed_range_mps() const;
  /// (min, max) of δ_d = atan(l κ) over the path.
  std::pair<double, double> steer_range_rad(double wheelbase_m) const;
  /// The cone gates (double lane change); empty for other paths.
  std::vector<Gate> gates() const { return gates_; }
  /// The vehicle width b the gates were laid out for (double lane change); 0 for other paths.
  double vehicle_width_m() const { return vehicle_width_m_; }

  /// One row of the arc-length table.
  struct PathSample {
    double s_m = 0, t_s = 0, x_m = 0, y_m = 0, heading_rad = 0, curvature_per_m = 0, speed_mps = 0;
    std::size_t waypoint = 0;  ///< the nearest waypoint's index (for messages)
  };
  const std::vector<PathSample>& samples() const { return samples_; }
  /// The arc-length table as online/path_table.h reads it (Sample and Project go through it, as
  /// the route that `almmpc codegen --path` emits does). Valid while this path lives.
  PathView<double> View() const;
  /// How messages name waypoint i: "<file>:<line>" for a CSV path, "waypoints[i]" otherwise.
  const std::string& WaypointName(std::size_t i) const { return waypoint_names_.at(i); }

 private:
  struct WaypointNames;
  PathReference() = default;
  // Validates the waypoints (throws InputError naming one) and drops a closed path's repeat of its
  // first point at the end.
  static void CheckWaypoints(std::vector<Waypoint>* waypoints, const PathOptions& options, const WaypointNames& names);
  // Validates the waypoints and builds the tables; `names` labels waypoints in messages.
  void Build(std::vector<Waypoint> waypoints, const PathOptions& options, const WaypointNames& names);

  std::vector<PathSample> samples_;
  std::vector<PathPoint<double>> points_;  ///< samples_ without the waypoint index: View()'s table
  std::vector<std::string> waypoint_names_;
  std::vector<Gate> gates_;
  double vehicle_width_m_ = 0;
  bool closed_ = false;
  double lap_turn_rad_ = 0;  // φ(L) − φ(0): 2πk for a closed path
};

}  // namespace almmpc
