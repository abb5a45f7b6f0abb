#include "offline/tables/scenario_lmi.h"

namespace almmpc {

LmiParameters LmiParametersFromScenario(const Scenario& s) {
  return LmiParameters{.vehicle = s.vehicle,
                       .q1 = s.q1,
                       .q2 = s.q2,
                       .gamma_bar = s.success_probability,
                       .error_bound = s.error_bound,
                       .range = s.range,
                       .multiplier = s.lmi.multiplier,
                       .input_units = s.input_units};
}

LmiSolution SolveLmiAt(const Scenario& scenario, const OperatingPoint<double>& op, BarrierSolver& solver,
                       const LmiVariables* warm_start) {
  LmiOptions options;
  options.objective = scenario.lmi.objective;
  options.margin = scenario.lmi.margin;
  return SolveLmi(AssembleLmi(LmiParametersFromScenario(scenario), op), options, solver, warm_start);
}

}  // namespace almmpc
