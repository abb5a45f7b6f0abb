// almmpc — the actuator the controller knows: a pure input delay d and a first-order steering lag
// δ̇ = (δ_cmd − δ)/τ (docs/tracking.md, "Delay and lag"). ActuatorPredictor carries the measured
// pose through the commands already sent to the time the next command reaches the wheels, so the
// controller steps on the error it will act on (a Smith predictor on the kinematic bicycle (1)).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "online/enum_names.h"
#include "online/model.h"
#include "online/reference.h"
#include "online/slip.h"

namespace almmpc {

/// The longest input delay an ActuatorPredictor holds, in samples (its buffer is fixed-size).
inline constexpr int kMaxDelaySamples = 254;
/// The longest steering time constant a controller accepts, s (the scenario's rule too).
inline constexpr double kMaxSteerTimeConstantSeconds = 5.0;
/// The longest input delay a scenario accepts, s (vehicle.input_delay_s, simulation.input_delay_s).
inline constexpr double kMaxInputDelaySeconds = 2.0;

/// What the controller knows of the car's actuator: `vehicle.input_delay_s` and
/// `vehicle.steer_time_constant_s`. None by default (the paper's: the command acts at once).
template <typename Scalar>
struct ActuatorModel {
  Scalar input_delay_s{0};          ///< d: both commands reach the car d after they are sent.
  Scalar steer_time_constant_s{0};  ///< τ of the wheel angle's first-order lag; 0: none.

  bool Any() const { return input_delay_s > Scalar(0) || steer_time_constant_s > Scalar(0); }
  /// Finite, ≥ 0, τ ≤ kMaxSteerTimeConstantSeconds and d ≤ kMaxDelaySamples samples of T.
  bool IsValid(Scalar sample_time_s) const {
    using std::isfinite;
    return isfinite(input_delay_s) && isfinite(steer_time_constant_s) && input_delay_s >= Scalar(0) &&
           steer_time_constant_s >= Scalar(0) && steer_time_constant_s <= Scalar(kMaxSteerTimeConstantSeconds) &&
           isfinite(sample_time_s) && sample_time_s > Scalar(0) &&
           input_delay_s <= Scalar(kMaxDelaySamples) * sample_time_s;
  }
};

/// What the car does on a lost measurement (`dropout.rule`, docs/tracking.md "Dropout rules").
enum class DropoutRule : std::uint8_t {
  /// The paper's (4): γ(k) = 0 cuts the input, the car runs on the reference input u_d (u = 0).
  /// The only rule Theorem 1 covers.
  kZero = 0,
  /// The controller steps on its own estimate: the last measured pose carried through the
  /// commands the car received since (ActuatorPredictor::PropagateSample).
  kPredict = 1,
  /// The actuator plays the next inputs of the last plan U that arrived, u_{j} at the j-th sample
  /// after it (j < p), then u = 0.
  kPlan = 2,
};
inline constexpr std::array<const char*, 3> kDropoutRuleNames{"zero", "predict", "plan"};
static_assert(NamesEveryValue(kDropoutRuleNames, DropoutRule::kPlan));
inline const char* DropoutRuleName(DropoutRule rule) { return EnumName(rule, kDropoutRuleNames); }

/// The rear axle's pose and the wheel angle at a time ahead.
template <typename Scalar>
struct PredictedPose {
  Scalar x_m{0};
  Scalar y_m{0};
  Scalar heading_rad{0};
  Scalar steer_rad{0};  ///< the (lagged) wheel angle then.
};

/// The Smith predictor of the actuator. It keeps the commands sent over the last d + T (a ring
/// buffer of fixed size: no allocation) and its estimate of the wheel angle, which it advances by
/// the lag's exact solution under each held command. Predict integrates the kinematic bicycle (1)
/// from a measured pose through the commands still in flight, to t + d + τ (lead_s): the time the
/// command of this sample acts. The caller then measures the predicted pose against the reference
/// at that time and steps the controller on that error and that reference sample (PredictedError).
///
/// With config.slip, the commands it keeps are the kinematic-equivalent steering δ − Δδ and the
/// heading it carries is φ − α_r (online/slip.h's model heading): in the course angle the
/// car moves as the kinematic model does.
///
/// Bounded work: Predict takes at most (kMaxDelaySamples + 2) · kMaxHoldSubsteps RK4 steps.
template <typename Scalar>
class ActuatorPredictor {
 public:
  /// RK4 steps per sample T of a held command in Predict.
  static constexpr int kSubsteps = 2;
  /// At most this many RK4 steps in one hold (the lag's lead τ may span many samples).
  static constexpr int kMaxHoldSubsteps = 64;

