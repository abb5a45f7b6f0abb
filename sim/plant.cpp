#include "sim/plant.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "offline/scenario/input_error.h"

namespace almmpc {

PlantParams PlantParams::FromScenario(const Scenario& s) {
  PlantParams p;
  p.steer_time_constant_s = s.simulation.steer_time_constant_s.value_or(s.actuator.steer_time_constant_s);
  p.input_delay_s = s.simulation.input_delay_s.value_or(s.actuator.input_delay_s);
  p.dynamics = s.dynamics;
  return p;
}

Plant::Plant(PlantKind kind, const VehicleParams<double>& vehicle, const PlantParams& params, double x_m, double y_m,
             double heading_rad, double speed_mps, double steer_rad)
    : kind_(kind),
      wheelbase_m_(vehicle.wheelbase_m),
      sample_time_s_(vehicle.sample_time_s),
      front_axle_m_(params.dynamics.FrontAxle(vehicle.wheelbase_m)),
      rear_axle_m_(vehicle.wheelbase_m - front_axle_m_),
      params_(params),
      delay_substeps_(0),
      speed_mps_(speed_mps),
      steer_rad_(steer_rad) {
  if (kind != PlantKind::kKinematic && kind != PlantKind::kDynamic)
    throw InputError("plant: a physical plant is kinematic or dynamic, not " + ToString(kind));
  if (params.substeps < 1 || params.substeps > 100000) throw InputError("plant: substeps must be in [1, 100000]");
  if (!(params.steer_time_constant_s >= 0) || !std::isfinite(params.steer_time_constant_s))
    throw InputError("plant: steer_time_constant_s must be finite and >= 0");
  if (!(params.input_delay_s >= 0) || !std::isfinite(params.input_delay_s))
    throw InputError("plant: input_delay_s must be finite and >= 0");
  const VehicleDynamics& d = params.dynamics;
  if (!(wheelbase_m_ > 0) || !(sample_time_s_ > 0)) throw InputError("plant: wheelbase and sample time must be > 0");
  if (!(front_axle_m_ > 0 && rear_axle_m_ > 0)) throw InputError("plant: front_axle_m must be in (0, wheelbase)");
  if (!(d.mass_kg > 0 && d.yaw_inertia_kgm2 > 0 && d.cornering_stiffness_front_npr > 0 &&
        d.cornering_stiffness_rear_npr > 0))
    throw InputError("plant: mass, yaw inertia and cornering stiffnesses must be > 0");
  const double h = sample_time_s_ / params.substeps;
  delay_substeps_ = static_cast<int>(std::lround(params.input_delay_s / h));
  state_ = {x_m, y_m, heading_rad, 0.0, 0.0};
  SetKinematicLateral();
  // The FIFO holds the commands of samples k − q − 1 … k − 1 with q = ⌊D/S⌋ (D the delay in
  // sub-steps, S sub-steps per sample); before the start, the initial command.
  const int q = delay_substeps_ / params.substeps;
  commands_.assign(static_cast<std::size_t>(q) + 1, {speed_mps, steer_rad});
}

double Plant::UndersteerGradient() const {
  const VehicleDynamics& d = params_.dynamics;
  const double cf = d.cornering_stiffness_front_npr, cr = d.cornering_stiffness_rear_npr;
  return d.mass_kg * (rear_axle_m_ * cr - front_axle_m_ * cf) / (wheelbase_m_ * cf * cr);
}

bool Plant::DynamicAt(double speed_mps) const {
  return kind_ == PlantKind::kDynamic && speed_mps >= kKinematicBelowMps;
}

void Plant::SetKinematicLateral() {
  state_[kYawRate] = speed_mps_ * std::tan(steer_rad_) / wheelbase_m_;
  state_[kLateral] = rear_axle_m_ * state_[kYawRate];
}

Plant::State Plant::Derivative(const State& s, double v, double delta) const {
  const double c = std::cos(s[kHeading]), sn = std::sin(s[kHeading]);
  if (!DynamicAt(v)) return {v * c, v * sn, v * std::tan(delta) / wheelbase_m_, 0.0, 0.0};
  const VehicleDynamics& d = params_.dynamics;
  const double vy = s[kLateral], r = s[kYawRate];
  const double rear_lateral_mps = vy - rear_axle_m_ * r;  // the rear axle's lateral velocity
  const double alpha_f = delta - (vy + front_axle_m_ * r) / v, alpha_r = -rear_lateral_mps / v;
  const double f_front = d.cornering_stiffness_front_npr * alpha_f * std::cos(delta);
  const double f_rear = d.cornering_stiffness_rear_npr * alpha_r;
  return {v * c - rear_lateral_mps * sn, v * sn + rear_lateral_mps * c, r, (f_front + f_rear) / d.mass_kg - v * r,
          (front_axle_m_ * f_front - rear_axle_m_ * f_rear) / d.yaw_inertia_kgm2};
}

void Plant::SubStep(double v, double steer_command_rad, double h) {
  speed_mps_ = v;
  int refinement = 1;
  if (DynamicAt(v)) {
    // Explicit RK4 is stable for h·ρ up to about 2.8 on the real axis; ρ ≤ the row-sum norm of
    // the (v_y, r) Jacobian, whose tyre terms grow like C/(m v_x). Refine to keep h·ρ ≤ 2.
    const VehicleDynamics& d = params_.dynamics;
    const double cf = d.cornering_stiffness_front_npr, cr = d.cornering_stiffness_rear_npr;
    const double lf = front_axle_m_, lr = rear_axle_m_, coupling = std::abs(lf * cf - lr * cr);
    const double rho = std::max((cf + cr + coupling) / (d.mass_kg * v) + v,
                                (coupling + lf * lf * cf + lr * lr * cr) / (d.yaw_inertia_kgm2 * v));
    refinement = std::clamp(static_cast<int>(std::ceil(h * rho / 2)), 1, kMaxRefinement);
  }
  const double hh = h / refinement, tau = params_.steer_time_constant_s;
  for (int i = 0; i < refinement; ++i) {
    // The lag is linear with a constant input over the step: solved exactly, so a small τ
    // cannot make the RK4 step unstable.
    const double delta0 = steer_rad_;
    auto delta = [&](double s) {
      return tau > 0 ? steer_command_rad + (delta0 - steer_command_rad) * std::exp(-s / tau) : steer_command_rad;
    };
    const double d_mid = delta(hh / 2), d_end = delta(hh);
    auto shifted = [&](const State& k, double f) {
      State out;
      for (std::size_t j = 0; j < out.size(); ++j) out[j] = state_[j] + f * k[j];
      return out;
    };
    const State k1 = Derivative(state_, v, delta(0));
    const State k2 = Derivative(shifted(k1, hh / 2), v, d_mid);
    const State k3 = Derivative(shifted(k2, hh / 2), v, d_mid);
    const State k4 = Derivative(shifted(k3, hh), v, d_end);
    for (std::size_t j = 0; j < state_.size(); ++j) state_[j] += hh / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    steer_rad_ = d_end;
    if (!DynamicAt(v)) SetKinematicLateral();
  }
}

void Plant::Advance(double speed_command_mps, double steer_command_rad) {
  commands_.push_back({speed_command_mps, steer_command_rad});
  // Sub-step j of sample k receives the command of sample ⌊(kS + j − D)/S⌋ = k − q − [j < r],
  // D = qS + r: the FIFO's first entry for j < r, its second from then on.
  const int substeps = params_.substeps, r = delay_substeps_ % substeps;
  const double h = sample_time_s_ / substeps;
  for (int j = 0; j < substeps; ++j) {
    const std::array<double, 2>& command = commands_[j < r ? 0 : 1];
    SubStep(command[0], command[1], h);
  }
  commands_.pop_front();
}

}  // namespace almmpc
