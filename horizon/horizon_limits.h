// almmpc — the actuator limits (online/input_limits.h) for a horizon chosen at run time: the rows
// of every stage and the dual active-set QP of online/active_set_qp.h on storage allocated at
// construction, warm-started from the active set of its last solve.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "online/active_set_qp.h"
#include "online/input_limits.h"

namespace almmpc {

/// What a HorizonLimits solve reports besides U: as QpResult, with storage of run-time size.
struct HorizonQpResult {
  QpStatus status{QpStatus::kUnconstrained};
  int active_count{0};
  std::vector<int> active;          ///< the first active_count entries: row indices
  std::vector<double> multipliers;  ///< their μ ≥ 0
  int iterations{0};                ///< active-set changes (the warm start's drops included)
  int warm_rows{0};                 ///< rows of the warm start kept as the starting active set
};

/// The limits' rows of a horizon p (at most 6p: speed, steering and rate on every stage) and the
/// QP min ½UᵀGU + aᵀU over them, for 1 ≤ p. Construction allocates everything (rows, the dual
/// method's 2p × 2p workspace); BeginStep and Refine never allocate.
///
/// Warm start. Refine first tries the active set of its last solve: the one of the same rows
/// (successive λ of one step's ALM loop) or, after BeginStep, the last step's shifted by one stage
/// (stage i then is stage i−1 now). It solves the equality problem on that set, drops the row of
/// the most negative multiplier until every multiplier is ≥ 0 (a dual-feasible start, which is what
/// the dual method of Goldfarb and Idnani needs), and continues the method from there. Its answer
/// is the exact minimiser whatever the warm start was: only the number of changes depends on it.
/// A set whose rows are dependent (C G⁻¹Cᵀ not positive definite) is dropped: a cold start.
class HorizonLimits {
 public:
  using Rows = InputRowSet<double, std::vector<InputRow<double>>>;
  using Vector = Eigen::VectorXd;
  using Matrix = Eigen::MatrixXd;

  explicit HorizonLimits(int horizon);

  /// The limits a solve on `horizon` stages applies: `limits` when it has rows for that horizon,
  /// else nullptr (none given, empty, or built for another horizon).
  static HorizonLimits* For(HorizonLimits* limits, int horizon) {
    return limits != nullptr && !limits->Empty() && limits->horizon() == horizon ? limits : nullptr;
  }

  int horizon() const { return horizon_; }
  const Rows& rows() const { return rows_; }
  bool Empty() const { return rows_.Empty(); }

  /// A new step: the rows of `limits` about each stage's (v_d,i, δ_d,i) (p entries each),
  /// AddInputConstraints with its `prediction_step`. The last solve's active set, shifted by one
  /// stage, is the next warm start when the new rows have the layout of the old ones (the same count).
  void BeginStep(const InputLimits<double>& limits, const Vector& speeds_mps, const Vector& steers_rad,
                 double sample_time_s, double previous_steer_rad, int prediction_step = 1);

  /// The step's rows on U′ = D⁻¹U (InputRowSet::ScaleInputs): after BeginStep, for a solve in the
  /// input units of ControllerConfig::input_units.
  void ScaleInputs(const InputVector<double>& units) { rows_.ScaleInputs(units); }

  /// On entry *u is the unconstrained minimiser of ½UᵀGU + aᵀU; `solve_g(v)` overwrites v (2p) with
  /// G⁻¹v. On return *u is the minimiser over the rows when the status is QpSolved.
  template <typename SolveG>
  const HorizonQpResult& Refine(SolveG&& solve_g, Vector* u);

  /// After a solved Refine, the direction of U(λ) with its active set A held: on entry *z = G⁻¹g,
  /// on return z − G⁻¹C_Aᵀ(C_A G⁻¹C_Aᵀ)⁻¹C_A z, which satisfies C_A z = 0 (from the columns G⁻¹c of
  /// the last Refine). Unchanged when no row is active; false when C_A G⁻¹C_Aᵀ does not factor.
  bool ProjectOnActive(Vector* z);
  /// Whether `moved` meets every row as well as `from` does, to rounding (64 ε of the terms).
  bool Admits(const Vector& moved, const Vector& from) const {
    const double slack = 64.0 * std::numeric_limits<double>::epsilon() * (1.0 + moved.lpNorm<Eigen::Infinity>());
    return rows_.MaxViolation(moved) <= std::max(0.0, rows_.MaxViolation(from)) + slack;
  }

