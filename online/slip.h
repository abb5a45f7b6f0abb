#pragma once
// The slip of a car with linear tyres, and the feedforward that removes the tracking error it
// causes (docs/tracking.md "Slip"). Header-only, no allocation, no exceptions.
//
// The error model (3)–(4) is the kinematic bicycle: the rear axle moves along the heading. A car
// with tyres does not. The single-track model (mass m, yaw inertia I_z, l = l_f + l_r, axle
// stiffnesses C_f, C_r, constant speed v) whose rear axle follows the reference, its course turning
// at φ̇_d, has the yaw rate r = φ̇_d + α̇_r and, from its force and moment balances,
//   α_r = [m a_y + (m l_r − I_z / l_f) ṙ] l_f / (l C_r)       (the rear axle's slip angle),
//   α_f = [m a_y l_r + (I_z + m l_r²) ṙ] / (l C_f cos δ)       (the front axle's),
//   δ   = l r / v + α_f − α_r,
// with a_y = v φ̇_d. At a steady turn (ṙ = 0) the body points α_r into the turn from the rear
// axle's course and the steering is l κ + α_f − α_r. A controller built on the kinematic model
// drives the heading error to 0, which fights the α_r the turn needs: a steady lateral error on
// every curve. The feedforward
//   - measures the heading error against the rear axle's course, φ_d + α_r (x₃ − α_r), and
//   - adds Δδ = δ − δ_d to the reference's steering δ_d = atan(l κ),
// so that the car's turn along the reference is the model's equilibrium x = 0, u = 0. The
// transient terms use ṙ ≈ φ̈_d and α̇_r ≈ (α_r / a_y) d(v φ̇_d)/dt, from the reference's v̇_d and
// φ̈_d (set by the interval reference input; 0 otherwise, which leaves the steady-state terms).
// The operating point of A_k, B_k and of the table stays (φ_d, v_d, δ_d): in the course angle
// the car's kinematics are the kinematic model's.
#include <cmath>

#include "online/model.h"
#include "online/reference.h"

namespace almmpc {

/// The slip feedforward's data: the axles' slip angles per m/s² of lateral acceleration and per
/// rad/s² of yaw acceleration. Disabled (the paper's kinematic model) by default.
template <typename Scalar>
struct SlipModel {
  /// Below this speed (m/s) only the steady-state terms are used (l α̇_r / v grows as v → 0).
  static constexpr Scalar kTransientMinSpeedMps = Scalar(1);
  bool enabled{false};
  Scalar rear_per_accel{0};       ///< m l_f / (l C_r), rad per m/s².
  Scalar front_per_accel{0};      ///< m l_r / (l C_f), rad per m/s² (divided by cos δ).
  Scalar rear_per_yaw_accel{0};   ///< (m l_f l_r − I_z) / (l C_r), rad per rad/s² (either sign).
  Scalar front_per_yaw_accel{0};  ///< (I_z + m l_r²) / (l C_f), rad per rad/s² (divided by cos δ).

  /// From the single-track data: mass m, yaw inertia I_z, CG to front axle l_f, wheelbase l,
  /// axle cornering stiffnesses C_f, C_r (N/rad).
  static SlipModel FromVehicle(Scalar mass_kg, Scalar yaw_inertia_kgm2, Scalar front_axle_m, Scalar wheelbase_m,
                               Scalar stiffness_front_npr, Scalar stiffness_rear_npr) {
    SlipModel s;
    s.enabled = true;
    const Scalar lf = front_axle_m, lr = wheelbase_m - front_axle_m;
    s.rear_per_accel = mass_kg * lf / (wheelbase_m * stiffness_rear_npr);
    s.front_per_accel = mass_kg * lr / (wheelbase_m * stiffness_front_npr);
    s.rear_per_yaw_accel = (mass_kg * lf * lr - yaw_inertia_kgm2) / (wheelbase_m * stiffness_rear_npr);
    s.front_per_yaw_accel = (yaw_inertia_kgm2 + mass_kg * lr * lr) / (wheelbase_m * stiffness_front_npr);
    return s;
  }

  /// Disabled, or every gain finite, and those of the lateral acceleration and the front's yaw
  /// term ≥ 0 (each a mass or an inertia over a stiffness; the rear's yaw term takes either sign).
  bool IsValid() const {
    using std::isfinite;
    return !enabled || (isfinite(rear_per_accel) && isfinite(front_per_accel) && isfinite(rear_per_yaw_accel) &&
                        isfinite(front_per_yaw_accel) && rear_per_accel >= Scalar(0) && front_per_accel >= Scalar(0) &&
                        front_per_yaw_accel >= Scalar(0));
  }
};

/// What the feedforward changes at one reference sample: the heading offset α_r the measured heading
/// error is taken against, and the steering Δδ the vehicle adds to δ_d.
template <typename Scalar>
struct SlipFeedforward {
  Scalar heading_rad{0};  ///< α_r: x₃ is measured against φ_d + α_r.
  Scalar steer_rad{0};    ///< Δδ = l r / v + α_f − α_r − δ_d: the reference input becomes δ_d + Δδ.
};

/// The feedforward at `ref` (zero when the model is disabled or any number is not finite). `ref`
/// must keep ReferenceSample's contract δ_d = atan(l κ): Δδ contains l κ − δ_d.
template <typename Scalar>
SlipFeedforward<Scalar> SlipFeedforwardAt(const SlipModel<Scalar>& slip, const ReferenceSample<Scalar>& ref,
                                          Scalar wheelbase_m) {
  using std::abs;
  using std::cos;
  using std::isfinite;
  SlipFeedforward<Scalar> out;
  if (!slip.enabled) return out;
  const Scalar v = ref.speed_mps, accel = v * v * ref.curvature_per_m;
  const bool transient = abs(v) >= SlipModel<Scalar>::kTransientMinSpeedMps;
  const Scalar yaw_accel = transient ? ref.heading_accel_radps2 : Scalar(0);
  const Scalar accel_rate = ref.accel_mps2 * ref.heading_rate_radps + v * ref.heading_accel_radps2;
  const Scalar rear_rate = transient ? slip.rear_per_accel * accel_rate : Scalar(0);
  if (!isfinite(accel) || !isfinite(ref.steer_rad) || !isfinite(yaw_accel) || !isfinite(rear_rate)) return out;
  const Scalar rear = slip.rear_per_accel * accel + slip.rear_per_yaw_accel * yaw_accel;
  const Scalar front_force = slip.front_per_accel * accel + slip.front_per_yaw_accel * yaw_accel;
  const Scalar geometric = wheelbase_m * ref.curvature_per_m + (transient ? wheelbase_m * rear_rate / v : Scalar(0));
  // α_f divides by the cos of the steering it is part of: fixed-point passes from cos δ_d, each
  // shrinking the error by about tan δ · α_f (4e-3 at l κ = 0.1, a_y = 4 m/s²).
  Scalar steer = ref.steer_rad;
  for (int pass = 0; pass < 4; ++pass) {
    const Scalar c = cos(steer);
    if (!(c > Scalar(0))) return out;
    steer = geometric - rear + front_force / c;
  }
  steer -= ref.steer_rad;
  if (!isfinite(rear) || !isfinite(steer)) return out;
  out.heading_rad = rear;
  out.steer_rad = steer;
  return out;
}

}  // namespace almmpc
