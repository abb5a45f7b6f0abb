// almmpc — every field of a controller configuration, by name: the one list that converts a
// configuration between scalar types (the double scenario's to the float firmware's) and that
// `almmpc codegen --config` prints into the firmware's configuration header.
#pragma once

#include <type_traits>

#include "online/actuator.h"
#include "online/controller.h"

namespace almmpc {

/// Calls `f(name, a_field, b_field)` for every field of two configurations (of any scalar types,
/// const or not), in one fixed order. `name` is the field's C++ expression from the configuration
/// ("vehicle.wheelbase_m", "q1_diag(0)"): `c.<name> = value;` sets it. The fields are numbers,
/// integers, bools and the enums SolverKind, AlmSafeguard and Discretization.
template <typename ConfigA, typename ConfigB, typename F>
void ZipConfigFields(ConfigA& a, ConfigB& b, F&& f) {
  f("vehicle.wheelbase_m", a.vehicle.wheelbase_m, b.vehicle.wheelbase_m);
  f("vehicle.sample_time_s", a.vehicle.sample_time_s, b.vehicle.sample_time_s);
  f("vehicle.discretization", a.vehicle.discretization, b.vehicle.discretization);
  f("q1_diag(0)", a.q1_diag(0), b.q1_diag(0));
  f("q1_diag(1)", a.q1_diag(1), b.q1_diag(1));
  f("q1_diag(2)", a.q1_diag(2), b.q1_diag(2));
  f("q2_diag(0)", a.q2_diag(0), b.q2_diag(0));
  f("q2_diag(1)", a.q2_diag(1), b.q2_diag(1));
  f("gamma_bar", a.gamma_bar, b.gamma_bar);
  f("quantizer_error_bound", a.quantizer_error_bound, b.quantizer_error_bound);
  f("quantizer_range", a.quantizer_range, b.quantizer_range);
  f("input_units(0)", a.input_units(0), b.input_units(0));
  f("input_units(1)", a.input_units(1), b.input_units(1));
  f("join_distance_m", a.join_distance_m, b.join_distance_m);
  f("solver", a.solver, b.solver);
  f("alm.max_iterations", a.alm.max_iterations, b.alm.max_iterations);
  f("alm.sigma0", a.alm.sigma0, b.alm.sigma0);
  f("alm.rho", a.alm.rho, b.alm.rho);
  f("alm.eta", a.alm.eta, b.alm.eta);
  f("alm.lambda_start_offset", a.alm.lambda_start_offset, b.alm.lambda_start_offset);
  f("alm.safeguard", a.alm.safeguard, b.alm.safeguard);
  f("exact.search.relative_tolerance", a.exact.search.relative_tolerance, b.exact.search.relative_tolerance);
  f("exact.search.lowest_offset_ratio", a.exact.search.lowest_offset_ratio, b.exact.search.lowest_offset_ratio);
  f("exact.search.upper_margin", a.exact.search.upper_margin, b.exact.search.upper_margin);
  f("exact.search.scan_points", a.exact.search.scan_points, b.exact.search.scan_points);
  f("exact.search.max_refine_iterations", a.exact.search.max_refine_iterations, b.exact.search.max_refine_iterations);
  f("exact.search.max_extensions", a.exact.search.max_extensions, b.exact.search.max_extensions);
  f("exact.search.extension_factor", a.exact.search.extension_factor, b.exact.search.extension_factor);
  f("exact.search.max_brackets", a.exact.search.max_brackets, b.exact.search.max_brackets);
  f("newton.max_evaluations", a.newton.max_evaluations, b.newton.max_evaluations);
  f("newton.relative_tolerance", a.newton.relative_tolerance, b.newton.relative_tolerance);
  f("newton.lowest_offset_ratio", a.newton.lowest_offset_ratio, b.newton.lowest_offset_ratio);
  f("newton.precise_offset_ratio", a.newton.precise_offset_ratio, b.newton.precise_offset_ratio);
  f("newton.highest_offset_ratio", a.newton.highest_offset_ratio, b.newton.highest_offset_ratio);
  f("limits.steer_max_rad", a.limits.steer_max_rad, b.limits.steer_max_rad);
  f("limits.steer_rate_max_radps", a.limits.steer_rate_max_radps, b.limits.steer_rate_max_radps);
  f("limits.speed_min_mps", a.limits.speed_min_mps, b.limits.speed_min_mps);
  f("limits.speed_max_mps", a.limits.speed_max_mps, b.limits.speed_max_mps);
  f("slip.enabled", a.slip.enabled, b.slip.enabled);
  f("slip.rear_per_accel", a.slip.rear_per_accel, b.slip.rear_per_accel);
  f("slip.front_per_accel", a.slip.front_per_accel, b.slip.front_per_accel);
  f("slip.rear_per_yaw_accel", a.slip.rear_per_yaw_accel, b.slip.rear_per_yaw_accel);
  f("slip.front_per_yaw_accel", a.slip.front_per_yaw_accel, b.slip.front_per_yaw_accel);
  f("observer.enabled", a.observer.enabled, b.observer.enabled);
  f("observer.time_constant_s", a.observer.time_constant_s, b.observer.time_constant_s);
  f("observer.max_offset_rad", a.observer.max_offset_rad, b.observer.max_offset_rad);
  f("observer.max_error_m", a.observer.max_error_m, b.observer.max_error_m);
  f("observer.max_heading_error_rad", a.observer.max_heading_error_rad, b.observer.max_heading_error_rad);
  f("observer.lateral_accel", a.observer.lateral_accel, b.observer.lateral_accel);
  f("first_input_uncertainty", a.first_input_uncertainty, b.first_input_uncertainty);
  f("prediction_step", a.prediction_step, b.prediction_step);
}

/// The number of fields ZipConfigFields visits. The test `config_fields` checks it against the
/// configuration's size, so that a field added to ControllerConfig without a line above fails.
inline constexpr int kConfigFieldCount = 51;

/// The configuration in another scalar type, field by field (each number rounded to `To`).
template <typename To, typename From>
ControllerConfig<To> CastConfig(const ControllerConfig<From>& from) {
  ControllerConfig<To> to;
  ZipConfigFields(to, from, [](const char*, auto& target, const auto& source) {
    target = static_cast<std::remove_reference_t<decltype(target)>>(source);
  });
  return to;
}

/// The actuator model in another scalar type.
template <typename To, typename From>
ActuatorModel<To> CastActuator(const ActuatorModel<From>& from) {
  ActuatorModel<To> to;
  to.input_delay_s = static_cast<To>(from.input_delay_s);
  to.steer_time_constant_s = static_cast<To>(from.steer_time_constant_s);
  return to;
}

/// A reference sample in another scalar type (its members in declaration order).
template <typename To, typename From>
ReferenceSample<To> CastSample(const ReferenceSample<From>& f) {
  auto c = [](From v) { return static_cast<To>(v); };
  return {c(f.time_s),     c(f.x_m),
          c(f.y_m),        c(f.heading_rad),
          c(f.speed_mps),  c(f.curvature_per_m),
          c(f.steer_rad),  c(f.heading_rate_radps),
          c(f.accel_mps2), c(f.heading_accel_radps2)};
}

/// A step's result in another scalar type (a float controller's, widened for a double simulator).
template <typename To, int P, typename From>
StepResult<P, To> CastStepResult(const StepResult<P, From>& from) {
  StepResult<P, To> to;
  to.u = from.u.template cast<To>();
  to.u_quantized = from.u_quantized.template cast<To>();
  to.mu = static_cast<To>(from.mu);
  to.saturated = from.saturated;
  to.status = from.status;
  to.fallback = from.fallback;
  to.solver.status = from.solver.status;
  to.solver.lambda = static_cast<To>(from.solver.lambda);
  to.solver.lambda_lower = static_cast<To>(from.solver.lambda_lower);
  to.solver.f = static_cast<To>(from.solver.f);
  to.solver.cost = static_cast<To>(from.solver.cost);
  to.solver.iterations = from.solver.iterations;
  to.solver.clamped = from.solver.clamped;
  to.schedule_status = from.schedule_status;
  to.entry.W = from.entry.W.template cast<To>();
  to.entry.alpha_u = static_cast<To>(from.entry.alpha_u);
  to.entry.K = from.entry.K.template cast<To>();
  to.entry.max_eig = static_cast<To>(from.entry.max_eig);
  to.limits_active = from.limits_active;
  to.projected = from.projected;
  to.steer_feedforward_rad = static_cast<To>(from.steer_feedforward_rad);
  to.heading_offset_rad = static_cast<To>(from.heading_offset_rad);
  to.observer_steer_rad = static_cast<To>(from.observer_steer_rad);
  to.observer_heading_rad = static_cast<To>(from.observer_heading_rad);
  to.U = from.U.template cast<To>();
  return to;
}

}  // namespace almmpc
