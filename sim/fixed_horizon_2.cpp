// almmpc — the simulator's fixed-size controller at horizon 2 (the paper's), in a translation unit of its own
// (sim/closed_loop.h, SimulateFixedHorizon).
#include "sim/closed_loop.h"

namespace almmpc::closed_loop {

template SimulationResult SimulateFixedHorizon<2>(const Scenario&, Schedule<double>&, const SimulationOptions&,
                                                  const ControllerConfig<double>&);

}  // namespace almmpc::closed_loop
