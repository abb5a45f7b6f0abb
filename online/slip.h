#pragma once
// The steady-state slip of a car with linear tyres, and the feedforward that removes the steady
// tracking error it causes (docs/tracking.md "Slip"). Header-only, no allocation, no exceptions.
//
// The error model (3)–(4) is the kinematic bicycle: the rear axle moves along the heading. A car
// with tyres does not: at a lateral acceleration a_y = v² κ the rear axle needs the slip angle
// α_r = F_r / C_r with F_r = m a_y l_f / l (the rear axle's share of the lateral force), so the body
// points α_r into the turn from the rear axle's course, and the front axle needs α_f = F_f /
// (C_f cos δ) with F_f = m a_y l_r / l, δ the steering applied. The single-track model's steady turn of curvature κ is
// then δ = l κ + α_f − α_r (the small-angle kinematics of the linear-tyre model). A controller
// built on the kinematic model drives the heading error to 0, which fights the α_r the turn
// needs: a steady lateral error on every curve. The feedforward
//   - measures the heading error against the rear axle's course, φ_d + α_r (x₃ − α_r), and
//   - adds Δδ = l κ − δ_d + α_f − α_r to the reference's steering δ_d = atan(l κ),
// so that the car's steady turn on the reference is the model's equilibrium x = 0, u = 0. The
// operating point of A_k, B_k and of the table stays (φ_d, v_d, δ_d): in the course angle the
// car's kinematics are the kinematic model's.
#include <cmath>

#include "online/model.h"
#include "online/reference.h"

namespace almmpc {

/// The slip feedforward's data: the axles' slip angles per m/s² of lateral acceleration. Disabled
/// (the paper's kinematic model) by default.
template <typename Scalar>
struct SlipModel {
  bool enabled{false};
  Scalar rear_per_accel{0};   ///< α_r / a_y = m l_f / (l C_r), rad per m/s².
  Scalar front_per_accel{0};  ///< α_f cos δ / a_y = m l_r / (l C_f), rad per m/s².

  /// From the single-track data: mass m, CG to front axle l_f, wheelbase l, axle cornering
  /// stiffnesses C_f, C_r (N/rad). Non-finite or non-positive data give a model IsValid() refuses.
  static SlipModel FromVehicle(Scalar mass_kg, Scalar front_axle_m, Scalar wheelbase_m, Scalar stiffness_front_npr,
                               Scalar stiffness_rear_npr) {
    SlipModel s;
    s.enabled = true;
    s.rear_per_accel = mass_kg * front_axle_m / (wheelbase_m * stiffness_rear_npr);
    s.front_per_accel = mass_kg * (wheelbase_m - front_axle_m) / (wheelbase_m * stiffness_front_npr);
    return s;
  }

  /// Disabled, or both gains finite and ≥ 0 (each is a mass times a length over a stiffness).
  bool IsValid() const {
    using std::isfinite;
    return !enabled || (isfinite(rear_per_accel) && isfinite(front_per_accel) && rear_per_accel >= Scalar(0) &&
                        front_per_accel >= Scalar(0));
  }
};

/// What the feedforward changes at one reference sample: the heading offset α_r the measured heading
/// error is taken against, and the steering Δδ the vehicle adds to δ_d.
template <typename Scalar>
struct SlipFeedforward {
  Scalar heading_rad{0};  ///< α_r: x₃ is measured against φ_d + α_r.
  Scalar steer_rad{0};    ///< Δδ = l κ − δ_d + α_f − α_r: the reference input becomes δ_d + Δδ.
};

/// The feedforward at `ref` (zero when the model is disabled or any number is not finite).
template <typename Scalar>
SlipFeedforward<Scalar> SteadyStateSlip(const SlipModel<Scalar>& slip, const ReferenceSample<Scalar>& ref,
                                        Scalar wheelbase_m) {
  using std::cos;
  using std::isfinite;
  SlipFeedforward<Scalar> out;
  if (!slip.enabled) return out;
  const Scalar accel = ref.speed_mps * ref.speed_mps * ref.curvature_per_m;
  if (!isfinite(accel) || !isfinite(ref.steer_rad)) return out;
  const Scalar rear = slip.rear_per_accel * accel, kinematic = wheelbase_m * ref.curvature_per_m - rear;
  // α_f divides by the cos of the steering it is part of: fixed-point passes from cos δ_d, each
  // shrinking the error by about tan δ · α_f (4e-3 at l κ = 0.1, a_y = 4 m/s²).
  Scalar steer = ref.steer_rad;
  for (int pass = 0; pass < 4; ++pass) {
    const Scalar c = cos(steer);
    if (!(c > Scalar(0))) return out;
    steer = kinematic + slip.front_per_accel * accel / c;
  }
  steer -= ref.steer_rad;
  if (!isfinite(rear) || !isfinite(steer)) return out;
  out.heading_rad = rear;
  out.steer_rad = steer;
  return out;
}

}  // namespace almmpc
