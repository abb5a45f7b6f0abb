// almmpc — physical plants of the closed loop (docs/plants.md): the continuous-time kinematic
// bicycle (1) and a dynamic bicycle with linear tyres, integrated with RK4 sub-steps under a
// zero-order hold of the command, with a first-order steering lag and a pure input delay.
#pragma once

#include <array>
#include <deque>

#include "offline/scenario/scenario.h"
#include "online/model.h"

namespace almmpc {

/// The actuator and integration settings of a physical plant, and the dynamic bicycle's data.
struct PlantParams {
  /// τ of the first-order steering lag δ̇ = (δ_cmd − δ)/τ; 0 = none (δ = δ_cmd).
  double steer_time_constant_s = 0;
  /// Pure delay d of both commands (speed and steering): the plant receives u(t − d). Rounded to
  /// the nearest whole RK4 sub-step h = T/substeps, so that it may be a fraction of a sample.
  double input_delay_s = 0;
  /// RK4 sub-steps per sample T (more are taken when the tyre modes are stiff, see Advance).
  int substeps = 10;
  /// Mass, yaw inertia, l_f and cornering stiffnesses (Rajamani's sedan by default).
  VehicleDynamics dynamics;

  static PlantParams FromScenario(const Scenario& scenario);
};

/// A vehicle in the world frame. The reported pose is always the REAR AXLE's (x, y) and the
/// heading φ = ψ, the point and angle the error model (3)–(4) is written for, so that the
/// tracking error means the same for both plants.
///
/// `kinematic` — the bicycle (1), rear-axle reference point, no tyre slip:
///   ẋ = v cos φ,  ẏ = v sin φ,  φ̇ = v tan δ / l.
/// `dynamic` — single-track model, linear tyres, longitudinal speed v_x equal to the (delayed)
/// speed command (an ideal speed loop: no longitudinal dynamics, no load transfer). With v_y the
/// CG's lateral velocity and r the yaw rate (body frame), the rear axle moves with (v_x, v_y − l_r r):
///   ẋ = v_x cos ψ − (v_y − l_r r) sin ψ,  ẏ = v_x sin ψ + (v_y − l_r r) cos ψ,  ψ̇ = r,
///   α_f = δ − (v_y + l_f r)/v_x,  α_r = −(v_y − l_r r)/v_x,  F_yf = C_f α_f,  F_yr = C_r α_r,
///   m (v̇_y + v_x r) = F_yf cos δ + F_yr,  I_z ṙ = l_f F_yf cos δ − l_r F_yr.
/// This is the CG model with the pose reported at CG − l_r (cos ψ, sin ψ). Below
/// kKinematicBelowMps (and in reverse) the slip angles are singular: the dynamic plant then
/// runs the kinematic model and sets v_y = l_r r, r = v tan δ / l (no rear slip), from which
/// the tyre model starts again when the speed rises.
///
/// Both plants: the command passes the delay FIFO, then the steering lag (solved exactly over
/// each sub-step: δ(s) = δ_cmd + (δ₀ − δ_cmd) e^{−s/τ}), whose δ feeds the model.
class Plant {
 public:
  /// Speed (m/s) below which the dynamic plant runs the kinematic model.
  static constexpr double kKinematicBelowMps = 1.0;
  /// At most this many RK4 steps per sub-step when the tyre modes are stiff.
  static constexpr int kMaxRefinement = 1000;

  /// Starts at rear-axle pose (x, y, φ) at steady state for the command (speed, steer): the
  /// wheel angle is `steer_rad`, v_y = l_r r, r = v tan δ / l, and the delay FIFO holds this
  /// command. `kind` must be kKinematic or kDynamic; throws InputError otherwise, for
  /// substeps outside [1, 100000] or a negative τ or delay.
  Plant(PlantKind kind, const VehicleParams<double>& vehicle, const PlantParams& params, double x_m, double y_m,
        double heading_rad, double speed_mps, double steer_rad);

  /// Advances by one sample T with the command held over it (zero-order hold; delayed by the
  /// FIFO, so a sub-step may still see the previous samples' commands).
  void Advance(double speed_command_mps, double steer_command_rad);

  double x_m() const { return state_[kX]; }
  double y_m() const { return state_[kY]; }
  double heading_rad() const { return state_[kHeading]; }           ///< continuous (unwrapped)
  double speed_mps() const { return speed_mps_; }                   ///< v_x now applied (after the delay)
  double steer_rad() const { return steer_rad_; }                   ///< actual (lagged) wheel angle δ
  double lateral_velocity_mps() const { return state_[kLateral]; }  ///< v_y at the CG (body frame)
  double yaw_rate_radps() const { return state_[kYawRate]; }
  /// The delay as used: a whole number of sub-steps.
  int delay_substeps() const { return delay_substeps_; }
  double front_axle_m() const { return front_axle_m_; }
  double rear_axle_m() const { return rear_axle_m_; }
  /// K_us = m (l_r C_r − l_f C_f)/(l C_f C_r) (rad per m/s²): r_ss = v δ/(l + K_us v²).
  double UndersteerGradient() const;

 private:
  enum : int { kX, kY, kHeading, kLateral, kYawRate };
  using State = std::array<double, 5>;

  bool DynamicAt(double speed_mps) const;
  State Derivative(const State& s, double speed_mps, double steer_rad) const;
  void SubStep(double speed_mps, double steer_command_rad, double h_s);
  void SetKinematicLateral();

  PlantKind kind_;
  double wheelbase_m_, sample_time_s_, front_axle_m_, rear_axle_m_;
  PlantParams params_;
  int delay_substeps_;
  State state_{};
  double speed_mps_, steer_rad_;
  std::deque<std::array<double, 2>> commands_;  // (speed, steer) of the samples the delay still needs
};

}  // namespace almmpc
