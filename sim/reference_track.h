// almmpc — the geometric track of a scenario's reference: lateral and heading error measured to
// the closest point of the path (not against the time-indexed reference sample), and progress
// along it (laps of a closed path, the end of an open one).
#pragma once

#include <memory>

#include "offline/scenario/path_reference.h"
#include "offline/scenario/scenario.h"

namespace almmpc {

/// Where the vehicle is relative to the track at one sample.
struct TrackPosition {
  double s_m = 0;                ///< arc length of the closest point.
  double lateral_m = 0;          ///< signed distance from the track, > 0 to the left of its direction.
  double heading_error_rad = 0;  ///< vehicle heading − track heading there, wrapped to (−π, π].
  double progress_m = 0;         ///< arc length travelled since the start (grows over laps).
  bool beyond_end = false;       ///< open track: past its end point.
};

/// The track of a scenario: its path for `path` and `double-lane-change`; for the analytic
/// references a path through their samples over one period (closed: the circle, and the
/// figure-eight when its frequencies are commensurate) or over `span_s` (open), built with the
/// same spline, so one projection serves every kind. Stateful: each Locate starts its search
/// at the previous closest point, as a vehicle's tracker does.
class ReferenceTrack {
 public:
  ReferenceTrack(const Scenario& scenario, double span_s);
  TrackPosition Locate(double x_m, double y_m, double heading_rad);
  double length_m() const { return path_->length_m(); }
  bool closed() const { return path_->closed(); }
  /// The path the track projects on (shared, immutable).
  std::shared_ptr<const PathReference> path() const { return path_; }

 private:
  std::shared_ptr<const PathReference> path_;
  double hint_m_ = 0;
  double progress_m_ = 0;
  bool started_ = false;
};

}  // namespace almmpc
