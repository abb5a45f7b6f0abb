#include "sim/step_report.h"

#include <cmath>
#include <string>
#include <vector>

#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "online/controller.h"
#include "sim/simulator.h"

namespace almmpc {
namespace {

template <int P>
nlohmann::json StepReportP(const Scenario& s, Schedule<double>& schedule, SolverKind solver, double phi_rad,
                           const std::array<double, 3>& error) {
  Controller<P, double> controller(ControllerConfigFromScenario(s, solver), schedule);
  const OperatingPoint<double> op = s.DefaultOperatingPoint(phi_rad);
  ReferenceSample<double> ref;
  ref.heading_rad = op.heading_rad;
  ref.speed_mps = op.speed_mps;
  ref.steer_rad = op.steer_rad;
  // The sample's contract δ_d = atan(l κ) (the slip feedforward reads κ).
  ref.curvature_per_m = std::tan(op.steer_rad) / s.vehicle.wheelbase_m;
  ref.heading_rate_radps = ref.curvature_per_m * op.speed_mps;
  const StepResult<P, double> r = controller.Step(ref, StateVector<double>(error[0], error[1], error[2]), true);
  // An object's keys print sorted, whatever the order here.
  return nlohmann::json::object({{"solver", SolverName(solver)},
                                 {"alm_safeguard", AlmSafeguardName(s.alm.safeguard)},
                                 {"phi_rad", op.heading_rad},
                                 {"speed_mps", op.speed_mps},
                                 {"steer_rad", op.steer_rad},
                                 {"W", MatrixToJson(r.entry.W)},
                                 {"K", MatrixToJson(r.entry.K)},
                                 {"alpha_u", r.entry.alpha_u},
                                 {"f", r.solver.f},
                                 {"U", std::vector<double>(r.U.data(), r.U.data() + r.U.size())},
                                 {"u", {r.u[0], r.u[1]}},
                                 {"u_quantized", {r.u_quantized[0], r.u_quantized[1]}},
                                 {"mu", r.mu},
                                 {"lambda", r.solver.lambda},
                                 {"lambda_lower", r.solver.lambda_lower},
                                 {"cost", r.solver.cost},
                                 {"iterations", r.solver.iterations},
                                 {"status", StepStatusName(r.status)},
                                 {"solver_status", SolverStatusName(r.solver.status)},
                                 {"fallback", FallbackInputName(r.fallback)},
                                 {"limits_active",
                                  {{"steer", (r.limits_active & kLimitSteer) != 0},
                                   {"steer_rate", (r.limits_active & kLimitSteerRate) != 0},
                                   {"speed", (r.limits_active & kLimitSpeed) != 0}}},
                                 {"projected", r.projected},
                                 {"schedule_status", ScheduleStatusName(r.schedule_status)}});
}

}  // namespace

nlohmann::json StepReport(const Scenario& s, Schedule<double>& schedule, SolverKind solver, double phi_rad,
                          const std::array<double, 3>& error) {
  switch (s.horizon) {
    case 1:
      return StepReportP<1>(s, schedule, solver, phi_rad, error);
    case 2:
      return StepReportP<2>(s, schedule, solver, phi_rad, error);
    default:
      throw InputError("horizon: " + std::to_string(s.horizon) + " is not supported by step (1, 2)");
  }
}

}  // namespace almmpc
