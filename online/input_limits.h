// almmpc — actuator limits as linear constraints on the stacked input U of (18): steering angle,
// steering rate and speed bounds on the absolute inputs, written once for every solver.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "online/prediction.h"

namespace almmpc {

/// Limits on the absolute inputs v_e = v_d + u_v and δ_e = δ_d + u_δ (the scenario's `limits`
/// block). An absent limit is +∞ (or −∞ for speed_min_mps); the default limits nothing.
template <typename Scalar>
struct InputLimits {
  Scalar steer_max_rad{std::numeric_limits<Scalar>::infinity()};         ///< |δ_e| ≤ δ_max.
  Scalar steer_rate_max_radps{std::numeric_limits<Scalar>::infinity()};  ///< |δ_e(k) − δ_e(k−1)| ≤ r T.
  Scalar speed_min_mps{-std::numeric_limits<Scalar>::infinity()};        ///< v_e ≥ v_min.
  Scalar speed_max_mps{std::numeric_limits<Scalar>::infinity()};         ///< v_e ≤ v_max.

  bool HasSteer() const { return std::isfinite(steer_max_rad); }
  bool HasSteerRate() const { return std::isfinite(steer_rate_max_radps); }
  bool HasSpeed() const { return std::isfinite(speed_min_mps) || std::isfinite(speed_max_mps); }
  bool Any() const { return HasSteer() || HasSteerRate() || HasSpeed(); }
  /// δ_max > 0 (or absent), r > 0 (or absent), v_min < v_max; NaN is never valid.
  bool IsValid() const {
    using std::isnan;
    return !isnan(steer_max_rad) && steer_max_rad > Scalar(0) && !isnan(steer_rate_max_radps) &&
           steer_rate_max_radps > Scalar(0) && !isnan(speed_min_mps) && !isnan(speed_max_mps) &&
           speed_min_mps < speed_max_mps && speed_min_mps < std::numeric_limits<Scalar>::infinity() &&
           speed_max_mps > -std::numeric_limits<Scalar>::infinity();
  }
};

/// Which limits a step's input sequence touches (bit flags of StepResult::limits_active).
enum LimitFlag : std::uint8_t {
  kLimitNone = 0,
  kLimitSteer = 1,      ///< |δ_e| = δ_max somewhere in U.
  kLimitSteerRate = 2,  ///< a steering-rate bound is active (the first one uses the previous steering).
  kLimitSpeed = 4,      ///< v_e = v_min or v_max somewhere in U.
};

/// One row c_iᵀU ≥ b_i of the limits: at most two non-zero entries, stored as (index, coefficient)
/// pairs (coefficient[1] = 0 for a bound on one component).
template <typename Scalar>
struct InputRow {
  int index[2]{0, 0};
  Scalar coefficient[2]{0, 0};
  Scalar bound{0};
  LimitFlag flag{kLimitNone};
};

/// The operations on a set of rows, whatever holds them: `Storage` is indexable with size() (a
/// std::array for a fixed horizon, storage allocated once for a horizon chosen at run time).
template <typename Scalar, typename Storage>
struct InputRowSet {
  using Row = InputRow<Scalar>;
  Storage rows{};
  int count{0};

