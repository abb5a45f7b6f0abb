// almmpc — the simulator's fixed-size controller at horizon 5 (kPreviewHorizons[0]), in a translation unit of its own
// (sim/closed_loop.h, SimulateFixedHorizon).
#include "sim/closed_loop.h"

namespace almmpc::closed_loop {

template SimulationResult SimulateFixedHorizon<kPreviewHorizons[0]>(const Scenario&, Schedule<double>&,
                                                                    const SimulationOptions&,
                                                                    const ControllerConfig<double>&);

}  // namespace almmpc::closed_loop
