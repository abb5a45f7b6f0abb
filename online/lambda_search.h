// almmpc — the safeguarded one-dimensional minimisation over the multiplier λ used by the exact
// and structured solvers (37).
#pragma once

#include <array>
#include <cmath>
#include <limits>

namespace almmpc {

/// Options of MinimizeOverLambda. Defaults resolve λ* to ~1e-12 relative.
template <typename Scalar>
struct LambdaSearchOptions {
  static constexpr int kMaxScanPoints = 64;
  Scalar relative_tolerance{Scalar(1e-12)};   ///< on λ* (refinement stops when the bracket is this narrow).
  Scalar lowest_offset_ratio{Scalar(1e-12)};  ///< first scan point: λ − λ_low = ratio · λ_scale.
  Scalar upper_margin{Scalar(1e6)};           ///< last scan point: margin × the asymptotic scale of λ.
  int scan_points{48};                        ///< log-spaced bracketing points, 4…kMaxScanPoints.
  int max_refine_iterations{200};             ///< per bracket.
  int max_extensions{8};                      ///< scan extensions beyond either end.
  Scalar extension_factor{Scalar(1e4)};       ///< each extension multiplies/divides the end offset by this.
  int max_brackets{4};                        ///< sign changes refined (L is unimodal in theory: 1).