  bool Empty() const { return count == 0; }
  /// c_iᵀU.
  template <typename Vector>
  Scalar Apply(int i, const Vector& u) const {
    const Row& r = rows[i];
    return r.coefficient[0] * u(r.index[0]) + r.coefficient[1] * u(r.index[1]);
  }
  /// c_i added, times `scale`, to the vector v.
  template <typename Vector>
  void AddRow(int i, Scalar scale, Vector& v) const {
    const Row& r = rows[i];
    v(r.index[0]) += scale * r.coefficient[0];
    v(r.index[1]) += scale * r.coefficient[1];
  }
  /// The largest violation max_i (b_i − c_iᵀU)⁺.
  template <typename Vector>
  Scalar MaxViolation(const Vector& u) const {
    Scalar worst = 0;
    for (int i = 0; i < count; ++i) worst = std::max(worst, rows[i].bound - Apply(i, u));
    return worst;
  }
  /// The flags of the rows met with equality, c_iᵀU ≤ b_i + 1e3 ε (1 + |b_i| + ‖U‖∞): the active
  /// set of a constrained solution holds its rows to rounding.
  template <typename Vector>
  std::uint8_t ActiveFlags(const Vector& u) const {
    const Scalar scale = Scalar(1e3) * std::numeric_limits<Scalar>::epsilon();
    const Scalar u_max = u.template lpNorm<Eigen::Infinity>();
    std::uint8_t flags = kLimitNone;
    for (int i = 0; i < count; ++i)
      if (Apply(i, u) <= rows[i].bound + scale * (Scalar(1) + std::abs(rows[i].bound) + u_max)) flags |= rows[i].flag;
    return flags;
  }
  /// True if U = 0 meets every row (then L(λ) → γ̄‖Φx‖²_{Q_w} as λ → ∞, U → 0).
  bool AdmitsZero() const {
    for (int i = 0; i < count; ++i)
      if (rows[i].bound > Scalar(0)) return false;
    return true;
  }
  /// True if U = 0 is strictly inside every row (every bound < 0): then the sign of L' as
  /// λ → ∞ is that of its leading coefficient.
  bool StrictlyAdmitsZero() const {
    for (int i = 0; i < count; ++i)
      if (!(rows[i].bound < Scalar(0))) return false;
    return true;
  }

  /// The rows on U′ = D⁻¹U for U = D U′ (ControllerConfig::input_units, D = diag(units) on every
  /// stage): each coefficient on an input component times that component's unit, so c_iᵀU = c′_iᵀU′.
  /// Units of 1 leave every row bit-identical.
  template <typename Units>
  void ScaleInputs(const Units& units) {
    for (int i = 0; i < count; ++i)
      for (int j = 0; j < 2; ++j) rows[i].coefficient[j] *= units(rows[i].index[j] % kInputDim);
  }

  void Add(int index, Scalar coefficient, Scalar bound, LimitFlag flag) {
    Add2(index, coefficient, index, 0, bound, flag);
  }
  void Add2(int i0, Scalar c0, int i1, Scalar c1, Scalar bound, LimitFlag flag) {
    if (count >= static_cast<int>(rows.size()) || !std::isfinite(bound)) return;
    Row& r = rows[count++];
    r.index[0] = i0;
    r.index[1] = i1;
    r.coefficient[0] = c0;
    r.coefficient[1] = c1;
    r.bound = bound;
    r.flag = flag;
  }
};

/// The limits at one step as rows c_iᵀU ≥ b_i on the stacked input U (2P) of (18). With the
/// operating point's v_d, δ_d held over the horizon (as the prediction (18) holds it; a prediction
/// along the path takes each stage's own, MakeInputConstraints of per-stage inputs) and δ_{−1} the
/// previously applied steering, for i = 0 … P−1:
///   speed:  U_{2i} ≥ v_min − v_d,  −U_{2i} ≥ v_d − v_max;
///   steer:  U_{2i+1} ≥ −δ_max − δ_d,  −U_{2i+1} ≥ δ_d − δ_max;
///   rate:   i = 0: U_1 ≥ δ_{−1} − rT − δ_d,  −U_1 ≥ δ_d − δ_{−1} − rT;
///           i ≥ 1: U_{2i+1} − U_{2i−1} ≥ −rT,  U_{2i−1} − U_{2i+1} ≥ −rT.
/// Rows of absent limits are left out; the first rate row is left out when δ_{−1} is not finite
/// (no previous steering, e.g. the first step). Each row has at most two non-zero entries.
template <int P, typename Scalar>
struct InputConstraints : InputRowSet<Scalar, std::array<InputRow<Scalar>, 6 * P>> {
  static constexpr int kNu = kInputDim * P;
  static constexpr int kMaxRows = 6 * P;