  /// The LimitFlag bits of the rows U meets with equality.
  std::uint8_t ActiveFlags(const Vector& u) const { return rows_.ActiveFlags(u); }
  const HorizonQpResult& last() const { return result_; }
  /// Active-set changes (the warm start's drops included) of every Refine since BeginStep.
  int step_changes() const { return step_changes_; }

 private:
  // The warm start: result_.active holds candidate rows; keeps the dual-feasible part and moves *u.
  template <typename SolveG>
  void WarmStart(SolveG& solve_g, Vector* u);

  int horizon_, nu_;
  Rows rows_;
  int rows_per_stage_{0};  // when every stage has the same rows (the shift needs it), else 0
  HorizonQpResult result_;
  std::vector<int> warm_;  // the warm start's rows
  int warm_count_{0};
  int step_changes_{0};
  internal::DualWorkspace<Vector, Matrix> work_;
  Vector mu_;
};

template <typename SolveG>
void HorizonLimits::WarmStart(SolveG& solve_g, Vector* u) {
  HorizonQpResult& r = result_;
  int& q = r.active_count;
  q = 0;
  for (int k = 0; k < warm_count_ && q < nu_; ++k) {
    if (warm_[k] < 0 || warm_[k] >= rows_.count) continue;
    r.active[q] = warm_[k];
    work_.w.setZero();
    rows_.AddRow(warm_[k], 1.0, work_.w);
    solve_g(work_.w);
    work_.g_inv_c.col(q) = work_.w;
    ++q;
  }
  // The equality problem on the set: U = U_unc + G⁻¹C_Aᵀμ with (C_A G⁻¹C_Aᵀ)μ = b_A − C_A U_unc.
  while (q > 0) {
    for (int k = 0; k < q; ++k) mu_(k) = rows_.rows[r.active[k]].bound - rows_.Apply(r.active[k], *u);
    if (!internal::FactorActiveSchur(rows_, r.active, q, work_.g_inv_c, &work_.s)) {  // dependent rows: start cold
      q = 0;
      break;
    }
    internal::CholeskySolveInPlace(work_.s, mu_, q);
    int most_negative = -1;
    for (int k = 0; k < q; ++k)
      if (mu_(k) < 0.0 && (most_negative < 0 || mu_(k) < mu_(most_negative))) most_negative = k;
    if (most_negative < 0) break;
    internal::DropActiveRow(most_negative, &r, &work_.g_inv_c);
    ++r.iterations;
  }
  for (int k = 0; k < q; ++k) {
    r.multipliers[k] = mu_(k);
    u->noalias() += mu_(k) * work_.g_inv_c.col(k);
  }
  r.warm_rows = q;
  if (q > 0) r.status = QpStatus::kSolved;
}

template <typename SolveG>
const HorizonQpResult& HorizonLimits::Refine(SolveG&& solve_g, Vector* u) {
  result_.status = QpStatus::kUnconstrained;
  result_.iterations = 0;
  result_.warm_rows = 0;
  result_.active_count = 0;
  if (rows_.count == 0) return result_;
  WarmStart(solve_g, u);
  internal::RunDualActiveSet<double>(rows_, solve_g, nu_, 4 * static_cast<int>(rows_.rows.size()) + 2 * nu_, u, &work_,
                                     &result_);
  step_changes_ += result_.iterations;
  // The next solve of this step starts from this set.
  warm_count_ = QpSolved(result_.status) ? result_.active_count : 0;
  for (int k = 0; k < warm_count_; ++k) warm_[k] = result_.active[k];
  return result_;
}

}  // namespace almmpc
