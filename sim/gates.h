// almmpc — the vehicle's body over a trace: against the lane change's cone gates, and the corridor
// it sweeps about the path.
#pragma once

#include <vector>

#include "offline/scenario/path_reference.h"
#include "sim/trace.h"

namespace almmpc {

/// How far the vehicle's body crosses the cone lines of `gate` over the trace (0 when it stays
/// inside): the body is the rectangle of width `width_m` over the wheelbase, from the rear axle
/// (the trace's pose) to the front axle; its four corners are checked at every sample where they
/// lie within the gate's x range. Overhangs beyond the axles are not modelled.
double GateIntrusion(const Gate& gate, const std::vector<TraceRow>& trace, double wheelbase_m, double width_m);

/// The largest distance of the body's edge from the path's centre line over the trace, and when:
/// the body as in GateIntrusion, each corner's offset taken along the normal of the centre line's
/// tangent at the rear axle's closest point (lateral error e, heading error ψ: |e + a sin ψ ± (b/2)
/// cos ψ| for a in {0, l}). On a straight path it is exact; on a curve of radius R it is off by at
/// most about l²/(2R).
struct CorridorExtent {
  double max_edge_offset_m = 0;
  double t_s = 0;
};
CorridorExtent BodyCorridor(const std::vector<TraceRow>& trace, double wheelbase_m, double width_m);

}  // namespace almmpc
