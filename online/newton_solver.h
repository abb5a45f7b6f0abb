// almmpc — the exact multiplier of the min-max problem (27)/(30) in a handful of evaluations: a
// safeguarded Newton iteration on the secular equation ‖Y(λ)‖ = f‖U(λ)‖ (dL/dλ = 0), inside a
// bracket kept from the sign of dL/dλ, on the condensed kernel of Algorithm 1. The same answer as
// SolveExact (the scan), at the speed of a few ALM iterations; it cannot be trapped by λ.
#pragma once

#include <cmath>
#include <limits>

#include "online/alm_solver.h"
#include "online/exact_solver.h"

namespace almmpc {

/// Options of SolveNewton.
template <typename Scalar>
struct NewtonOptions {
  /// The most evaluations of L(λ) the Newton phase may take; past it the step falls back to the scan
  /// of SolveExact (counted in `iterations`). The bound of a step is this plus the scan's bound.
  int max_evaluations{40};
  /// Stop when the Newton step moves λ by less than this, relative; the step is then applied to U to
  /// first order, so U is accurate to about the square of it.
  Scalar relative_tolerance{Scalar(1e-7)};
  /// The smallest offset λ − λ_low probed, relative to λ_low: below it L increasing means the
  /// infimum is at λ → λ_low⁺ (kLambdaAtLowerBound).
  Scalar lowest_offset_ratio{Scalar(1e-14)};
  /// The kernel forms r_j = h_j/(λ − h_j) and so loses about log10(λ_low/(λ − λ_low)) digits near the
  /// pole; a minimiser (or the lower-bound outcome) at an offset below this ratio · λ_low is handed to
  /// SolveExact, whose saddle-point form is exact there (the trust-region hard case).
  Scalar precise_offset_ratio{Scalar(1e-6)};
  /// The largest offset probed, relative to λ_low (and to the asymptotic scale): beyond it L still
  /// decreasing means the infimum is the limit λ → ∞.
  Scalar highest_offset_ratio{Scalar(1e30)};

