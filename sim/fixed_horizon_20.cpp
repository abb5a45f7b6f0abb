// almmpc — the simulator's fixed-size controller at horizon 20 (kPreviewHorizons[2]), in a translation unit of its own
// (sim/closed_loop.h, SimulateFixedHorizon).
#include "sim/closed_loop.h"

namespace almmpc::closed_loop {

template SimulationResult SimulateFixedHorizon<kPreviewHorizons[2]>(const Scenario&, Schedule<double>&,
                                                                    const SimulationOptions&,
                                                                    const ControllerConfig<double>&);

}  // namespace almmpc::closed_loop
