// almmpc — the exact multiplier on the runtime-horizon kernels (`newton` on HorizonController): a
// bracketed Newton iteration on the secular function ψ(λ) = 1/‖Y‖ − 1/(f‖U‖), with ψ' from the
// kernel's L'' (one more solve on the held factor), falling back to the secant of ψ between the
// bracket's ends; a kernel without Derivatives gets the secant alone.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <limits>

#include "online/alm_core.h"
#include "online/newton_solver.h"

namespace almmpc {

namespace internal {

/// One point of the search: L, L' = f²‖U‖² − ‖Y‖², ψ (NaN where U = 0 or Y = 0) and ψ' (0 where
/// the kernel has no Derivatives or they failed).
template <typename Scalar>
struct SecantPoint {
  SolverStatus status{SolverStatus::kInvalidProblem};
  Scalar offset{0};
  Scalar value{0};
  Scalar slope{0};
  Scalar psi{std::numeric_limits<Scalar>::quiet_NaN()};
  Scalar psi_rate{0};
  bool usable() const { return status == SolverStatus::kOk; }
};

/// A kernel with L'' and d‖U‖²/dλ at its last point, and U moved along dU/dλ (DenseHorizonAlm,
/// SparseHorizonAlm).
template <typename Kernel, typename Scalar>
concept HasDerivatives = requires(Kernel& k, Scalar s, Scalar* p) {
  { k.Derivatives(s, s, p, p) } -> std::convertible_to<bool>;
  { k.StepInputs(s) } -> std::convertible_to<bool>;
};

template <typename Scalar, typename Kernel>
SecantPoint<Scalar> EvaluateSecant(Kernel& kernel, Scalar lambda_low, Scalar f2, Scalar offset) {
  using std::sqrt;
  SecantPoint<Scalar> p;
  p.offset = offset;
  Scalar constraint = 0, u2 = 0, y2 = 0;
  p.status = EvaluateAlmIterate(kernel, lambda_low, f2, offset, &p.value, &constraint, &u2, &y2);
  if (!p.usable()) return p;
  p.slope = -constraint;
  if (!(u2 > Scalar(0) && y2 > Scalar(0))) return p;
  const Scalar fu = sqrt(f2 * u2), y = sqrt(y2);
  p.psi = Scalar(1) / y - Scalar(1) / fu;
  if constexpr (HasDerivatives<Kernel, Scalar>) {
    Scalar curvature = 0, u2_rate = 0;
    if (kernel.Derivatives(f2, offset, &curvature, &u2_rate))
      p.psi_rate = SecularRate(p.psi, f2, y2, y, fu, curvature, u2_rate);
  }
  return p;
}

}  // namespace internal

/// The minimiser λ* of L(λ) (37) over λ > λ_low, the problem of SolveNewton and SolveExact, on any
/// kernel of RunAlmLoop (the dense and sparse runtime-horizon kernels), with the same options as
/// SolveNewton (NewtonOptions: max_evaluations, relative_tolerance, the lowest and highest offsets):
///  - L is unimodal on λ > λ_low (docs/controller.md, "The exact multiplier"), so the sign of
///    L' = f²‖U‖² − ‖Y‖² at any λ brackets λ*: offsets t = λ − λ_low with L'(lo) < 0 ≤ L'(hi);
///  - ψ has the sign of L' and is nearly linear in λ near the pole (‖Y‖ ~ 1/(λ − λ_low)) and as
///    λ → ∞ (‖Y‖, f‖U‖ ~ 1/λ), so the next offset is Newton's on ψ, with ψ' from the kernel's L''
///    (Kernel::Derivatives, the limits' active set held), as SolveNewton's;
///  - a Newton step that leaves the bracket, has no ψ', or does not halve the step before the last
///    (rtsafe's rule: ψ has kinks where the active set changes) is replaced by the secant (regula
///    falsi) of ψ between the bracket's ends, its kept end's ψ halved when one end is kept twice
///    (the Illinois rule), or the geometric midpoint √(lo·hi) when ψ is unknown at an end or the
///    secant falls outside;
///  - while one end is open, that replacement goes outwards (or towards the pole) by a factor 16,
///    squared at every further step up to 2¹⁶, so that λ → ∞ is reached in a few evaluations;
///  - a Newton step of at most √relative_tolerance of the offset, inside the bracket, ends the
///    search applied to first order (U += step·dU/dλ, as SolveNewton's last step), unless that U
///    would leave a row of the limits: U is then accurate to about step². L is the quadratic
///    model's minimum, L + step·L'/2 (L' = −L''·step there), accurate to about step³;
///  - converged when a Newton or secant step moves the offset λ − λ_low by at most relative_tolerance of
///    it, or the bracket is that narrow (relative to the offset, not to λ: near the pole U changes
///    on the scale of the offset); L' ≥ 0 at the lowest offset is the lower-bound outcome, L' < 0 at the highest the
///    limit λ → ∞, whose value `limit` (γ̄‖Φx‖²_{Q_w} when U = 0 meets the limits, else ∞) also
///    competes with the finite minimiser, as in SolveNewton; with U = 0 strictly inside the limits
///    (`zero_interior`) a negative leading term of λ²L' (Kernel::AsymptoticTerms) gives the limit
///    with no evaluation, as in SolveNewton;
///  - a bracket whose upper end is below precise_offset_ratio · λ_low (the minimiser at the pole, or
///    next to it: the trust-region hard case) stops the search: the kernel loses about
///    log10(λ_low/(λ − λ_low)) digits there, the sign of L' becomes rounding, and L is flat to it;
///  - an unusable point (a singular factor, a failed QP) below λ_low above the pole moves the lower
///    end (the arithmetic fails near the pole: the sparse kernel's QP refinement does there), one
///    above it the upper end, as in SolveNewton;
///  - `warm_ratio` (in/out, may be null): the last λ*'s offset over λ_low, the first point.
/// Unlike SolveNewton there is no scan to hand the step to near the pole (the hard case): the
/// answer there, as everywhere, is the evaluated point with the lowest L (re-evaluated when the
/// kernel holds another). The kernel holds U at the result unless the status is
/// kLambdaAtInfinity (U = 0: the caller zeroes it). `iterations` counts the evaluations; past
/// max_evaluations the best point is returned with kMaxIterations.
template <typename Scalar, typename Kernel>
AlmLoopResult<Scalar> RunSecantLoop(Kernel& kernel, Scalar lambda_low, Scalar f, Scalar limit, bool zero_interior,
                                    const NewtonOptions<Scalar>& options, Scalar* warm_ratio = nullptr) {
  using std::abs;
  using std::sqrt;
  AlmLoopResult<Scalar> result;
  const Scalar f2 = f * f;
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN(), inf = std::numeric_limits<Scalar>::infinity();
  const Scalar scale = lambda_low > Scalar(0) ? lambda_low : Scalar(1);
  const Scalar t_min = options.lowest_offset_ratio * scale, t_max = options.highest_offset_ratio * scale;
  const Scalar t_precise = options.precise_offset_ratio * scale;
  const Scalar tolerance = std::max(options.relative_tolerance, Scalar(64) * std::numeric_limits<Scalar>::epsilon());
  Scalar t = scale;
  if (warm_ratio != nullptr && std::isfinite(*warm_ratio) && *warm_ratio > Scalar(0)) t = *warm_ratio * scale;
  t = std::min(std::max(t, t_min), t_max);
  if (warm_ratio != nullptr) *warm_ratio = nan;
  // The λ → ∞ slope: U = 0 strictly inside the limits and a negative leading coefficient of λ²L'
  // mean L' < 0 everywhere (unimodality): the limit, with no evaluation (as SolveNewton).
  if (zero_interior && std::isfinite(limit)) {
    Scalar state_term = 0, input_term = 0;
    kernel.AsymptoticTerms(&state_term, &input_term);
    const Scalar coefficient = input_term / f2 - state_term;
    const Scalar noise = Scalar(64) * std::numeric_limits<Scalar>::epsilon() * (input_term / f2 + state_term);
    if (coefficient < -noise) {
      result.status = SolverStatus::kLambdaAtInfinity;
      result.lambda = lambda_low + t_max;
      result.cost = limit;
      return result;
    }
  }

  Scalar lo = 0, hi = inf, psi_lo = nan, psi_hi = nan, stride = 16;
  Scalar last_step = inf, step_before_last = inf;  // |Δt| of the last two moves (rtsafe's rule)
  Scalar final_step = 0;                           // the last Newton step, applied to first order
  int kept = 0;                                    // +1: the last two points both moved lo; −1: both moved hi
  internal::SecantPoint<Scalar> point, best;
  best.value = inf;
  bool converged = false, lower_bound = false, at_infinity = false;
  SolverStatus failure = SolverStatus::kNonFinite;  // what an unusable point said, for a search with none usable
  while (result.iterations < options.max_evaluations) {
    point = internal::EvaluateSecant(kernel, lambda_low, f2, t);
    ++result.iterations;
    if (!point.usable()) failure = point.status;
    // An unusable point (a singular factor, a failed QP or an overflow): below λ_low above the pole
    // it is taken as too close to the pole, where (36) is ill-conditioned and the QP's refinement
    // may not converge (λ* is further out, or the answer is the lowest usable point); above it as
    // too far (an overflow), as SolveNewton takes it.
    const bool too_close = !point.usable() && t < scale;
    if (!too_close && (!point.usable() || point.slope >= Scalar(0))) {
      hi = t;
      psi_hi = point.usable() ? point.psi : nan;
      if (kept == -1 && std::isfinite(psi_lo)) psi_lo *= Scalar(0.5);
      kept = -1;
    } else {
      lo = t;
      psi_lo = point.usable() ? point.psi : nan;
      if (kept == 1 && std::isfinite(psi_hi)) psi_hi *= Scalar(0.5);
      kept = 1;
    }
    if (point.usable() && point.value <= best.value) best = point;
    if (point.usable() && point.slope == Scalar(0)) {
      converged = true;
      break;
    }
    // The minimiser is below the kernel's precise range (L' ≥ 0 at hi ≤ precise_offset_ratio ·
    // λ_low): there the sign of L' is rounding (the trust-region hard case), and L is flat to it.
    if (hi <= t_precise) {
      converged = true;
      break;
    }
    Scalar next = nan;
    bool newton = false;
    if (point.usable() && point.psi_rate > Scalar(0) && std::isfinite(point.psi)) {
      const Scalar step = -point.psi / point.psi_rate;
      next = t + step;
      const bool lowest =  // an earlier point lower by rounding only (L is flat to second order here)
          point.value <= best.value + Scalar(64) * std::numeric_limits<Scalar>::epsilon() * abs(best.value);
      if (abs(step) <= tolerance * t && next >= lo && next <= hi) {
        // λ* is within the tolerance of this point: it is the answer, with no re-evaluation.
        if (lowest) best = point;
        converged = true;
        break;
      }
      if constexpr (internal::HasDerivatives<Kernel, Scalar>) {
        // A step within √tolerance is applied to first order (U += step·dU/dλ, L += step·L'/2), as
        // SolveNewton applies its last: U is then accurate to about step², the tolerance.
        if (abs(step) <= sqrt(tolerance) * t && next > lo && next < hi && next >= t_min && lowest &&
            kernel.StepInputs(step)) {
          best = point;
          final_step = step;
          converged = true;
          break;
        }
      }
      newton = next > lo && next < hi && next >= t_min && next <= t_max && abs(step) <= Scalar(0.5) * step_before_last;
    }
    if (!newton && lo > Scalar(0) && std::isfinite(hi)) {
      if (hi - lo <= tolerance * hi) {
        converged = true;
        break;
      }
      next = sqrt(lo * hi);
      if (std::isfinite(psi_lo) && std::isfinite(psi_hi) && psi_hi > psi_lo) {
        const Scalar secant = lo + (hi - lo) * (-psi_lo) / (psi_hi - psi_lo);
        if (secant > lo && secant < hi) next = secant;
      }
      if (point.usable() && abs(next - t) <= tolerance * t) {
        converged = true;
        break;
      }
    } else if (!newton) {
      next = std::isfinite(hi) ? hi / stride : lo * stride;
      stride = std::min(stride * stride, Scalar(65536));
    }
    if (next < t_min) {  // L' ≥ 0 (or unusable) down to the smallest offset worth probing
      if (t <= t_min) {
        lower_bound = point.usable();
        break;
      }
      next = t_min;
    }
    if (next > t_max) {  // L' < 0 at the largest offset: the infimum is the limit λ → ∞
      if (t >= t_max) {
        at_infinity = std::isfinite(limit);
        break;
      }
      next = t_max;
    }
    step_before_last = last_step;
    last_step = abs(next - t);
    t = next;
  }
  // The limit competes with the finite minimiser (ties within rounding go to the limit).
  const Scalar tie = Scalar(8) * std::numeric_limits<Scalar>::epsilon() * abs(limit);
  if (at_infinity ||
      (std::isfinite(limit) && best.usable() && limit <= best.value + Scalar(0.5) * final_step * best.slope + tie)) {
    result.status = SolverStatus::kLambdaAtInfinity;
    result.lambda = lambda_low + std::max(t, best.offset);
    result.cost = limit;
    return result;
  }
  if (!best.usable()) {
    result.status = failure;
    result.lambda = lambda_low + t;
    return result;
  }
  if (!point.usable() || point.offset != best.offset) {  // the kernel holds another point: U at the best
    point = internal::EvaluateSecant(kernel, lambda_low, f2, best.offset);
    ++result.iterations;
    if (!point.usable()) {
      result.status = SolverStatus::kNonFinite;
      return result;
    }
  }
  result.status = converged     ? SolverStatus::kOk
                  : lower_bound ? SolverStatus::kLambdaAtLowerBound
                                : SolverStatus::kMaxIterations;
  result.lambda = lambda_low + best.offset + final_step;
  result.cost = best.value + Scalar(0.5) * final_step * best.slope;
  if (warm_ratio != nullptr && result.status == SolverStatus::kOk) *warm_ratio = (best.offset + final_step) / scale;
  return result;
}

}  // namespace almmpc
