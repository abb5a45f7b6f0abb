// almmpc embedding example: the firmware's control loop on headers that `almmpc codegen` emits
// from the scenario alone (docs/embedding.md, "Firmware from the scenario"):
//
//   almmpc grid --config car.json --out table.json
//   almmpc codegen --table table.json --config car.json --path --name Car --scalar float --out-dir fw/
//
// gives fw/Car.hpp (the table), fw/CarController.hpp (the whole configuration and a constructor
// that needs nothing else) and fw/CarPath.hpp (the route). Every sample the firmware measures the
// rear axle's pose, steps, and transmits (v, δ), passing the steering it sent on to the next step.
// On a lost measurement it acts as the scenario's dropout rule says (`predict`: on the pose
// carried through the commands sent since the last measurement). With the scenario's preview the
// controller gets the route's next kHorizon samples too. With the scenario's
// vehicle.input_delay_range_s (Firmware::kIdentifyDelay) it predicts with the delay identified
// online within that range, as simulate does. No heap, no exceptions.
#pragma once

#include <array>
#include <cstddef>

#include "online/actuator.h"
#include "online/controller.h"
#include "online/path_sample.h"

namespace example {

/// What the firmware sends to the actuators.
template <typename Scalar>
struct Command {
  Scalar speed_mps{0};
  Scalar steer_rad{0};
};

/// The loop of one car: `Firmware` is a generated `<name>Controller`, `Route` a generated
/// `<name>Path`.
template <typename Firmware, typename Route>
class FirmwareLoop {
 public:
  using Scalar = typename Firmware::Scalar;

  /// At start: the car stands on the route's first sample with its command (the steering it had
  /// before the first sample is the reference's).
  FirmwareLoop() {
    const almmpc::ReferenceSample<Scalar> start = almmpc::ToReferenceSample(Route::AtTime(Scalar(0)));
    previous_steer_ = start.steer_rad;
    firmware_.predictor.Reset(start.speed_mps, start.steer_rad);
    if constexpr (Firmware::kIdentifyDelay) firmware_.identifier.Reset(start.speed_mps, start.steer_rad);
  }

  /// Sample k (t = k T): the pose measured at the rear axle, or measured = false when the
  /// measurement was lost. Returns the command to transmit; never throws, never allocates.
  Command<Scalar> Step(long k, Scalar x_m, Scalar y_m, Scalar heading_rad, bool measured) {
    // The reference's time: t, or with the scenario's reference_index arc the time of the car's
    // foot on the route (on a lost measurement the clock runs on).
    Scalar t = static_cast<Scalar>(k) * Firmware::kSampleTimeS;
    if (Route::kArcIndex) t = measured ? clock_.Measure(Route::View(), x_m, y_m) : clock_.Coast(Firmware::kSampleTimeS);
    // With an input delay or a steering lag, the controller steps at the sample the command acts
    // at (t + d + τ) on the error predicted to then (docs/tracking.md, "Delay and lag").
    const Scalar lead = Predictor().lead_s();
    const almmpc::ReferenceSample<Scalar> now = Sample(t), ref = lead > Scalar(0) ? Sample(t + lead) : now;
    almmpc::StateVector<Scalar> error = almmpc::StateVector<Scalar>::Zero();
    const bool known = Estimate(now, x_m, y_m, heading_rad, measured, &error);
    error = almmpc::PredictedError(Predictor(), config_.slip, Route::kWheelbaseM, now, ref, error, observer_heading_);
    // With the scenario's preview: the reference at the horizon's samples after ref's own.
    const almmpc::ReferenceSample<Scalar>* ahead = nullptr;
    if constexpr (Firmware::kPreview) {
      for (int i = 0; i < Firmware::kHorizon; ++i)
        preview_[static_cast<std::size_t>(i)] =
            Sample(ref.time_s + static_cast<Scalar>(i + 1) * Firmware::kSampleTimeS);
      ahead = preview_.data();
    }
    const auto step = firmware_.controller.Step(ref, error, known, previous_steer_, measured, ahead);
    observer_heading_ = step.observer_heading_rad;
    Command<Scalar> command;
    command.speed_mps = ref.speed_mps + step.u_quantized(0);
    command.steer_rad = ref.steer_rad + step.steer_feedforward_rad + step.u_quantized(1);
    previous_steer_ = command.steer_rad;  // the rate limit of the next step starts from it
    firmware_.predictor.Commit(command.speed_mps, command.steer_rad - step.steer_feedforward_rad);
    if constexpr (Firmware::kIdentifyDelay)
      firmware_.identifier.Commit(command.speed_mps, command.steer_rad - step.steer_feedforward_rad);
    last_status_ = step.status;
    return command;
  }

