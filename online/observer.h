#pragma once
// The offset-free disturbance observer (docs/tracking.md "Slip observer"): the slip of a car whose
// tyre data are not known, estimated from the measured error. Header-only, fixed-size, no
// allocation, no exceptions.
//
// A car with tyres settles in a turn with its body at α from the rear axle's course and with a
// steering that differs from the kinematic one by Δδ (online/slip.h gives both from the tyre data).
// In the error model (4) these are two constant disturbances:
//   - an output disturbance d_φ on the heading: the model's heading error is the measured one less
//     d_φ, z = x − e₃ d_φ (the course error);
//   - an input disturbance d_δ on the steering: z(k+1) = A z(k) + B (u(k) + e₂ d_δ).
// The augmented model (z, d) with d = (d_δ, d_φ) constant is detectable from x whenever v_d ≠ 0:
// G = [B e₂, (I − A) e₃] has full column rank (B e₂ moves the heading, (I − A) e₃ = v_d T (sin φ_d,
// −cos φ_d, 0) the position across the heading).
//
// Target calculation. The steady state of the model with zero position error is unique for
// v_d ≠ 0: z = 0 (the measured heading error equals d_φ) and u = −e₂ d_δ. The controller therefore
// steps on z = x − e₃ d̂_φ about the command centre δ_d − d̂_δ (the slip feedforward's Δδ less d̂_δ),
// which is the slip feedforward's structure with estimated numbers.
//
// Estimator. With the current estimate d̂, the innovation of one measured step
//   r = ẑ(k+1) − A ẑ(k) − B u(k),   ẑ = x − e₃ d̂_φ,   u(k) the applied input about the centre,
// equals G (d − d̂) for the model. Each measured step moves d̂ by a fraction β = 1 − e^{−T/τ_o} of the
// regularised least-squares solution, d̂ ← d̂ + β (GᵀG + μ I)⁻¹ Gᵀ r: a first-order filter of time
// constant τ_o on the disturbance. Below kMinSpeedMps the estimate is held (G vanishes with v_d), as
// it is outside the linear region (ObserverSettings::max_error_m, max_heading_error_rad), and
// |d̂| ≤ max_offset_rad per component.
//
// The lateral-acceleration model (ObserverSettings::lateral_accel, `vehicle.observer_model`
// lateral-acceleration): the steady-state slip of linear tyres is proportional to the lateral
// acceleration (the understeer gradient's steering, the rear slip angle's heading), so the model is
// d = θ a_y with θ = (θ_δ, θ_φ) constant and a_y = v_d² κ_d the reference's. The same innovation
// gives the step of d over the step's a_y; θ̂ moves by β a/(a² + a₀²) times it (a₀ = kAccelSoftening:
// on a straight there is no slip to learn from, and θ̂ is held), and the controller steps on
// d̂ = θ̂ a_y at each step's own a_y: a turn the other way has its slip at once, where the constant
// model needs τ_o to unlearn the last one. On a circle the two are the same estimator.
//
// Dropouts: a lost measurement (or a step on an estimated pose, not a measured one, or a step whose
// plan meets a steering limit: Controller::Step) gives no innovation; d̂ is held (the time update of a constant disturbance), and the next innovation needs
// two measured steps in a row.
#include <cmath>

#include "online/model.h"

namespace almmpc {

/// The observer's settings (`vehicle.slip_compensation` observer, `vehicle.observer_time_constant_s`);
/// disabled by default (the paper's model).
template <typename Scalar>
struct ObserverSettings {
  /// The longest time constant τ_o accepted, s.
  static constexpr Scalar kMaxTimeConstantS = Scalar(60);
  bool enabled{false};
  /// The disturbance's model (`vehicle.observer_model`): false, a constant d (`constant`, the
  /// offset-free form); true, d = θ a_y with θ constant and a_y = v_d² κ_d the reference's lateral
  /// acceleration (`lateral-acceleration`, the understeer-gradient form of the steady-state slip).
  bool lateral_accel{false};
  Scalar time_constant_s{Scalar(0.2)};  ///< τ_o: the disturbance filter's time constant, s.
  /// Bound on |d̂_δ| and |d̂_φ|, rad: the slip angles of a car on linear tyres stay below ~0.1 rad
  /// (a_y = 8 m/s² on Rajamani's sedan gives α_r ≈ 0.03 rad).
  Scalar max_offset_rad{Scalar(0.1)};
  /// The linear region: an innovation is taken only when both errors it compares have position
  /// components within max_error_m and a heading within max_heading_error_rad. A join from far off
  /// the path is the model's nonlinearity (and a physical plant's transient), not a disturbance.
  Scalar max_error_m{Scalar(0.25)};
  Scalar max_heading_error_rad{Scalar(0.1)};