  bool IsValid() const {
    return std::isfinite(relative_tolerance) && relative_tolerance > Scalar(0) && std::isfinite(lowest_offset_ratio) &&
           lowest_offset_ratio > Scalar(0) && std::isfinite(upper_margin) && upper_margin >= Scalar(1) &&
           scan_points >= 4 && scan_points <= kMaxScanPoints && max_refine_iterations >= 1 && max_extensions >= 0 &&
           std::isfinite(extension_factor) && extension_factor > Scalar(1) && max_brackets >= 1;
  }
};

/// L(λ) and dL/dλ at one λ. For the solvers here dL/dλ = −c(Y) by the envelope theorem
/// (docs/controller.md): the slope is exact, not a finite difference.
template <typename Scalar>
struct LambdaPoint {
  Scalar value{0};
  Scalar slope{0};
};

enum class LambdaOutcome : unsigned char {
  kInterior,      ///< a stationary point dL/dλ = 0 at finite λ > λ_low.
  kAtInfinity,    ///< the infimum is the limit λ → ∞ (`limit_value`).
  kAtLowerBound,  ///< L still increasing at the smallest offset probed: the infimum is at λ → λ_low⁺.
};

template <typename Scalar>
struct LambdaSearchResult {
  Scalar offset{0};  ///< λ* − λ_low; at kAtInfinity the largest offset probed.
  Scalar value{0};   ///< L(λ*), or `limit_value` at kAtInfinity.
  LambdaOutcome outcome{LambdaOutcome::kInterior};
  int evaluations{0};
};

namespace internal {

/// Brent's zero finder (Brent 1973, "zeroin") on φ(s) = dL/dλ at λ = λ_low + eˢ over [s_a, s_b],
/// φ(s_a) < 0 ≤ φ(s_b). Bounded by `max_iterations`. Returns the final s and L there.
template <typename Scalar, typename Evaluate>
void RefineStationaryPoint(const Evaluate& evaluate, Scalar lambda_low, Scalar s_a, LambdaPoint<Scalar> point_a,
                           Scalar s_b, LambdaPoint<Scalar> point_b, const LambdaSearchOptions<Scalar>& options,
                           int* evaluations, Scalar* s_out, Scalar* value_out) {
  using std::abs;
  using std::exp;
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  // δλ = t δs: a bracket of width δs ≤ tol·(λ_low + t)/t in s is tol relative in λ.
  const Scalar t_b = exp(s_b);
  const Scalar tolerance = options.relative_tolerance * (lambda_low + t_b) / t_b;
  Scalar a = s_a, b = s_b, c = s_a;
  Scalar fa = point_a.slope, fb = point_b.slope, fc = fa;
  Scalar value_b = point_b.value;
  Scalar d = b - a, e = d;
  for (int iteration = 0; iteration < options.max_refine_iterations; ++iteration) {
    if ((fb > 0 && fc > 0) || (fb < 0 && fc < 0)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (abs(fc) < abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
      // value_b must follow b: re-evaluated below when b moved to the other end.
      value_b = std::numeric_limits<Scalar>::quiet_NaN();
    }
    const Scalar tol1 = Scalar(2) * eps * abs(b) + Scalar(0.5) * tolerance;
    const Scalar xm = Scalar(0.5) * (c - b);
    if (abs(xm) <= tol1 || fb == Scalar(0)) break;
    if (abs(e) >= tol1 && abs(fa) > abs(fb)) {
      const Scalar s = fb / fa;
      Scalar p, q;
      if (a == c) {
        p = Scalar(2) * xm * s;
        q = Scalar(1) - s;
      } else {
        const Scalar qa = fa / fc, r = fb / fc;
        p = s * (Scalar(2) * xm * qa * (qa - r) - (b - a) * (r - Scalar(1)));
        q = (qa - Scalar(1)) * (r - Scalar(1)) * (s - Scalar(1));
      }
      if (p > 0) q = -q;
      p = abs(p);
      const Scalar min1 = Scalar(3) * xm * q - abs(tol1 * q);
      const Scalar min2 = abs(e * q);
      if (Scalar(2) * p < (min1 < min2 ? min1 : min2)) {
        e = d;
        d = p / q;
      } else {
        d = xm;
        e = d;
      }
    } else {
      d = xm;
      e = d;
    }
    a = b;
    fa = fb;
    b += abs(d) > tol1 ? d : (xm > 0 ? tol1 : -tol1);
    const LambdaPoint<Scalar> point = evaluate(exp(b));
    ++*evaluations;
    fb = point.slope;
    value_b = point.value;
  }
  if (!std::isfinite(value_b)) {
    value_b = evaluate(exp(b)).value;
    ++*evaluations;
  }
  *s_out = b;
  *value_out = value_b;
}

/// The candidates of MinimizeOverLambda in s = log t: the smallest L found, where, and how;
/// Refine runs Brent's zero finder on a bracket of the slope and considers its answer.
template <typename Scalar, typename Evaluate>
class LambdaCandidates {
 public:
  LambdaCandidates(const Evaluate& evaluate, Scalar lambda_low, const LambdaSearchOptions<Scalar>& options,
                   Scalar first_s, int* evaluations)
      : evaluate_(evaluate), lambda_low_(lambda_low), options_(options), evaluations_(evaluations), best_s_(first_s) {}

  /// L and dL/dλ at s (one evaluation).
  LambdaPoint<Scalar> At(Scalar s) const {
    using std::exp;
    const LambdaPoint<Scalar> point = evaluate_(exp(s));
    ++*evaluations_;
    return point;
  }

  void Consider(Scalar s, Scalar value, LambdaOutcome outcome) {
    if (value < best_value_) {
      best_value_ = value;
      best_s_ = s;
      best_outcome_ = outcome;
    }
  }

  void Refine(Scalar s_a, const LambdaPoint<Scalar>& a, Scalar s_b, const LambdaPoint<Scalar>& b) {
    Scalar s = s_b, value = b.value;
    RefineStationaryPoint(evaluate_, lambda_low_, s_a, a, s_b, b, options_, evaluations_, &s, &value);
    Consider(s, value, LambdaOutcome::kInterior);
  }

  /// L increasing at the scan's first point (s, point) ⇒ the minimiser is closer to λ_low: steps
  /// down by the extension factor until the slope turns negative (then refines), the offset falls
  /// below `tiny_offset`, or L stops being finite.
  void ExtendDown(Scalar s, LambdaPoint<Scalar> point, Scalar tiny_offset) {
    using std::exp;
    using std::log;
    for (int e = 0; e < options_.max_extensions; ++e) {
      const Scalar s_new = s - log(options_.extension_factor);
      if (exp(s_new) < tiny_offset) break;
      const LambdaPoint<Scalar> lower = At(s_new);
      if (!std::isfinite(lower.value)) break;  // too close to λ_low for the arithmetic
      if (lower.slope < Scalar(0)) {
        Refine(s_new, lower, s, point);
        return;
      }
      s = s_new;
      point = lower;
    }
    Consider(s, point.value, LambdaOutcome::kAtLowerBound);
  }

  /// L decreasing at the scan's last point (s, point) and below `limit_value` ⇒ a minimiser
  /// further out: steps up until the slope turns (then refines), L reaches the limit or stops
  /// being finite. Returns the largest s evaluated.
  Scalar ExtendUp(Scalar s, LambdaPoint<Scalar> point, Scalar limit_value) {
    using std::log;
    Scalar largest_s = s;
    for (int e = 0; e < options_.max_extensions; ++e) {
      const Scalar s_new = s + log(options_.extension_factor);
      const LambdaPoint<Scalar> upper = At(s_new);
      largest_s = s_new;
      if (!std::isfinite(upper.value)) break;
      if (upper.slope >= Scalar(0)) {
        Refine(s, point, s_new, upper);
        break;
      }
      Consider(s_new, upper.value, LambdaOutcome::kInterior);
      if (upper.value >= limit_value) break;
      s = s_new;
      point = upper;
    }
    return largest_s;
  }

  Scalar best_value() const { return best_value_; }
  Scalar best_s() const { return best_s_; }
  LambdaOutcome best_outcome() const { return best_outcome_; }

 private:
  const Evaluate& evaluate_;
  Scalar lambda_low_;
  const LambdaSearchOptions<Scalar>& options_;
  int* evaluations_;
  Scalar best_value_ = std::numeric_limits<Scalar>::infinity();
  Scalar best_s_;
  LambdaOutcome best_outcome_ = LambdaOutcome::kInterior;
};

}  // namespace internal

/// Minimises L(λ) over λ ∈ (λ_low, ∞), (37), given `evaluate(t)` → {L, dL/dλ} at λ = λ_low + t.
///
/// Safeguarded and bounded: L is sampled at `scan_points` offsets t log-spaced from
/// lowest_offset_ratio·λ_scale to `offset_high` (s = log t is the search variable, so both the
/// singular end λ → λ_low⁺ and the tail λ → ∞ are resolved); every sign change − → + of dL/dλ is
/// refined by Brent's zero finder on dL/dλ in s (to `relative_tolerance` in λ: a root of the exact
/// slope is located to machine precision, which comparing values of the flat L could not do);
/// if dL/dλ > 0 at the lowest offset the scan is extended downwards, if dL/dλ < 0 at the highest
/// and L is still below `limit_value` upwards. The answer is the smallest of the refined values and
/// `limit_value` = lim_{λ→∞} L(λ); when the limit wins the outcome is kAtInfinity (it is not stopped
/// at an arbitrary upper bound). `offset_high` is the caller's estimate of where the asymptotic
/// regime λ f² ≫ ‖system‖ begins, times `upper_margin`.
/// `offset_cap` (optional, +∞ by default): the caller knows dL/dλ ≥ 0 at λ_low + offset_cap (so, L
/// being unimodal, at every larger λ). The scan then stops at its first point at or above the cap:
/// the points it leaves out would give no sign change, no extension upwards and no smaller L, so
/// the answer is the whole scan's, bit for bit, with fewer evaluations.
template <typename Scalar, typename Evaluate>
LambdaSearchResult<Scalar> MinimizeOverLambda(const Evaluate& evaluate, Scalar lambda_low, Scalar offset_high,
                                              Scalar limit_value, const LambdaSearchOptions<Scalar>& options,
                                              Scalar offset_cap = std::numeric_limits<Scalar>::infinity()) {
  using std::exp;
  using std::log;
  constexpr int kMax = LambdaSearchOptions<Scalar>::kMaxScanPoints;
  const Scalar lambda_scale = lambda_low > Scalar(0) ? lambda_low : Scalar(1);
  const Scalar tiny_offset = lambda_scale * Scalar(1e-30);
  LambdaSearchResult<Scalar> result;
  std::array<Scalar, kMax> s_scan{};
  std::array<LambdaPoint<Scalar>, kMax> scan{};
  int n = options.scan_points;
  const Scalar s_low = log(options.lowest_offset_ratio * lambda_scale);
  Scalar s_high = log(offset_high);
  if (!(s_high > s_low + Scalar(1))) s_high = s_low + Scalar(1);
  for (int i = 0; i < n; ++i) s_scan[i] = s_low + (s_high - s_low) * Scalar(i) / Scalar(n - 1);
  for (int i = 0; i + 1 < n; ++i) {
    if (exp(s_scan[i]) >= offset_cap) {
      n = i + 1;
      break;
    }
  }
  internal::LambdaCandidates<Scalar, Evaluate> candidates(evaluate, lambda_low, options, s_scan[0],
                                                          &result.evaluations);
  for (int i = 0; i < n; ++i) scan[i] = candidates.At(s_scan[i]);
  // Interior sign changes of the slope.
  int brackets = 0;
  for (int i = 0; i + 1 < n && brackets < options.max_brackets; ++i) {
    if (scan[i].slope < Scalar(0) && scan[i + 1].slope >= Scalar(0)) {
      candidates.Refine(s_scan[i], scan[i], s_scan[i + 1], scan[i + 1]);
      ++brackets;
    }
  }
  for (int i = 0; i < n; ++i) candidates.Consider(s_scan[i], scan[i].value, LambdaOutcome::kInterior);
  if (scan[0].slope >= Scalar(0)) candidates.ExtendDown(s_scan[0], scan[0], tiny_offset);
  Scalar largest_s = s_scan[n - 1];
  if (scan[n - 1].slope < Scalar(0) && scan[n - 1].value < limit_value)
    largest_s = candidates.ExtendUp(s_scan[n - 1], scan[n - 1], limit_value);
  // The limit λ → ∞ competes with every finite candidate; ties (within rounding) go to the limit.
  // An infinite limit (input limits that exclude U = 0) never wins.
  const Scalar best_value = candidates.best_value();
  const Scalar tie =
      Scalar(8) * std::numeric_limits<Scalar>::epsilon() * (limit_value > 0 ? limit_value : -limit_value);
  if (std::isfinite(limit_value) && limit_value <= best_value + tie) {
    result.offset = exp(largest_s);
    result.value = limit_value;
    result.outcome = LambdaOutcome::kAtInfinity;
  } else {
    result.offset = exp(candidates.best_s());
    result.value = best_value;
    result.outcome = candidates.best_outcome();
  }
  return result;
}

}  // namespace almmpc
