// almmpc — one controller step as the JSON of `almmpc step`.
#pragma once

#include <array>

#include <nlohmann/json.hpp>

#include "offline/scenario/scenario.h"
#include "online/schedule.h"
#include "online/solver_result.h"

namespace almmpc {

/// One controller step at heading φ (the reference's speed and steering there) and error x,
/// as the JSON of `almmpc step`.
nlohmann::json StepReport(const Scenario& scenario, Schedule<double>& schedule, SolverKind solver, double phi_rad,
                          const std::array<double, 3>& error);

}  // namespace almmpc