  /// Disabled, or τ_o in (0, kMaxTimeConstantS], a bound in (0, π/2) and a positive linear region,
  /// all finite.
  bool IsValid() const {
    using std::isfinite;
    return !enabled || (time_constant_s > Scalar(0) && time_constant_s <= kMaxTimeConstantS &&
                        max_offset_rad > Scalar(0) && max_offset_rad < Scalar(kPi / 2) && max_error_m > Scalar(0) &&
                        isfinite(max_error_m) && max_heading_error_rad > Scalar(0) && isfinite(max_heading_error_rad));
  }
  /// Whether `error` lies in the linear region.
  bool InLinearRegion(const StateVector<Scalar>& error) const {
    using std::abs;
    return abs(error(0)) <= max_error_m && abs(error(1)) <= max_error_m && abs(error(2)) <= max_heading_error_rad;
  }
};

/// The estimate d̂ and what the controller needs to take the next innovation.
template <typename Scalar>
class DisturbanceObserver {
 public:
  /// Below this reference speed (m/s) the estimate is held: G → 0 as v_d → 0.
  static constexpr Scalar kMinSpeedMps = Scalar(1);
  /// μ of (GᵀG + μ I): G's entries are ~v_d T (m) and T v_d / l (rad) per rad; at 1 m/s, T = 0.01 s
  /// they are ~1e-2, so μ = 1e-8 regularises only a G that has lost its rank.
  static constexpr Scalar kRegularisation = Scalar(1e-8);

  /// Below this |a_y| (m/s²) the lateral-acceleration model's gain fades: θ is moved by
  /// β a/(a² + a₀²) times the step of d, so a straight (a_y = 0, no slip to learn from) leaves θ held.
  static constexpr Scalar kAccelSoftening = Scalar(0.5);

  /// The reference's lateral acceleration a_y = v_d² κ_d at the step (m/s²): the lateral-acceleration
  /// model's d̂ = θ̂ a_y is taken at it. Non-finite: 0.
  void At(const ObserverSettings<Scalar>& settings, Scalar lateral_accel_mps2) {
    using std::isfinite;
    model_ = settings.lateral_accel;
    bound_ = settings.max_offset_rad;
    accel_ = isfinite(lateral_accel_mps2) ? lateral_accel_mps2 : Scalar(0);
  }
  /// d̂_δ: the steering the car needs beyond the model's (rad).
  Scalar steer_rad() const { return model_ ? Clamp(steer_ * accel_, bound_) : steer_; }
  /// d̂_φ: the measured heading error at the model's equilibrium (rad).
  Scalar heading_rad() const { return model_ ? Clamp(heading_ * accel_, bound_) : heading_; }
  int updates() const { return updates_; }

  /// Starts again from d̂ = 0.
  void Reset() { *this = DisturbanceObserver(); }
  /// No innovation across this step (a dropout, an estimated pose, a step that did not solve).
  void Forget() { has_previous_ = false; }