  /// The same rows for U/s (s > 0): bounds divided by s. The exact, structured and nominal
  /// solvers work on x/‖x‖; with limits the problem is no longer homogeneous, so its rows scale too.
  InputConstraints Scaled(Scalar inverse_scale) const {
    InputConstraints out = *this;
    for (int i = 0; i < out.count; ++i) out.rows[i].bound *= inverse_scale;
    return out;
  }
};

/// The absolute steering interval [lo, hi] = δ_{−1} ± δ̇_max T that the rate limit allows for the
/// first input. False, and no interval, when there is no rate limit, the previous steering is
/// unknown (not finite), or the interval does not meet the steering limit's [−δ_max, δ_max] (a
/// previous steering outside the limits): then the steering limit alone bounds the first input.
/// The one rule of MakeInputConstraints' first-stage rows and of FirstInputBox.
template <typename Scalar>
bool FirstRateInterval(const InputLimits<Scalar>& limits, Scalar sample_time_s, Scalar previous_steer_rad, Scalar* lo,
                       Scalar* hi) {
  if (!limits.HasSteerRate() || !std::isfinite(previous_steer_rad)) return false;
  const Scalar rate_step = limits.steer_rate_max_radps * sample_time_s;
  *lo = previous_steer_rad - rate_step;
  *hi = previous_steer_rad + rate_step;
  return !limits.HasSteer() || (*lo <= limits.steer_max_rad && *hi >= -limits.steer_max_rad);
}

/// The constraints of `limits` with each stage's own reference input (v_d,i, δ_d,i), i = 0…P−1 (a
/// prediction along the path, or the held operating point repeated), sample time T and previously
/// applied steering δ_{−1} (NaN: unknown), added to `c` (any InputRowSet with room for 6P rows).
/// The speed and steering rows of stage i are taken about stage i's input; the rate rows between
/// stages i−1 and i carry the reference's own change:
///   U_{2i+1} − U_{2i−1} ≥ −rΔ_i − (δ_d,i − δ_d,i−1),  U_{2i−1} − U_{2i+1} ≥ −rΔ_i + (δ_d,i − δ_d,i−1),
/// Δ_i the time between the two stages' midpoints: T when every stage lasts T; with
/// `prediction_step` m (stage 0 lasts T, the later ones mT) Δ_1 = (1 + m)T/2 and Δ_i = mT after.
/// With every stage equal the change is exactly 0: the rows of the held operating point.
/// Never throws; non-finite data gives no rows for it.
template <typename Scalar, typename RowSet, typename Speeds, typename Steers>
void AddInputConstraints(const InputLimits<Scalar>& limits, int stages, const Speeds& speed_mps,
                         const Steers& steer_rad, Scalar sample_time_s, Scalar previous_steer_rad, RowSet* out,
                         int prediction_step = 1) {
  RowSet& c = *out;
  const Scalar rate_step = limits.steer_rate_max_radps * sample_time_s;
  // With m = 1 both are rate_step exactly (×2/2 and ×1 are exact).
  const Scalar m = static_cast<Scalar>(prediction_step);
  const Scalar first_change = rate_step * (Scalar(1) + m) / Scalar(2), later_change = rate_step * m;
  for (int i = 0; i < stages; ++i) {
    const int v = kInputDim * i, d = kInputDim * i + 1;
    if (std::isfinite(limits.speed_min_mps)) c.Add(v, Scalar(1), limits.speed_min_mps - speed_mps[i], kLimitSpeed);
    if (std::isfinite(limits.speed_max_mps)) c.Add(v, Scalar(-1), speed_mps[i] - limits.speed_max_mps, kLimitSpeed);
    if (limits.HasSteer()) {
      c.Add(d, Scalar(1), -limits.steer_max_rad - steer_rad[i], kLimitSteer);
      c.Add(d, Scalar(-1), steer_rad[i] - limits.steer_max_rad, kLimitSteer);
    }
    if (!limits.HasSteerRate()) continue;
    if (i == 0) {
      // Left out when it cannot meet the steering interval (FirstRateInterval): the steering
      // limit wins, as in FirstInputBox, and the set stays non-empty.
      Scalar rate_lo = 0, rate_hi = 0;
      if (FirstRateInterval(limits, sample_time_s, previous_steer_rad, &rate_lo, &rate_hi)) {
        c.Add(d, Scalar(1), rate_lo - steer_rad[0], kLimitSteerRate);
        c.Add(d, Scalar(-1), steer_rad[0] - previous_steer_rad - rate_step, kLimitSteerRate);
      }
    } else {
      const Scalar change = steer_rad[i] - steer_rad[i - 1];
      const Scalar allowed = i == 1 ? first_change : later_change;
      c.Add2(d, Scalar(1), d - kInputDim, Scalar(-1), -allowed - change, kLimitSteerRate);
      c.Add2(d, Scalar(-1), d - kInputDim, Scalar(1), -allowed + change, kLimitSteerRate);
    }
  }
}

/// AddInputConstraints for a fixed horizon P, into a new set of rows.
template <int P, typename Scalar>
InputConstraints<P, Scalar> MakeInputConstraints(const InputLimits<Scalar>& limits,
                                                 const std::array<Scalar, P>& speed_mps,
                                                 const std::array<Scalar, P>& steer_rad, Scalar sample_time_s,
                                                 Scalar previous_steer_rad, int prediction_step = 1) {
  InputConstraints<P, Scalar> c;
  AddInputConstraints(limits, P, speed_mps, steer_rad, sample_time_s, previous_steer_rad, &c, prediction_step);
  return c;
}

/// The constraints of `limits` at the operating point (v_d, δ_d) held over the horizon (as the
/// prediction (18) holds it), sample time T and previously applied steering δ_{−1} (NaN: unknown).
/// Never throws; non-finite data gives no rows for it.
template <int P, typename Scalar>
InputConstraints<P, Scalar> MakeInputConstraints(const InputLimits<Scalar>& limits, Scalar speed_mps, Scalar steer_rad,
                                                 Scalar sample_time_s, Scalar previous_steer_rad) {
  std::array<Scalar, P> speeds{}, steers{};
  speeds.fill(speed_mps);
  steers.fill(steer_rad);
  return MakeInputConstraints<P, Scalar>(limits, speeds, steers, sample_time_s, previous_steer_rad);
}

/// The box [lo, hi] of the first input u = U_{0:2} alone under `limits` (the rows of
/// MakeInputConstraints on u_0). Every limit on u_0 is a bound on one component, so this box is
/// exactly the feasible set of the first input; when the steering and rate intervals do not
/// intersect (a previous steering outside the limits), the steering interval wins (FirstRateInterval).
template <typename Scalar>
void FirstInputBox(const InputLimits<Scalar>& limits, Scalar speed_mps, Scalar steer_rad, Scalar sample_time_s,
                   Scalar previous_steer_rad, InputVector<Scalar>* lo, InputVector<Scalar>* hi) {
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  (*lo)(0) = std::isfinite(limits.speed_min_mps) ? limits.speed_min_mps - speed_mps : -inf;
  (*hi)(0) = std::isfinite(limits.speed_max_mps) ? limits.speed_max_mps - speed_mps : inf;
  Scalar steer_lo = limits.HasSteer() ? -limits.steer_max_rad - steer_rad : -inf;
  Scalar steer_hi = limits.HasSteer() ? limits.steer_max_rad - steer_rad : inf;
  Scalar rate_lo = 0, rate_hi = 0;
  if (FirstRateInterval(limits, sample_time_s, previous_steer_rad, &rate_lo, &rate_hi)) {
    steer_lo = std::max(steer_lo, rate_lo - steer_rad);
    steer_hi = std::min(steer_hi, rate_hi - steer_rad);
  }
  (*lo)(1) = steer_lo;
  (*hi)(1) = steer_hi;
}

}  // namespace almmpc
