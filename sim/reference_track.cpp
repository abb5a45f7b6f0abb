#include "sim/reference_track.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "online/constants.h"
#include "online/model.h"

namespace almmpc {
namespace {

// Waypoints of an analytic reference's track: the spline through them is within ~1e-6 m of the
// analytic curve (the path tests measure 5e-5 relative curvature error with 256 waypoints on a circle).
constexpr int kTrackWaypoints = 1024;

std::shared_ptr<const PathReference> AnalyticTrack(const Scenario& s, double span_s) {
  const double period = s.reference.PeriodS();  // 0: a figure-eight that never closes
  const bool closed = period > 0;
  const double span = closed ? period : std::max(span_s, s.vehicle.sample_time_s);
  std::vector<Waypoint> waypoints;
  const int n = closed ? kTrackWaypoints : kTrackWaypoints + 1;  // a closed track does not repeat its start
  waypoints.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const ReferenceSample<double> r = s.Sample(span * i / kTrackWaypoints);
    waypoints.push_back({r.x_m, r.y_m, r.speed_mps});
  }
  PathOptions options;
  options.closed = closed;
  options.wheelbase_m = s.vehicle.wheelbase_m;
  return std::make_shared<const PathReference>(waypoints, options);
}

}  // namespace

ReferenceTrack::ReferenceTrack(const Scenario& scenario, double span_s)
    : path_(scenario.path ? scenario.path : AnalyticTrack(scenario, span_s)) {}

TrackPosition ReferenceTrack::Locate(double x_m, double y_m, double heading_rad) {
  const PathProjection p = path_->Project(x_m, y_m, hint_m_);
  TrackPosition out;
  out.s_m = p.s_m;
  out.lateral_m = p.lateral_m;
  out.heading_error_rad = WrapAngle(heading_rad - p.heading_rad);
  out.beyond_end = p.beyond_end;
  if (started_) {
    double ds = p.s_m - hint_m_;
    const double length = path_->length_m();
    if (path_->closed()) ds -= length * std::round(ds / length);  // across the seam of a lap
    progress_m_ += ds;
  }
  started_ = true;
  hint_m_ = p.s_m;
  out.progress_m = progress_m_;
  return out;
}

}  // namespace almmpc