  /// The lateral error of a pose to the route (the projection near the last one).
  Scalar LateralError(Scalar x_m, Scalar y_m) {
    const almmpc::PathFoot<Scalar> foot = Route::Project(x_m, y_m, s_hint_);
    s_hint_ = foot.s_m;
    return foot.lateral_m;
  }

  almmpc::StepStatus last_status() const { return last_status_; }
  /// The input delay the loop predicts with, s: the told one, or the identified one.
  Scalar input_delay_s() const { return Predictor().model().input_delay_s; }

 private:
  static almmpc::ReferenceSample<Scalar> Sample(Scalar t) {
    return almmpc::PathControlSample(Route::View(), t, Firmware::kSampleTimeS, Route::kWheelbaseM,
                                     Route::kIntervalInput);
  }

  // The predictor of the commands sent that the loop steps on: the identified delay's, else the told one.
  const almmpc::ActuatorPredictor<Scalar>& Predictor() const {
    if constexpr (Firmware::kIdentifyDelay) {
      return firmware_.identifier.current();
    } else {
      return firmware_.predictor;
    }
  }

  // The error the controller steps on: the measured one; on a loss under the `predict` rule, the
  // one of the last measured pose carried through the commands sent since. Returns whether there
  // is one (false: the controller applies its dropout input).
  bool Estimate(const almmpc::ReferenceSample<Scalar>& now, Scalar x_m, Scalar y_m, Scalar heading_rad, bool measured,
                almmpc::StateVector<Scalar>* error) {
    const Scalar slip =
        almmpc::SlipFeedforwardAt(config_.slip, now, Route::kWheelbaseM).heading_rad + observer_heading_;
    if (measured) {
      *error =
          almmpc::StateVector<Scalar>(x_m - now.x_m, y_m - now.y_m, almmpc::WrapAngle(heading_rad - now.heading_rad));
      // The identifier scores on the measured pose, the heading less the slip angle.
      if constexpr (Firmware::kIdentifyDelay)
        firmware_.identifier.Measure(now.x_m + (*error)(0), now.y_m + (*error)(1),
                                     now.heading_rad + (*error)(2) - slip);
      estimate_.Measure(now, *error, slip);
      return true;
    }
    if constexpr (Firmware::kIdentifyDelay) firmware_.identifier.Lose();
    if (Firmware::kDropoutRule != almmpc::DropoutRule::kPredict) return false;
    return estimate_.Predict(Predictor(), now, slip, error);
  }

  Firmware firmware_;
  const almmpc::ControllerConfig<Scalar> config_ = Firmware::Config();
  Scalar previous_steer_{0};
  Scalar observer_heading_{0};
  Scalar s_hint_{Scalar(NAN)};
  almmpc::DropoutEstimate<Scalar> estimate_;
  std::array<almmpc::ReferenceSample<Scalar>, Firmware::kHorizon> preview_{};
  almmpc::PathClock<Scalar> clock_;
  almmpc::StepStatus last_status_ = almmpc::StepStatus::kInvalidConfig;
};

}  // namespace example