  bool IsValid() const {
    return max_evaluations >= 2 && max_evaluations <= 1000 && std::isfinite(relative_tolerance) &&
           relative_tolerance > Scalar(0) && std::isfinite(lowest_offset_ratio) && lowest_offset_ratio > Scalar(0) &&
           std::isfinite(highest_offset_ratio) && highest_offset_ratio > Scalar(1) &&
           std::isfinite(precise_offset_ratio) && precise_offset_ratio >= lowest_offset_ratio;
  }
};

namespace internal {

/// One point of the Newton search: L, L' = f²‖U‖² − ‖Y‖², the secular function
/// ψ = 1/‖Y‖ − 1/(f‖U‖) (the sign of L') and its derivative.
template <typename Scalar>
struct NewtonPoint {
  bool usable{false};
  Scalar offset{0};
  Scalar value{0};
  Scalar slope{0};
  Scalar psi{0};
  Scalar psi_rate{0};  ///< 0 when ψ' is not available (U = 0, Y = 0, or a singular active set)
};

/// ψ' of the secular function ψ = 1/‖Y‖ − 1/(f‖U‖) at a point with ‖Y‖² = y2, ‖Y‖ = y and
/// f‖U‖ = fu, from L'' (`curvature`) and d‖U‖²/dλ (`u2_rate`): d‖Y‖²/dλ = f² d‖U‖²/dλ − L''.
/// 0 (no ψ') when ψ or ψ' is not finite. EvaluateNewton's and the runtime-horizon EvaluateSecant's.
template <typename Scalar>
Scalar SecularRate(Scalar psi, Scalar f2, Scalar y2, Scalar y, Scalar fu, Scalar curvature, Scalar u2_rate) {
  const Scalar y2_rate = f2 * u2_rate - curvature;
  const Scalar rate = -y2_rate / (Scalar(2) * y2 * y) + f2 * u2_rate / (Scalar(2) * fu * fu * fu);
  return std::isfinite(psi) && std::isfinite(rate) ? rate : Scalar(0);
}

/// Evaluates the kernel at λ = λ_low + offset: U(λ) of (36) without σc (the QP of the limits when
/// given), L(λ) (37), L'(λ), and ψ, ψ' for the Newton step.
template <int P, typename Scalar>
NewtonPoint<Scalar> EvaluateNewton(CondensedAlmKernel<P, Scalar>& kernel, Scalar lambda_low, Scalar f2, Scalar offset,
                                   StackedInput<P, Scalar>* input_rate = nullptr) {
  using std::sqrt;
  NewtonPoint<Scalar> point;
  point.offset = offset;
  const Scalar lambda = lambda_low + offset;
  if (!kernel.Factor(offset, lambda * f2) || !kernel.Solve() || !kernel.Finite()) return point;
  const Scalar u2 = kernel.InputSquaredNorm();
  Scalar y2 = 0;
  point.value = f2 * lambda * u2 + kernel.InputWeightCost() + kernel.StateCost(offset, &y2);
  point.slope = f2 * u2 - y2;
  if (!std::isfinite(point.value) || !std::isfinite(point.slope)) return point;
  point.usable = true;
  Scalar curvature = 0, u2_rate = 0;
  const Scalar fu = sqrt(f2 * u2), y = sqrt(y2);
  if (fu > Scalar(0) && y > Scalar(0) && kernel.Derivatives(f2, offset, &curvature, &u2_rate, input_rate)) {
    point.psi = Scalar(1) / y - Scalar(1) / fu;
    point.psi_rate = SecularRate(point.psi, f2, y2, y, fu, curvature, u2_rate);
  }
  return point;
}

}  // namespace internal

/// What SolveNewton remembers between steps: the last λ*, relative to its λ_low (λ* does not
/// depend on ‖x‖, and moves little between samples). NaN: no warm start.
template <typename Scalar>
struct NewtonWarmStart {
  Scalar offset_ratio{std::numeric_limits<Scalar>::quiet_NaN()};
};

/// Exact solution of (30), the same problem and answer as SolveExact (the outcomes interior, at
/// infinity and at the lower bound included), by a safeguarded Newton iteration:
///  - L(λ) is unimodal on λ > λ_low, not convex (docs/controller.md §9), so the sign of
///    dL/dλ = f²‖U‖² − ‖Y‖² at any λ says on which side λ* lies: a bracket (lo, hi) of offsets
///    t = λ − λ_low with L'(lo) < 0 ≤ L'(hi) is kept from every evaluation (lo = 0, hi = ∞ at first);
///  - the iterate is Newton's on ψ(λ) = 1/‖Y‖ − 1/(f‖U‖), which has the sign of L' and is nearly
///    linear both near the pole (‖Y‖ ~ 1/(λ − λ_low)) and as λ → ∞ (‖Y‖, f‖U‖ ~ 1/λ): the
///    secular-equation form of Moré and Sorensen (1983). ψ' comes from the analytic L''
///    (CondensedAlmKernel::Derivatives), not from differences;
///  - a step that leaves the bracket, has no usable ψ', or does not halve the step before the last,
///    is replaced by the secant of ψ between the bracket's ends or a geometric bisection √(lo·hi),
///    or by a factor 16 outwards while one end is open;
///  - as λ → ∞, λ²L'(λ) → ‖FᵀHΦx‖²/f² − ‖HΦx‖² (H = γ̄Q_w) when U = 0 is interior to the limits:
///    when that is negative, L' < 0 for all large λ, hence for all λ (unimodality), and the answer
///    is the limit, with no evaluation at all; when L' < 0 still at the largest offset the same;
///  - a bracket that closes below precise_offset_ratio · λ_low (a minimiser at the pole, or the
///    lower-bound outcome) is handed to SolveExact;
///  - warm start: the first point is the previous step's λ*.
/// At most options.max_evaluations evaluations; if the bracket has not closed by then, the answer is
/// SolveExact's (its evaluations added). `iterations` is the number of evaluations.
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveNewton(const Prediction<P, Scalar>& prediction, const StateVector<Scalar>& x,
                                    const NewtonOptions<Scalar>& options = {},
                                    const InputConstraints<P, Scalar>* constraints = nullptr,
                                    NewtonWarmStart<Scalar>* warm = nullptr,
                                    const ExactOptions<Scalar>& fallback = {}) {
  using std::abs;
  using std::sqrt;
  SolverResult<P, Scalar> result;
  internal::UnitProblem<P, Scalar> problem;
  if (!internal::BeginLambdaSolve(prediction, x, options.IsValid() && fallback.IsValid(), constraints, &problem,
                                  &result))
    return result;
  const StackedState<P, Scalar> phi_x = prediction.Phi * problem.unit;
  const InputConstraints<P, Scalar>* rows = problem.rows();
  const Scalar lambda_low = prediction.lambda_low;
  const Scalar f2 = prediction.f * prediction.f;
  const Scalar qw_phi_x = prediction.QwNormSquared(phi_x);
  const bool zero_feasible = rows == nullptr || rows->AdmitsZero();
  const Scalar limit = zero_feasible ? prediction.gamma_bar * qw_phi_x : std::numeric_limits<Scalar>::infinity();
  CondensedAlmKernel<P, Scalar> kernel(prediction, phi_x, rows);
  const Scalar scale = lambda_low > Scalar(0) ? lambda_low : Scalar(1);
  const Scalar asymptotic = std::max(
      scale, (internal::InputWeightScale(prediction) + lambda_low * prediction.norm_F * prediction.norm_F) / f2);
  const Scalar t_min = options.lowest_offset_ratio * scale;
  const Scalar t_max = options.highest_offset_ratio * asymptotic;
  const Scalar t_precise = options.precise_offset_ratio * scale;

  auto at_infinity = [&](int evaluations, Scalar offset) {
    SolverResult<P, Scalar> out;
    out.U.setZero();
    out.cost = qw_phi_x;
    out.lambda = lambda_low + offset;
    out.iterations = evaluations;
    out.status = SolverStatus::kLambdaAtInfinity;
    internal::FinishScaled(problem.s, &out);
    if (warm != nullptr) warm->offset_ratio = std::numeric_limits<Scalar>::quiet_NaN();
    return out;
  };

  // The λ → ∞ slope: U = 0 strictly inside the limits (every bound < 0) and a negative leading
  // coefficient mean L' < 0 everywhere.
  const bool zero_interior = rows == nullptr || rows->StrictlyAdmitsZero();
  {
    Scalar state_term = 0, input_term = 0;
    kernel.AsymptoticTerms(&state_term, &input_term);
    const Scalar coefficient = input_term / f2 - state_term;
    const Scalar noise = Scalar(64) * std::numeric_limits<Scalar>::epsilon() * (input_term / f2 + state_term);
    if (zero_interior && coefficient < -noise) return at_infinity(0, t_max);
  }

  // The bracket: L'(lo) < 0 (lo = 0 is the pole) and L'(hi) ≥ 0 (hi = ∞ at first); ψ at each end
  // (NaN when unknown) for the secant step, halved Illinois-style when one end is kept twice.
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  Scalar lo = 0, hi = std::numeric_limits<Scalar>::infinity(), psi_lo = nan, psi_hi = nan;
  int kept = 0;  // +1: the last two points both moved lo; −1: both moved hi
  internal::NewtonPoint<Scalar> point, hi_point;
  StackedInput<P, Scalar> input_rate = StackedInput<P, Scalar>::Zero();
  Scalar t = scale;
  if (warm != nullptr && std::isfinite(warm->offset_ratio) && warm->offset_ratio > Scalar(0))
    t = warm->offset_ratio * scale;
  t = std::min(std::max(t, t_min), t_max);
  // The tolerance on λ, at least what the scalar resolves: ψ is a sum of terms that cancel near its
  // zero, so in float a step below ~64 ε of λ is rounding, and waiting for it only exhausts the
  // evaluations (the double default 1e-7 is near float's ε = 1.2e-7). The double run is unchanged.
  const Scalar tolerance = std::max(options.relative_tolerance, Scalar(64) * std::numeric_limits<Scalar>::epsilon());
  int evaluations = 0;
  bool converged = false, lower_bound = false;
  Scalar final_step = 0;  // the last Newton step, applied to U to first order
  Scalar last_step = std::numeric_limits<Scalar>::infinity(), step_before_last = last_step;
  while (evaluations < options.max_evaluations) {
    point = internal::EvaluateNewton(kernel, lambda_low, f2, t, &input_rate);
    ++evaluations;
    if (!point.usable || point.slope >= Scalar(0)) {  // an unusable point counts as "too close to the pole"
      hi = t;
      psi_hi = point.usable && point.psi_rate != Scalar(0) ? point.psi : nan;
      hi_point = point;
      if (kept == -1 && std::isfinite(psi_lo)) psi_lo *= Scalar(0.5);
      kept = -1;
    } else {
      lo = t;
      psi_lo = point.psi_rate != Scalar(0) ? point.psi : nan;
      if (kept == 1 && std::isfinite(psi_hi)) psi_hi *= Scalar(0.5);
      kept = 1;
    }
    if (point.usable && point.slope == Scalar(0)) {
      converged = true;
      break;
    }
    if (hi <= t_precise) break;  // the minimiser is below the kernel's precise range: SolveExact's
    // Newton on ψ; converged when its step is below the tolerance (the step is then applied to
    // first order: the error of U is of the order of the step squared).
    Scalar next = nan;
    if (point.usable && point.psi_rate > Scalar(0)) {
      const Scalar step = -point.psi / point.psi_rate;
      next = t + step;
      if (abs(step) <= tolerance * (lambda_low + t) && next >= lo && next <= hi) {
        converged = true;
        final_step = step;
        break;
      }
    }
    // rtsafe's rule (Numerical Recipes §9.4): a Newton step that does not halve the step before the
    // last one is replaced too, so that a Newton iteration cycling between the ends (ψ has kinks
    // where the limits' active set changes) cannot stall the bracket.
    const bool inside =
        next > lo && next < hi && next >= t_min && next <= t_max && abs(next - t) <= Scalar(0.5) * step_before_last;
    if (!inside) {
      if (lo > Scalar(0) && std::isfinite(hi)) {
        next = sqrt(lo * hi);
        if (std::isfinite(psi_lo) && std::isfinite(psi_hi) && psi_hi > psi_lo) {
          const Scalar secant = lo + (hi - lo) * (-psi_lo) / (psi_hi - psi_lo);
          const Scalar margin = Scalar(1e-3) * (hi - lo);
          if (secant > lo + margin && secant < hi - margin) next = secant;
        }
      } else if (std::isfinite(hi)) {
        // Towards the pole. When the Newton step from hi crosses the pole itself, ψ's zero (if any)
        // lies very close to it: go straight to the precise range's edge.
        const bool crosses = point.usable && point.psi_rate > Scalar(0) && point.psi >= point.psi_rate * t;
        next = crosses ? std::max(hi * Scalar(1e-6), Scalar(0.5) * t_precise) : hi / Scalar(16);
      } else {
        next = lo * Scalar(16);
      }
    }
    if (lo > Scalar(0) && std::isfinite(hi) && hi - lo <= tolerance * (lambda_low + hi)) {
      converged = hi_point.usable;
      break;  // the kernel's U is re-evaluated at hi below
    }
    if (next < t_min) {  // L' > 0 (or unusable) at the smallest offset worth probing
      if (t <= t_min) {
        lower_bound = true;
        break;
      }
      next = t_min;
    }
    if (next > t_max) {  // L' < 0 at the largest offset: the infimum is the limit
      if (t >= t_max) {
        if (std::isfinite(limit)) return at_infinity(evaluations, t);
        break;
      }
      next = t_max;
    }
    step_before_last = last_step;
    last_step = abs(next - t);
    t = next;
  }
  if (!converged || lower_bound || t + final_step < t_precise) {
    // A minimiser bracketed below the kernel's precise range (dL/dλ ≥ 0 at hi ≤ t_precise; by
    // unimodality λ* ∈ (λ_low, λ_low + hi]) needs the scan's points up to hi only: those above it
    // would all see L increasing. The same points as the whole scan, so the same answer.
    const bool below = std::isfinite(hi) && hi <= t_precise;
    SolverResult<P, Scalar> exact =
        SolveExact(prediction, x, fallback, constraints, below ? hi : std::numeric_limits<Scalar>::infinity());
    exact.iterations += evaluations;
    if (warm != nullptr) warm->offset_ratio = std::numeric_limits<Scalar>::quiet_NaN();
    return exact;
  }
  if (!point.usable || point.offset != t) {  // converged on the bracket: U at its upper end
    t = hi;
    point = internal::EvaluateNewton(kernel, lambda_low, f2, t, &input_rate);
    ++evaluations;
    final_step = 0;
    if (!point.usable) {
      SolverResult<P, Scalar> exact = SolveExact(prediction, x, fallback, constraints);
      exact.iterations += evaluations;
      return exact;
    }
  }
  internal::NewtonPoint<Scalar> best = point;
  best.offset = t + final_step;
  best.value = point.value + final_step * point.slope;
  // The limit competes with the finite minimiser (ties within rounding go to the limit, as SolveExact).
  const Scalar tie = Scalar(8) * std::numeric_limits<Scalar>::epsilon() * abs(limit);
  if (std::isfinite(limit) && limit <= best.value + tie) return at_infinity(evaluations, best.offset);
  result.U = kernel.U() + final_step * input_rate;
  result.lambda = lambda_low + best.offset;
  result.cost = best.value + (Scalar(1) - prediction.gamma_bar) * qw_phi_x;
  result.iterations = evaluations;
  result.status = lower_bound ? SolverStatus::kLambdaAtLowerBound : SolverStatus::kOk;
  if (rows != nullptr) result.limits_active = rows->ActiveFlags(result.U);
  if (warm != nullptr) warm->offset_ratio = best.offset / scale;
  internal::FinishScaled(problem.s, &result);
  return result;
}

}  // namespace almmpc