  ActuatorPredictor() = default;
  ActuatorPredictor(const ActuatorModel<Scalar>& model, const VehicleParams<Scalar>& vehicle)
      : model_(model), wheelbase_m_(vehicle.wheelbase_m), sample_time_s_(vehicle.sample_time_s) {
    valid_ = model.IsValid(vehicle.sample_time_s) && std::isfinite(wheelbase_m_) && wheelbase_m_ > Scalar(0);
    if (!valid_) return;
    using std::abs;
    using std::floor;
    using std::round;
    Scalar samples = model.input_delay_s / sample_time_s_;
    // A delay of whole samples stays whole (0.3 / 0.05 is 5.999… in binary).
    if (abs(samples - round(samples)) <= Scalar(64) * std::numeric_limits<Scalar>::epsilon() * (Scalar(1) + samples))
      samples = round(samples);
    whole_ = static_cast<int>(floor(samples));
    fraction_ = samples - Scalar(whole_);
    if (fraction_ < Scalar(0)) fraction_ = Scalar(0);
    if (whole_ > kMaxDelaySamples) whole_ = kMaxDelaySamples;
    decay_ = model.steer_time_constant_s > Scalar(0) ? model.steer_time_constant_s : Scalar(0);
  }

  bool valid() const { return valid_; }
  /// How far ahead Predict looks: d + τ, when the command sent now has, on average, taken effect.
  Scalar lead_s() const { return active() ? model_.input_delay_s + model_.steer_time_constant_s : Scalar(0); }
  bool active() const { return valid_ && model_.Any(); }
  const ActuatorModel<Scalar>& model() const { return model_; }

  /// Starts at steady state: every command in flight is (speed, steer) and so is the wheel angle.
  void Reset(Scalar speed_mps, Scalar steer_rad) {
    for (Command& c : commands_) c = {speed_mps, steer_rad};
    head_ = 0;
    wheel_rad_ = steer_rad;
    wheel_before_rad_ = steer_rad;
  }

  /// The wheel angle the predictor believes the car has now.
  Scalar wheel_rad() const { return wheel_rad_; }

  /// The pose at t + d + τ (lead_s) from the pose (x, y, φ) measured at t, and the wheel angle then.
  /// Over [t, t + d] the car receives, in order: c(k−q−1) for r T (r, q: the fraction and the whole
  /// samples of d/T), then c(k−q), …, c(k−1) for T each. Over [t + d, t + d + τ] it is taken to
  /// hold LeadHoldSteer() with the last speed: the lag is treated as the delay τ it has on average
  /// (the mean of its impulse response e^{−s/τ}/τ), so the command of this sample is the one that
  /// acts from t + d + τ. The exact lag alone (predicting to t + d) leaves the controller acting τ
  /// too early, which costs most of the margin against a longer real delay or lag
  /// (docs/tracking.md, "Delay and lag").
  PredictedPose<Scalar> Predict(Scalar x_m, Scalar y_m, Scalar heading_rad) const {
    PredictedPose<Scalar> p{x_m, y_m, heading_rad, wheel_rad_};
    if (!active()) return p;
    if (fraction_ > Scalar(0)) Hold(Sent(whole_ + 1), fraction_ * sample_time_s_, &p);
    for (int j = whole_; j >= 1; --j) Hold(Sent(j), sample_time_s_, &p);
    Hold(Command{Sent(1).speed_mps, LeadHoldSteer()}, model_.steer_time_constant_s, &p);
    return p;
  }

  /// The steering Predict holds over [t + d, t + d + τ] (with the last speed): with a lag, the mean
  /// of the last two steering commands (c(k−1) + c(k−2)) / 2; without one, c(k−1) (the hold then
  /// lasts no time). Holding c(k−1) alone closed a loop at the Nyquist frequency: a large c(k−1)
  /// predicts a large turn over τ, so c(k) comes out small, and so on; at τ = 0.3 s the steering
  /// flipped at the rate limit on about 9 of 10 samples. The mean has a zero there
  /// (docs/tracking.md, "Delay and lag", "The lead's hold").
  Scalar LeadHoldSteer() const {
    if (!(decay_ > Scalar(0))) return Sent(1).steer_rad;
    return (Sent(1).steer_rad + Sent(2).steer_rad) / Scalar(2);
  }

