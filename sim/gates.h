// almmpc — the lane change's cone gates against the vehicle's body over a trace.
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

}  // namespace almmpc
