// almmpc — reference trajectories of Section 4: the circle (Example 1) and the figure-eight
// (Example 2), with speed, heading, curvature and steering angle computed analytically.
#pragma once

#include <cmath>
#include <limits>

#include "online/constants.h"

#include "online/model.h"

namespace almmpc {

/// One sample of the desired state d = [x_d, y_d, φ_d] and input u_d = [v_d, δ_d] of (1).
template <typename Scalar>
struct ReferenceSample {
  Scalar time_s{0};
  Scalar x_m{0};
  Scalar y_m{0};
  Scalar heading_rad{0};         ///< φ_d, unwrapped (continuous in time).
  Scalar speed_mps{0};           ///< v_d = ‖ṗ‖.
  Scalar curvature_per_m{0};     ///< κ = (ẋÿ − ẏẍ)/v_d³.
  Scalar steer_rad{0};           ///< δ_d = atan(l κ).
  Scalar heading_rate_radps{0};  ///< φ̇_d = κ v_d.
  /// v̇_d and φ̈_d over the sample: set by IntervalInput (the interval reference input), 0 from a
  /// reference's Sample. The slip feedforward's transient terms use them (online/slip.h).
  Scalar accel_mps2{0};
  Scalar heading_accel_radps2{0};

  OperatingPoint<Scalar> Operating() const { return {heading_rad, speed_mps, steer_rad}; }
};

enum class ReferenceKind { kCircle, kFigureEight };

/// The largest term p, q of a figure-eight's frequency ratio w₁ : w₂ = p : q.
inline constexpr int kMaxFigureEightTerm = 16;

/// Writes the coprime p, q ≤ kMaxFigureEightTerm with w₁/w₂ = p/q (to a relative 64 ε of the
/// scalar) and returns true; false when there are none (or w₁, w₂ are not finite and positive).
/// The smallest such q gives coprime terms. At most kMaxFigureEightTerm trials.
template <typename Scalar>
bool FigureEightRatio(Scalar w1, Scalar w2, int* p, int* q) {
  using std::abs;
  using std::round;
  if (!(w1 > Scalar(0) && w2 > Scalar(0)) || !(w1 < std::numeric_limits<Scalar>::infinity()) ||
      !(w2 < std::numeric_limits<Scalar>::infinity()))
    return false;
  const Scalar ratio = w1 / w2, tolerance = Scalar(64) * std::numeric_limits<Scalar>::epsilon();
  for (int k = 1; k <= kMaxFigureEightTerm; ++k) {
    const Scalar n = round(Scalar(k) * ratio);
    if (n >= Scalar(1) && n <= Scalar(kMaxFigureEightTerm) && abs(n / Scalar(k) - ratio) <= tolerance * ratio) {
      *p = static_cast<int>(n);
      *q = k;
      return true;
    }
  }
  return false;
}

/// Circle of radius r travelled counter-clockwise at speed v from polar angle `phase`:
///   p(t) = c + r [cos θ, sin θ], θ = phase + (v/r) t, φ_d = θ + π/2, δ_d = atan(l/r).
/// Figure-eight x_d = a sin(w₁ t), y_d = b sin(w₂ t): v_d = ‖ṗ‖, φ_d = atan2(ẏ, ẋ) unwrapped,
/// κ = (ẋÿ − ẏẍ)/v_d³, δ_d = atan(l κ).
template <typename Scalar>
struct Reference {
  ReferenceKind kind{ReferenceKind::kCircle};
  // Circle.
  Scalar radius_m{0.8};
  Scalar speed_mps{0.4};
  Scalar center_x_m{0};
  Scalar center_y_m{0};
  Scalar phase_rad{0};
  // Figure-eight.
  Scalar amplitude_x_m{1};
  Scalar amplitude_y_m{1};
  Scalar frequency_x_radps{0.1};
  Scalar frequency_y_radps{0.2};

  /// The reference at time t ≥ 0 for a vehicle of wheelbase l.
  ReferenceSample<Scalar> Sample(Scalar time_s, Scalar wheelbase_m) const {
    return kind == ReferenceKind::kCircle ? SampleCircle(time_s, wheelbase_m) : SampleFigureEight(time_s, wheelbase_m);
  }