  /// The pose at t from the pose (x, y, φ) at t − T, through the commands that acted over
  /// [t − T, t]: c(k−q−2) for r T, then c(k−q−1), before this sample's Commit (with no delay:
  /// c(k−1)). The `predict` dropout rule carries its estimate over a lost measurement with it.
  /// Works with or without an actuator model (valid() is enough).
  PredictedPose<Scalar> PropagateSample(Scalar x_m, Scalar y_m, Scalar heading_rad) const {
    PredictedPose<Scalar> p{x_m, y_m, heading_rad, wheel_before_rad_};
    if (!valid_) return p;
    Hold(Sent(whole_ + 2), fraction_ * sample_time_s_, &p);
    Hold(Sent(whole_ + 1), (Scalar(1) - fraction_) * sample_time_s_, &p);
    return p;
  }

  /// Records c(k), the command (speed, steering) sent at this sample, and advances the wheel
  /// angle over [t, t + T]: c(k−q−1) for r T, then c(k−q) for (1 − r) T (c(k) itself when q = 0).
  /// A non-finite command is recorded as the last one held (what a hold-last actuator does).
  void Commit(Scalar speed_mps, Scalar steer_rad) {
    if (!valid_) return;
    wheel_before_rad_ = wheel_rad_;
    const Command last = Sent(1);
    head_ = (head_ + 1) % kCapacity;
    const bool finite = std::isfinite(speed_mps) && std::isfinite(steer_rad);
    commands_[static_cast<std::size_t>(head_)] = finite ? Command{speed_mps, steer_rad} : last;
    const Command& older = Sent(whole_ + 2);  // c(k−q−1), c(k) being Sent(1) now
    const Command& newer = Sent(whole_ + 1);  // c(k−q)
    wheel_rad_ = Lagged(older.steer_rad, wheel_rad_, fraction_ * sample_time_s_);
    wheel_rad_ = Lagged(newer.steer_rad, wheel_rad_, (Scalar(1) - fraction_) * sample_time_s_);
  }

 private:
  struct Command {
    Scalar speed_mps{0};
    Scalar steer_rad{0};
  };
  static constexpr int kCapacity = kMaxDelaySamples + 2;

  // c(k − j): j = 1 the last committed command.
  const Command& Sent(int j) const {
    const int index = ((head_ - (j - 1)) % kCapacity + kCapacity) % kCapacity;
    return commands_[static_cast<std::size_t>(index)];
  }

  // The wheel angle after `h` under the held command: δ_cmd + (δ₀ − δ_cmd) e^{−h/τ}.
  Scalar Lagged(Scalar command_rad, Scalar wheel_rad, Scalar h) const {
    using std::exp;
    if (!(h > Scalar(0))) return wheel_rad;
    if (!(decay_ > Scalar(0))) return command_rad;
    return command_rad + (wheel_rad - command_rad) * exp(-h / decay_);
  }

  // The kinematic bicycle (1) over `h` under the held command c, the wheel angle by its lag.
  void Hold(const Command& c, Scalar h, PredictedPose<Scalar>* p) const {
    using std::ceil;
    using std::cos;
    using std::sin;
    using std::tan;
    if (!(h > Scalar(0))) return;
    // kSubsteps RK4 steps per sample T of the hold, at least one, at most kMaxHoldSubsteps.
    const Scalar wanted = ceil(Scalar(kSubsteps) * h / sample_time_s_);
    const int n = wanted < Scalar(1) ? 1 : (wanted > Scalar(kMaxHoldSubsteps) ? kMaxHoldSubsteps : int(wanted));
    const Scalar hh = h / Scalar(n), v = c.speed_mps, l = wheelbase_m_;
    for (int i = 0; i < n; ++i) {
      // Without a lag the wheel takes the command at once.
      const Scalar d0 = decay_ > Scalar(0) ? p->steer_rad : c.steer_rad,
                   d_mid = Lagged(c.steer_rad, d0, hh / Scalar(2)), d_end = Lagged(c.steer_rad, d0, hh);
      const Scalar r1 = v * tan(d0) / l, r2 = v * tan(d_mid) / l, r4 = v * tan(d_end) / l;
      const Scalar h0 = p->heading_rad;
      const Scalar k1x = v * cos(h0), k1y = v * sin(h0);
      const Scalar h2 = h0 + hh / Scalar(2) * r1;
      const Scalar k2x = v * cos(h2), k2y = v * sin(h2);
      const Scalar h3 = h0 + hh / Scalar(2) * r2;
      const Scalar k3x = v * cos(h3), k3y = v * sin(h3);
      const Scalar h4 = h0 + hh * r2;
      const Scalar k4x = v * cos(h4), k4y = v * sin(h4);
      p->x_m += hh / Scalar(6) * (k1x + Scalar(2) * k2x + Scalar(2) * k3x + k4x);
      p->y_m += hh / Scalar(6) * (k1y + Scalar(2) * k2y + Scalar(2) * k3y + k4y);
      p->heading_rad += hh / Scalar(6) * (r1 + Scalar(4) * r2 + r4);
      p->steer_rad = d_end;
    }
  }

