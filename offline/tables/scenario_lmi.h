// almmpc — a scenario's LMI (19): the glue between the scenario layer and the LMI layer, so that
// neither includes the other (the LMI layer knows only LmiParameters and LmiOptions).
#pragma once

#include "offline/lmi/barrier_solver.h"
#include "offline/lmi/lmi_problem.h"
#include "offline/lmi/lmi_solver.h"
#include "offline/scenario/scenario.h"
#include "online/model.h"

namespace almmpc {

/// The scenario constants that LMI (19) depends on: vehicle, Q1, Q2, γ̄, Δ_u, M_u, multiplier.
LmiParameters LmiParametersFromScenario(const Scenario& scenario);

/// Assembles and solves (19) at one operating point with the scenario's objective and margin.
LmiSolution SolveLmiAt(const Scenario& scenario, const OperatingPoint<double>& op, BarrierSolver& solver,
                       const LmiVariables* warm_start = nullptr);

}  // namespace almmpc
