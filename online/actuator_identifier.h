// almmpc — the input delay identified online within the range the user states
// (`vehicle.input_delay_range_s`, docs/tracking.md, "Delay and lag"). A real car's delay is known
// to tens of per cent at best; a Smith predictor told a delay 50 % short oscillates at the
// steering-rate limit. ActuatorDelayIdentifier runs one ActuatorPredictor per candidate delay
// (the steering lag τ as told), scores each by how well it predicted the heading the car was
// measured at one sample after the last measurement, and hands the controller the best.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "online/actuator.h"
#include "online/model.h"
#include "online/reference.h"

namespace almmpc {

/// Candidates of the delay: an even grid over [low, high] in which the told delay replaces the
/// nearest point. Each keeps its own buffer of the commands sent (ActuatorPredictor, fixed size:
/// kCandidates · (kMaxDelaySamples + 2) commands, about 4 KB each in double), so the identifier
/// allocates nothing and its work per sample is kCandidates predictions of one sample.
///
/// The score of a candidate is the squared heading-rate residual of its one-sample prediction
/// (PropagateSample from the last measured pose through the commands that acted since), summed
/// with a memory of `memory_s` (an exponential forgetting factor e^{−T/memory}). Only consecutive
/// measurements score: across a lost one the identifier waits for the next pair. The current
/// candidate changes only when another's score is below `hysteresis` times its own and below it
/// by more than the noise floor (kNoiseRateRadps), so on a straight or a constant turn, where
/// every candidate predicts the same, it never moves; and not before `warmup_s` of scored pairs
/// since Reset (the start's transient, the dynamic plant's tyres building their slip, reads as
/// any delay: switching on it cost the known dynamic rows of sweep B 30 % against 19 %, docs/tracking.md).
template <typename Scalar, int kCandidates = 9>
class ActuatorDelayIdentifier {
  static_assert(kCandidates >= 1, "ActuatorDelayIdentifier: at least one candidate");

 public:
  /// The score's memory, s, and the switching threshold (a score below this share of the current's).
  static constexpr double kDefaultMemoryS = 3.0;
  static constexpr double kDefaultHysteresis = 0.8;
  /// Scored pairs, in s of samples, before the first switch.
  static constexpr double kDefaultWarmupS = 1.0;
  /// The longest warm-up, in samples: warmup_s / T above it is refused, so the count of pairs
  /// stays within a 32-bit long.
  static constexpr double kMaxWarmupSamples = 1e9;
  /// A heading-rate residual below this, rad/s, is noise: scores closer than its sum over the
  /// memory never switch (0.057°/s; a 50 % delay error on a lane change gives tens of times more).
  static constexpr double kNoiseRateRadps = 1e-3;

  ActuatorDelayIdentifier() = default;
  /// `told`: what the scenario says of the actuator; the identifier starts on it. [low_s, high_s]:
  /// the delay's range (low = high = told delay: one candidate, the told predictor itself).
  /// Invalid (valid() false) when the range is not finite, not ordered, does not hold the told
  /// delay, the memory, hysteresis or warm-up is out of its range, or a candidate is not a valid actuator model at the vehicle's sample time.
  ActuatorDelayIdentifier(const ActuatorModel<Scalar>& told, Scalar low_s, Scalar high_s,
                          const VehicleParams<Scalar>& vehicle, Scalar memory_s = Scalar(kDefaultMemoryS),
                          Scalar hysteresis = Scalar(kDefaultHysteresis), Scalar warmup_s = Scalar(kDefaultWarmupS))
      : sample_time_s_(vehicle.sample_time_s), hysteresis_(hysteresis) {
    using std::abs;
    using std::ceil;
    using std::exp;
    using std::isfinite;
    const bool ordered = isfinite(low_s) && isfinite(high_s) && low_s >= Scalar(0) && low_s <= told.input_delay_s &&
                         told.input_delay_s <= high_s;
    const bool tuned = isfinite(memory_s) && memory_s > Scalar(0) && isfinite(hysteresis) && hysteresis > Scalar(0) &&
                       hysteresis <= Scalar(1) && isfinite(warmup_s) && warmup_s >= Scalar(0) &&
                       warmup_s <= Scalar(kMaxWarmupSamples) * vehicle.sample_time_s;
    if (!ordered || !tuned || !told.IsValid(vehicle.sample_time_s)) return;
    count_ = high_s > low_s ? kCandidates : 1;
    std::array<Scalar, kCandidates> delays{};
    int nearest = 0;
    for (int i = 0; i < count_; ++i) {
      delays[static_cast<std::size_t>(i)] =
          count_ == 1 ? told.input_delay_s : low_s + (high_s - low_s) * Scalar(i) / Scalar(count_ - 1);
      if (abs(delays[static_cast<std::size_t>(i)] - told.input_delay_s) <
          abs(delays[static_cast<std::size_t>(nearest)] - told.input_delay_s))
        nearest = i;
    }
    delays[static_cast<std::size_t>(nearest)] = told.input_delay_s;
    told_ = nearest;
    for (int i = 0; i < count_; ++i) {
      ActuatorModel<Scalar> m = told;
      m.input_delay_s = delays[static_cast<std::size_t>(i)];
      candidates_[static_cast<std::size_t>(i)] = ActuatorPredictor<Scalar>(m, vehicle);
      if (!candidates_[static_cast<std::size_t>(i)].valid()) return;
    }
    forget_ = exp(-sample_time_s_ / memory_s);
    // The pairs before the first switch (1e-6: a whole number of samples stays whole).
    warmup_pairs_ = static_cast<long>(ceil(warmup_s / sample_time_s_ - Scalar(1e-6)));
    // A steady residual of kNoiseRateRadps, summed over the memory: the integration error of the
    // predictors on a constant turn stays far below it, a real mismatch far above.
    floor_ = Scalar(kNoiseRateRadps * kNoiseRateRadps) / (Scalar(1) - forget_);
    valid_ = true;
    current_ = told_;
  }