  ActuatorModel<Scalar> model_{};
  Scalar wheelbase_m_{1};
  Scalar sample_time_s_{1};
  bool valid_{false};
  int whole_{0};
  Scalar fraction_{0};
  Scalar decay_{0};
  std::array<Command, kCapacity> commands_{};
  int head_{0};
  Scalar wheel_rad_{0};
  Scalar wheel_before_rad_{0};  // the wheel angle one sample before wheel_rad_
};

/// The error the controller steps on when the actuator delays its command: the predicted pose at
/// t + lead_s (ActuatorPredictor::Predict from the pose measured at t, `now`'s pose plus the
/// measured error) against the reference at t + lead_s, `arrival`. With `slip` enabled the heading is carried as
/// the kinematic heading (measured heading − α_r at `now`) and handed back with α_r at `arrival` added, which
/// the controller's own slip step takes off again (Controller::Step). `observer_heading_rad`: the
/// slip observer's d̂_φ (StepOutcome::observer_heading_rad of the last step), taken off and handed
/// back the same way.
template <typename Scalar>
StateVector<Scalar> PredictedError(const ActuatorPredictor<Scalar>& predictor, const SlipModel<Scalar>& slip,
                                   Scalar wheelbase_m, const ReferenceSample<Scalar>& now,
                                   const ReferenceSample<Scalar>& arrival, const StateVector<Scalar>& measured,
                                   Scalar observer_heading_rad = Scalar(0)) {
  if (!predictor.active()) return measured;
  const Scalar slip_now = SlipFeedforwardAt(slip, now, wheelbase_m).heading_rad + observer_heading_rad;
  const Scalar slip_arrival = SlipFeedforwardAt(slip, arrival, wheelbase_m).heading_rad + observer_heading_rad;
  const PredictedPose<Scalar> p =
      predictor.Predict(now.x_m + measured(0), now.y_m + measured(1), now.heading_rad + measured(2) - slip_now);
  return StateVector<Scalar>(p.x_m - arrival.x_m, p.y_m - arrival.y_m,
                             WrapAngle(p.heading_rad - arrival.heading_rad) + slip_arrival);
}

/// The `predict` rule's estimate (DropoutRule::kPredict): the pose of the last measurement, carried
/// one sample at a time through the commands the car received since (ActuatorPredictor::
/// PropagateSample). The heading is kept as the kinematic heading (less the slip angle `slip_rad`
/// that the controller's slip step takes off, the feedforward's α_r plus the observer's d̂_φ), as
/// in PredictedError. One type for the simulator and the firmware loop.
template <typename Scalar>
class DropoutEstimate {
 public:
  /// A measured error at the reference sample `now`: the estimate restarts at its pose.
  void Measure(const ReferenceSample<Scalar>& now, const StateVector<Scalar>& error, Scalar slip_rad) {
    pose_ = {now.x_m + error(0), now.y_m + error(1), now.heading_rad + error(2) - slip_rad, Scalar(0)};
    valid_ = true;
  }

  /// On a lost measurement: the estimate carried one sample on and its error to `now`, with the
  /// slip angle handed back. False (and `error` untouched) before the first measurement.
  bool Predict(const ActuatorPredictor<Scalar>& predictor, const ReferenceSample<Scalar>& now, Scalar slip_rad,
               StateVector<Scalar>* error) {
    if (!valid_) return false;
    pose_ = predictor.PropagateSample(pose_.x_m, pose_.y_m, pose_.heading_rad);
    *error = StateVector<Scalar>(pose_.x_m - now.x_m, pose_.y_m - now.y_m,
                                 WrapAngle(pose_.heading_rad - now.heading_rad) + slip_rad);
    return true;
  }

 private:
  PredictedPose<Scalar> pose_{};
  bool valid_ = false;
};

}  // namespace almmpc
