// almmpc — a path's table state as the controller's reference sample, and the sample a
// controller steps on at a time (the scenario's reference_input rule), for firmware that carries
// its route as a generated table (almmpc codegen --path).
#pragma once

#include "online/path_table.h"
#include "online/reference.h"

namespace almmpc {

/// The reference sample of a path's state (its interval fields v̇_d, φ̈_d zero, as a reference's
/// Sample gives them).
template <typename Scalar>
ReferenceSample<Scalar> ToReferenceSample(const PathState<Scalar>& p) {
  ReferenceSample<Scalar> out;
  out.time_s = p.time_s;
  out.x_m = p.x_m;
  out.y_m = p.y_m;
  out.heading_rad = p.heading_rad;
  out.speed_mps = p.speed_mps;
  out.curvature_per_m = p.curvature_per_m;
  out.steer_rad = p.steer_rad;
  out.heading_rate_radps = p.heading_rate_radps;
  return out;
}

/// The sample a controller steps on at time t, as the simulator takes it (Scenario::ControlSample):
/// the path's sample, or with the interval reference input IntervalInput over [t, t + T]; an
/// open path's last sample keeps its own input (no constant input reaches the end point's stop).
template <typename Scalar>
ReferenceSample<Scalar> PathControlSample(const PathView<Scalar>& path, Scalar t_s, Scalar sample_time_s,
                                          Scalar wheelbase_m, bool interval_input) {
  const ReferenceSample<Scalar> now = ToReferenceSample(PathAtTime(path, t_s, wheelbase_m));
  if (!interval_input) return now;
  if (!path.closed && t_s + sample_time_s > path.points[path.count - 1].t_s) return now;
  return IntervalInput(now, ToReferenceSample(PathAtTime(path, t_s + sample_time_s, wheelbase_m)), wheelbase_m);
}

}  // namespace almmpc
