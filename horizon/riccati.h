// almmpc — Algorithm 1 and `newton` on (36) for long horizons by the Riccati recursion: (36) is the
// Hessian of a linear-quadratic problem along the stages, so its factorisation is the backward
// recursion of the stage Schur complements, O(p) per factorisation and per solve with 3×3 and 2×2
// blocks, and F is never formed.
#pragma once

#include <vector>

#include "horizon/horizon_kernel.h"

namespace almmpc {

/// The Riccati path. (36) at λ is M = blockdiag(Q2 + dI) + Fᵀω(λ)F with ω(λ) = blockdiag(0, ω_1,
/// …, ω_p) (ω_k = ω_q1 for k < p, ω_w at p), d = [λ − σc]f². M is the Hessian in U of
///   Σ_k ½u_kᵀ(Q2 + dI)u_k + Σ_{k≥1} ½x_kᵀω_k x_k,   x_{k+1} = A_k x_k + B_k u_k,  x_0 = 0,
/// so M w = v is solved by the LQ recursion with the linear input terms −v: backward, with
/// P_p = ω_p, G_k = Q2 + dI + B_kᵀP_{k+1}B_k, K_k = −G_k⁻¹B_kᵀP_{k+1}A_k and
/// P_k = ω_k + A_kᵀP_{k+1}A_k + (B_kᵀP_{k+1}A_k)ᵀK_k, which is block Gaussian elimination of M from
/// the last input to the first (the G_k are its pivots: M is positive definite iff every G_k is,
/// the test Factor reports as the dense Cholesky does); then the input terms backward and the
/// inputs forward. The right-hand side of (36) is −Fᵀω(λ)Φx by simulation. Each solve is refined
/// against M, applied by simulation (R̃w + Fᵀω(Fw)), while the residual shrinks. Storage is made
/// at construction; Solve allocates nothing. double only, as the limits.
class RiccatiHorizonAlm : public SimulatedHorizonKernel<RiccatiHorizonAlm> {
 public:
  explicit RiccatiHorizonAlm(int horizon);
  using SimulatedHorizonKernel::Solve;  // Solve(model, x, options, limits) and SolveSecant: the shared frame

  // --- the kernel of RunAlmLoop and RunSecantLoop (the rest is SimulatedHorizonKernel's) ---
  bool Factor(double offset, double diagonal);
  bool Solve();  ///< false when the limits' QP fails

 private:
  friend class SimulatedHorizonKernel<RiccatiHorizonAlm>;
  using Gain = Eigen::Matrix<double, kInputDim, kStateDim>;
  bool Prepare(const StateVector<double>& x);
  const StateMatrix<double>& Omega(int k) const { return k < horizon_ ? omega_q1_ : omega_w_; }  // k = 1…p
  // out = Fᵀω(λ) states: Omega(k) on the stacked states 1…p (stage 0 has no weight), then Fᵀ by the
  // adjoint recursion; for the right-hand side −Fᵀω(λ)Φx and the products M w.
  void ApplyWeightedTranspose(const PredictionOperator<double>& op, const Vector& states, Vector& out);
  void SolveOnce(const Vector& v, Vector& w);                    // w = M⁻¹v by the recursion
  void Multiply(const Vector& w, Vector& out);                   // out = M w, by simulation
  void SolveRefined(const Vector& v, Vector& w, int max_steps);  // w = M⁻¹v, refined against M
  void SolveInputs(Vector& v, int max_steps);                    // v ← M⁻¹v

  StateMatrix<double> omega_q1_ = StateMatrix<double>::Zero(), omega_w_ = StateMatrix<double>::Zero();
  InputWeight<double> input_weight_ = InputWeight<double>::Identity();  // Q2 + dI
  std::vector<Gain> gain_;                                              // K_k, p of them
  std::vector<InputWeight<double>> pivot_;                              // the lower Cholesky factor of G_k, p of them
  Vector free_;                                                         // Φx, 3(p+1)
  Vector rhs_, feedforward_, trajectory_, weighted_, product_, residual_, correction_, work_in_, work_out_;
};

}  // namespace almmpc
