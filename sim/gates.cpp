#include "sim/gates.h"

#include <algorithm>
#include <cmath>

namespace almmpc {

double GateIntrusion(const Gate& gate, const std::vector<TraceRow>& trace, double wheelbase_m, double width_m) {
  double worst = 0;
  for (const TraceRow& r : trace) {
    const double c = std::cos(r.vehicle[2]), sn = std::sin(r.vehicle[2]);
    for (const double along : {0.0, wheelbase_m}) {
      for (const double side : {-0.5 * width_m, 0.5 * width_m}) {
        const double x = r.vehicle[0] + along * c - side * sn, y = r.vehicle[1] + along * sn + side * c;
        if (x < gate.x_start_m || x > gate.x_end_m) continue;
        worst = std::max(worst, std::abs(y - gate.y_center_m) - 0.5 * gate.width_m);
      }
    }
  }
  return worst;
}

CorridorExtent BodyCorridor(const std::vector<TraceRow>& trace, double wheelbase_m, double width_m) {
  CorridorExtent extent;
  for (const TraceRow& r : trace) {
    const double e = r.lateral_error_m, c = std::cos(r.track_heading_error_rad),
                 sn = std::sin(r.track_heading_error_rad);
    for (const double along : {0.0, wheelbase_m}) {
      for (const double side : {-0.5 * width_m, 0.5 * width_m}) {
        const double offset = std::abs(e + along * sn + side * c);
        if (offset > extent.max_edge_offset_m) extent = {offset, r.t_s};
      }
    }
  }
  return extent;
}

}  // namespace almmpc
