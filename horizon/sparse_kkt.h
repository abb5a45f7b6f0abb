// almmpc — Algorithm 1 on the non-condensed (sparse) form of (36) for long horizons: the
// quasi-definite KKT system in (U, x_1…x_p, ν) is factored with SuiteSparse's LDL in an AMD
// ordering. Cost per iteration O(p); F is never formed (‖F‖₂ comes from NormEstimator).
#pragma once

#include <vector>

#include "horizon/horizon_dense.h"

namespace almmpc {

/// The sparse path. With the unknowns z = [u_0…u_{p−1}, x_1…x_p] and multipliers ν_1…ν_p of the
/// dynamics x_k = A x_{k−1} + B u_{k−1} (x_0 = x), iteration h of Algorithm 1 solves
///   [ H   Cᵀ ] [z]   [ 0 ]      H = diag(Q2 + dI, …, ω_1(λ), …, ω_p(λ)),  d = [λ − σc]f²,
///   [ C  −δI ] [ν] = [ c₀ ],    C z = c₀ the dynamics (c₀ = [A x; 0; …]),
/// whose U is the U of (36): eliminating x and ν gives (Q + dI + Fᵀω(λ)F)U = −Fᵀω(λ)Φx. The
/// static regularisation δ (and ε on H) makes the matrix quasi-definite, so LDLᵀ exists in any
/// order; iterative refinement against the unregularised matrix removes its effect. The (36)
/// matrix is positive definite iff the factor has exactly 5p positive and 3p negative pivots
/// (Sylvester's law of inertia), which is the test Factor reports, as the dense Cholesky does.
/// Storage, the AMD ordering and the symbolic factorisation are made at construction; Solve
/// allocates nothing. double only (SuiteSparse's LDL).
class SparseHorizonAlm {
 public:
  using Vector = Eigen::VectorXd;
  explicit SparseHorizonAlm(int horizon);

  int horizon() const { return horizon_; }
  /// Solves (27) with Algorithm 1 for the model (whose horizon must be this solver's) and x; with
  /// `limits` (null or empty: none; its horizon must be this solver's) every iteration's (36) is
  /// the QP over its rows, G⁻¹v by the same factor (the KKT system with right-hand side [v; 0; 0]).
  HorizonSolve<double> Solve(const HorizonModel<double>& model, const StateVector<double>& x,
                             const AlmOptions<double>& options, HorizonLimits* limits = nullptr);
  /// The exact multiplier of the same problem (RunSecantLoop: `newton` on HorizonController);
  /// `warm_ratio` (in/out, may be null) the last λ*'s offset over λ_low.
  HorizonSolve<double> SolveSecant(const HorizonModel<double>& model, const StateVector<double>& x,
                                   const NewtonOptions<double>& options, HorizonLimits* limits = nullptr,
                                   double* warm_ratio = nullptr);
  const Vector& U() const { return u_; }
  /// Entries of the factor L (fill), for the benchmark report.
  int FactorNonzeros() const { return lp_.empty() ? 0 : lp_.back(); }
  /// Refinement steps of the last solve (largest over its iterations).
  int RefinementSteps() const { return refinement_steps_; }

  // --- the kernel of RunAlmLoop and RunSecantLoop ---
  bool Factor(double offset, double diagonal);
  bool Solve();  ///< false when the limits' QP fails
  double InputSquaredNorm() const { return u_.squaredNorm(); }
  double InputWeightCost() const;
  double StateCost(double offset, double* worst_case_squared) const;
  bool Finite() const { return internal::AllFinite(u_); }
  /// RunSecantLoop's λ → ∞ test (HorizonAsymptoticTerms), after Prepare.
  void AsymptoticTerms(double* state_term, double* input_term) {
    HorizonAsymptoticTerms(*model_, x0_, asymptotic_z_, asymptotic_v_, state_term, input_term);
  }
  /// L''(λ) and d‖U‖²/dλ at the point of the last Factor and Solve, as DenseHorizonAlm::Derivatives,
  /// with Fᵀ applied by simulation (PredictionOperator) and M⁻¹ by one more refined KKT solve.
  bool Derivatives(double f2, double offset, double* curvature, double* input_norm_rate);
  /// U moved to first order along dU/dλ (of the last Derivatives) by `step` in λ; false (U kept)
  /// when that would leave a row of the limits (U(λ) has a kink there). The states are not moved.
  bool StepInputs(double step);

 private:
  /// Binds the model and the limits of one solve; false when the limits are for another horizon.
  bool Bind(const HorizonModel<double>& model, HorizonLimits* limits);
  int UIndex(int step) const { return kInputDim * step; }                     // u_step, step 0…p−1
  int XIndex(int step) const { return nu_ + kStateDim * (step - 1); }         // x_step, step 1…p
  int NuIndex(int step) const { return nu_ + nx_ + kStateDim * (step - 1); }  // ν_step, step 1…p
  // out = K₀ in (the unregularised matrix), magnitude = |K₀||in| (the scale of each row's rounding).
  void Multiply(const double* in, double* out, double* magnitude) const;
  // sol = K₀⁻¹ rhs: the factor of K_δ, refined against K₀ for as long as the residual shrinks (at
  // most `max_steps` corrections).
  void SolveRefined(const std::vector<double>& rhs, std::vector<double>& sol, int max_steps);
  void SolveInputs(Vector& v, int max_steps);  // v ← (36)⁻¹v
  // The constructor's three parts: the upper triangle of K's pattern (ap_, ai_, and where R and W
  // enter it), the full symmetric pattern (kp_, ki_, k_source_), and AMD with LDL's symbolic
  // factorisation and every buffer of the step.
  void BuildUpperPattern();
  void BuildFullPattern();
  void AnalyseAndAllocate();
  bool Prepare(const StateVector<double>& x);

  int horizon_, nu_, nx_, n_;
  const HorizonModel<double>* model_{nullptr};
  // Upper triangle of K in CSC, with the positions of the blocks that change.
  std::vector<int> ap_, ai_;
  std::vector<double> ax_, ax0_;         // K_δ (factored) and K₀ (for the residual)
  std::vector<int> kp_, ki_, k_source_;  // K_δ with both triangles (for LDL), entries from ax_
  std::vector<double> kx_;
  std::vector<int> r_pos_;  // 3 upper entries of each Q2 + dI block: (0,0), (0,1), (1,1)
  std::vector<int> w_pos_;  // 6 upper entries of each ω block: (0,0) (0,1) (1,1) (0,2) (1,2) (2,2)
  // LDL.
  std::vector<int> lp_, parent_, lnz_, flag_, li_, pattern_, perm_, perm_inv_;
  std::vector<double> lx_, d_, y_;
  // Right-hand side, solution, refinement work.
  std::vector<double> rhs_, sol_, res_, corr_, work_;
  std::vector<double> magnitude_;        // |K₀||x| of a refinement step (Multiply)
  std::vector<double> qp_rhs_, qp_sol_;  // G⁻¹v for the limits' QP
  HorizonLimits* limits_{nullptr};
  Vector u_, beta_, h_;
  Vector asymptotic_z_, asymptotic_v_;  // AsymptoticTerms' and Derivatives' work: 3(p+1) and 2p
  Vector g_, z_;                        // Derivatives' g and z (2p)
  StateVector<double> x0_ = StateVector<double>::Zero();
  double regularization_{1e-10};
  int refinement_steps_{0};
};

}  // namespace almmpc