  bool valid() const { return valid_; }
  /// More than one candidate: the delay is identified.
  bool identifying() const { return valid_ && count_ > 1; }
  int candidates() const { return count_; }
  /// The predictor the controller steps on (while invalid, an inactive one: no prediction).
  const ActuatorPredictor<Scalar>& current() const { return candidates_[static_cast<std::size_t>(current_)]; }
  /// The delay currently believed, s.
  Scalar delay_s() const { return current().model().input_delay_s; }
  /// How often the current candidate changed since Reset.
  int switches() const { return switches_; }
  /// The pairs of consecutive measurements scored since Reset.
  long scored() const { return scored_; }
  /// The delay of candidate i, 0 <= i < candidates(), and its score (tests, diagnostics).
  Scalar candidate_delay_s(int i) const { return candidates_[static_cast<std::size_t>(i)].model().input_delay_s; }
  Scalar score(int i) const { return scores_[static_cast<std::size_t>(i)]; }

  /// Starts at steady state (ActuatorPredictor::Reset) on the told delay, with no scores.
  void Reset(Scalar speed_mps, Scalar steer_rad) {
    for (int i = 0; i < count_; ++i) {
      candidates_[static_cast<std::size_t>(i)].Reset(speed_mps, steer_rad);
      scores_[static_cast<std::size_t>(i)] = Scalar(0);
    }
    current_ = told_;
    switches_ = 0;
    scored_ = 0;
    have_last_ = false;
  }

  /// The pose measured at this sample, before the step (the heading as the predictor carries it:
  /// less the slip angle, as PredictedError takes it). Scores the candidates against the pose
  /// measured one sample before, if there was one, and picks the current candidate. Non-finite
  /// poses are ignored (and break the pair, as a loss does).
  void Measure(Scalar x_m, Scalar y_m, Scalar heading_rad) {
    using std::isfinite;
    if (!valid_) return;
    if (!(isfinite(x_m) && isfinite(y_m) && isfinite(heading_rad))) {
      have_last_ = false;
      return;
    }
    if (have_last_ && count_ > 1) {
      int best = 0;
      for (int i = 0; i < count_; ++i) {
        const std::size_t c = static_cast<std::size_t>(i);
        const PredictedPose<Scalar> p = candidates_[c].PropagateSample(last_.x_m, last_.y_m, last_.heading_rad);
        const Scalar rate = WrapAngle(heading_rad - p.heading_rad) / sample_time_s_;
        const Scalar next = forget_ * scores_[c] + rate * rate;
        // A non-finite residual (a command the predictor could not carry) scores as nothing new.
        if (isfinite(next)) scores_[c] = next;
        if (scores_[c] < scores_[static_cast<std::size_t>(best)]) best = i;
      }
      const Scalar best_score = scores_[static_cast<std::size_t>(best)],
                   current_score = scores_[static_cast<std::size_t>(current_)];
      ++scored_;
      if (scored_ >= warmup_pairs_ && best != current_ && best_score < hysteresis_ * current_score &&
          current_score - best_score > floor_) {
        current_ = best;
        ++switches_;
      }
    }
    last_ = {x_m, y_m, heading_rad, Scalar(0)};
    have_last_ = true;
  }

  /// A lost measurement: the next one starts a new pair.
  void Lose() { have_last_ = false; }

  /// Records the command sent at this sample in every candidate (ActuatorPredictor::Commit).
  void Commit(Scalar speed_mps, Scalar steer_rad) {
    for (int i = 0; i < count_; ++i) candidates_[static_cast<std::size_t>(i)].Commit(speed_mps, steer_rad);
  }

 private:
  std::array<ActuatorPredictor<Scalar>, kCandidates> candidates_{};
  std::array<Scalar, kCandidates> scores_{};
  Scalar sample_time_s_{1};
  Scalar hysteresis_{Scalar(kDefaultHysteresis)};
  Scalar forget_{0};
  Scalar floor_{0};
  PredictedPose<Scalar> last_{};
  int count_{1};
  int told_{0};
  int current_{0};
  int switches_{0};
  long warmup_pairs_{0};
  long scored_{0};
  bool have_last_{false};
  bool valid_{false};
};

}  // namespace almmpc
