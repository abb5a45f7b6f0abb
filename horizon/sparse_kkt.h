// almmpc — Algorithm 1 on the non-condensed (sparse) form of (36) for long horizons: the
// quasi-definite KKT system in (U, x_1…x_p, ν) is factored with SuiteSparse's LDL in an AMD
// ordering. Cost per iteration O(p); F is never formed (‖F‖₂ comes from NormEstimator).
#pragma once

#include <vector>

#include "horizon/horizon_kernel.h"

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
class SparseHorizonAlm : public SimulatedHorizonKernel<SparseHorizonAlm> {
 public:
  explicit SparseHorizonAlm(int horizon);
  using SimulatedHorizonKernel::Solve;  // Solve(model, x, options, limits) and SolveSecant: the shared frame

  /// Entries of the factor L (fill), for the benchmark report.
  int FactorNonzeros() const { return lp_.empty() ? 0 : lp_.back(); }

  // --- the kernel of RunAlmLoop and RunSecantLoop (the rest is SimulatedHorizonKernel's) ---
  bool Factor(double offset, double diagonal);
  bool Solve();  ///< false when the limits' QP fails

 private:
  friend class SimulatedHorizonKernel<SparseHorizonAlm>;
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

  int nx_, n_;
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
  double regularization_{1e-10};
};

}  // namespace almmpc