  /// The innovation of the step from the remembered one to now: `model_error` is ẑ(k+1) = x − e₃ d̂_φ
  /// (after any slip feedforward's heading), `previous_steer_rad` the steering the vehicle applied
  /// over the step (NaN: the transmitted one is taken). Does nothing without a remembered step, at a
  /// speed below kMinSpeedMps, outside the linear region, or on non-finite numbers.
  void Correct(const ObserverSettings<Scalar>& settings, const VehicleParams<Scalar>& vehicle,
               const StateVector<Scalar>& model_error, Scalar previous_steer_rad) {
    using std::abs;
    using std::exp;
    using std::isfinite;
    if (!has_previous_ || !(abs(op_.speed_mps) >= kMinSpeedMps)) return;
    if (!settings.InLinearRegion(error_) || !settings.InLinearRegion(model_error)) return;
    InputVector<Scalar> u = input_;
    if (isfinite(previous_steer_rad)) u(1) = previous_steer_rad - centre_steer_rad_;
    const StateMatrix<Scalar> a = ErrorModelA(op_, vehicle);
    const InputMatrix<Scalar> b = ErrorModelB(op_, vehicle);
    const StateVector<Scalar> r = model_error - a * error_ - b * u;
    Eigen::Matrix<Scalar, 3, 2> g;
    g.col(0) = b.col(1);
    g.col(1) = -a.col(2);
    g(2, 1) += Scalar(1);
    Eigen::Matrix<Scalar, 2, 2> h = g.transpose() * g;
    h(0, 0) += kRegularisation;
    h(1, 1) += kRegularisation;
    const Eigen::Matrix<Scalar, 2, 1> rhs = g.transpose() * r;
    const Scalar det = h(0, 0) * h(1, 1) - h(0, 1) * h(1, 0);
    if (!(det > Scalar(0)) || !isfinite(det)) return;
    const Scalar step_steer = (h(1, 1) * rhs(0) - h(0, 1) * rhs(1)) / det;
    const Scalar step_heading = (h(0, 0) * rhs(1) - h(1, 0) * rhs(0)) / det;
    const Scalar beta = Scalar(1) - exp(-vehicle.sample_time_s / settings.time_constant_s);
    // The lateral-acceleration model: d = θ a over the step (a the remembered step's a_y), so θ moves
    // by the step of d over a, softened near a = 0; θ is bounded by max_offset_rad per m/s², and
    // d̂ = θ̂ a_y by max_offset_rad.
    const Scalar gain = settings.lateral_accel
                            ? previous_accel_ / (previous_accel_ * previous_accel_ + kAccelSoftening * kAccelSoftening)
                            : Scalar(1);
    const Scalar steer = Clamp(steer_ + beta * gain * step_steer, settings.max_offset_rad);
    const Scalar heading = Clamp(heading_ + beta * gain * step_heading, settings.max_offset_rad);
    if (!isfinite(steer) || !isfinite(heading)) return;
    steer_ = steer;
    heading_ = heading;
    ++updates_;
  }

  /// Remembers a measured step for the next innovation: ẑ(k) (the error the controller stepped on),
  /// the transmitted input about the centre, the operating point and the centre's steering
  /// δ_d + Δδ − d̂_δ (what the vehicle applies at u = 0).
  void Remember(const StateVector<Scalar>& model_error, const InputVector<Scalar>& input,
                const OperatingPoint<Scalar>& op, Scalar centre_steer_rad) {
    using std::isfinite;
    has_previous_ = internal::AllFinite(model_error) && isfinite(input(0)) && isfinite(input(1)) &&
                    isfinite(op.heading_rad) && isfinite(op.speed_mps) && isfinite(op.steer_rad) &&
                    isfinite(centre_steer_rad);
    if (!has_previous_) return;
    error_ = model_error;
    input_ = input;
    op_ = op;
    centre_steer_rad_ = centre_steer_rad;
    previous_accel_ = accel_;
  }

 private:
  static Scalar Clamp(Scalar v, Scalar bound) { return v < -bound ? -bound : (v > bound ? bound : v); }

  // The estimate: d̂ (constant model) or θ̂ (lateral-acceleration model, rad per m/s²).
  Scalar steer_{0};
  Scalar heading_{0};
  bool model_{false};
  Scalar accel_{0};           // a_y at the current step
  Scalar previous_accel_{0};  // a_y at the remembered step
  Scalar bound_{Scalar(0.1)};
  int updates_{0};
  bool has_previous_{false};
  StateVector<Scalar> error_ = StateVector<Scalar>::Zero();
  InputVector<Scalar> input_ = InputVector<Scalar>::Zero();
  OperatingPoint<Scalar> op_{};
  Scalar centre_steer_rad_{0};
};

}  // namespace almmpc