  /// The period in s: 2πr/v for the circle; for the figure-eight 2πq/w₂ (= 2πp/w₁) when
  /// w₁ : w₂ = p : q (FigureEightRatio), else 0: such a curve never closes.
  Scalar PeriodS() const {
    if (kind == ReferenceKind::kCircle) return Scalar(2) * Scalar(kPi) * radius_m / speed_mps;
    int p = 0, q = 0;
    if (!FigureEightRatio(frequency_x_radps, frequency_y_radps, &p, &q)) return Scalar(0);
    return Scalar(2) * Scalar(kPi) * Scalar(q) / frequency_y_radps;
  }

 private:
  ReferenceSample<Scalar> SampleCircle(Scalar t, Scalar l) const {
    using std::atan;
    using std::cos;
    using std::sin;
    ReferenceSample<Scalar> s;
    const Scalar theta = phase_rad + speed_mps / radius_m * t;
    s.time_s = t;
    s.x_m = center_x_m + radius_m * cos(theta);
    s.y_m = center_y_m + radius_m * sin(theta);
    s.heading_rad = theta + Scalar(kPi) / Scalar(2);
    s.speed_mps = speed_mps;
    s.curvature_per_m = Scalar(1) / radius_m;
    s.steer_rad = atan(l / radius_m);
    s.heading_rate_radps = speed_mps / radius_m;
    return s;
  }

  ReferenceSample<Scalar> SampleFigureEight(Scalar t, Scalar l) const {
    using std::atan;
    using std::atan2;
    using std::cos;
    using std::floor;
    using std::isfinite;
    using std::sin;
    using std::sqrt;
    const Scalar a = amplitude_x_m, b = amplitude_y_m;
    const Scalar w1 = frequency_x_radps, w2 = frequency_y_radps;
    const Scalar xd = a * w1 * cos(w1 * t), yd = b * w2 * cos(w2 * t);
    const Scalar xdd = -a * w1 * w1 * sin(w1 * t), ydd = -b * w2 * w2 * sin(w2 * t);
    ReferenceSample<Scalar> s;
    s.time_s = t;
    s.x_m = a * sin(w1 * t);
    s.y_m = b * sin(w2 * t);
    const Scalar v2 = xd * xd + yd * yd;
    s.speed_mps = sqrt(v2);
    s.curvature_per_m = (xd * ydd - yd * xdd) / (v2 * s.speed_mps);
    s.steer_rad = atan(l * s.curvature_per_m);
    s.heading_rate_radps = s.curvature_per_m * s.speed_mps;
    // Unwrapping, analytically: atan2(ẏ, ẋ) jumps by ∓2π exactly where ẏ changes sign while
    // ẋ < 0, i.e. at t_j = (π/2 + jπ)/w₂. Count those crossings in [0, t]; each adds ±2π
    // according to the direction in which ẏ crosses zero (the sign of ÿ there). Whole periods
    // are counted at once, so the loop runs over one period at most (2q ≤ 2·kMaxFigureEightTerm
    // crossings). No period, or t not finite: the heading is NaN (the scenario refuses the first;
    // the controller reports the second as kInvalidReference).
    const Scalar period = PeriodS();
    if (!(period > Scalar(0)) || !isfinite(t)) {
      s.heading_rad = std::numeric_limits<Scalar>::quiet_NaN();
      return s;
    }
    const Scalar whole = t >= Scalar(0) ? floor(t / period) : Scalar(0);
    const Scalar rest = t - whole * period;
    const Scalar window = sqrt(std::numeric_limits<Scalar>::epsilon()) * period;
    const Scalar turns = whole * Scalar(TurnsUpTo(period, Scalar(1), Scalar(0))) + Scalar(TurnsUpTo(rest, yd, window));
    s.heading_rad = atan2(yd, xd) + Scalar(2) * Scalar(kPi) * turns;
    return s;
  }

  // The signed number of 2π jumps of atan2(ẏ, ẋ) in [0, t], for 0 ≤ t ≤ PeriodS() (or t < 0: 0).
  // A crossing within `window` of t counts by the sign of ẏ there, `yd` (as atan2 sees it), so
  // that the count and atan2's branch agree at a sample that falls on a crossing.
  int TurnsUpTo(Scalar t, Scalar yd, Scalar window) const {
    using std::cos;
    using std::signbit;
    using std::sin;
    const Scalar a = amplitude_x_m, b = amplitude_y_m;
    const Scalar w1 = frequency_x_radps, w2 = frequency_y_radps;
    int turns = 0;
    for (int j = 0; j <= 2 * kMaxFigureEightTerm; ++j) {
      const Scalar tj = (Scalar(kPi) / Scalar(2) + Scalar(j) * Scalar(kPi)) / w2;
      if (tj > t + window) break;
      if (!(a * w1 * cos(w1 * tj) < Scalar(0))) continue;
      const bool down = -b * w2 * w2 * sin(w2 * tj) < Scalar(0);  // ẏ goes from + to −: atan2 from π to −π
      const bool crossed = tj < t - window || (down ? signbit(yd) : !signbit(yd));
      if (crossed) turns += down ? 1 : -1;
    }
    return turns;
  }
};

/// The reference input over one sample (docs/tracking.md "Reference input"): `now` with its speed,
/// curvature, steering and heading rate replaced by those of the constant (v, δ) that carries the
/// kinematic bicycle from `now`'s pose with `now`'s heading through `next`'s heading change over
/// T = next.time_s − now.time_s: the circular arc of the reference's length over the sample,
/// s = T (v_d(t) + v_d(t+T))/2 (the trapezoid rule), and its turn Δφ = φ_d(t+T) − φ_d(t), so
/// v = s/T, κ = Δφ/s, δ = atan(l κ).
/// Under the zero-order hold the sample's own (v_d(t), δ_d(t)) lag the reference by half a sample
/// wherever it accelerates or its curvature changes (an along-track error ∝ a T²/2 a step); this
/// input makes x = 0 an equilibrium of the sampled loop up to the third order of T. Equal to `now`'s
/// on a circle at constant speed. Returns `now` unchanged when any number is not finite, T ≤ 0 or
/// the reference stands still. Also sets v̇_d and φ̈_d, the differences of the two samples' speeds and
/// heading rates over T.
template <typename Scalar>
ReferenceSample<Scalar> IntervalInput(const ReferenceSample<Scalar>& now, const ReferenceSample<Scalar>& next,
                                      Scalar wheelbase_m) {
  using std::abs;
  using std::atan;
  using std::hypot;
  using std::isfinite;
  const Scalar t = next.time_s - now.time_s;
  const Scalar chord = hypot(next.x_m - now.x_m, next.y_m - now.y_m);
  const Scalar turn = next.heading_rad - now.heading_rad;
  if (!(t > Scalar(0)) || !isfinite(t) || !isfinite(chord) || !isfinite(turn) || !(chord > Scalar(0)) ||
      !(abs(turn) < Scalar(kPi)))
    return now;
  // The distance along the reference by the trapezoid rule, exact at constant speed (a reference
  // of one speed keeps it, and a table without a speed axis covers it).
  const Scalar length = t * (now.speed_mps + next.speed_mps) / Scalar(2);
  if (!(length > Scalar(0)) || !isfinite(length)) return now;
  ReferenceSample<Scalar> out = now;
  out.speed_mps = length / t;
  out.curvature_per_m = turn / length;
  out.steer_rad = atan(wheelbase_m * out.curvature_per_m);
  out.heading_rate_radps = turn / t;
  out.accel_mps2 = (next.speed_mps - now.speed_mps) / t;
  out.heading_accel_radps2 = (next.heading_rate_radps - now.heading_rate_radps) / t;
  if (!isfinite(out.speed_mps) || !isfinite(out.curvature_per_m) || !isfinite(out.steer_rad) ||
      !isfinite(out.accel_mps2) || !isfinite(out.heading_accel_radps2))
    return now;
  return out;
}

}  // namespace almmpc
