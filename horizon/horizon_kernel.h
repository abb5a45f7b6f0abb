// almmpc — what the two O(p) kernels of (36) share, the sparse KKT path (sparse_kkt.h) and the
// Riccati path (riccati.h): the bound model and limits, U and the eigen-coordinates β of its
// states, the costs, L'' with Fᵀ by the adjoint recursion, and the frame of a solve. Each kernel
// supplies Prepare(x), Factor, Solve() and SolveInputs(v, steps) (v ← M⁻¹v).
#pragma once

#include <stdexcept>
#include <string>

#include "horizon/horizon_dense.h"

namespace almmpc {

/// The shared half of a kernel of RunAlmLoop and RunSecantLoop that never forms F (CRTP: Derived
/// is the kernel). double only, as the limits.
template <typename Derived>
class SimulatedHorizonKernel {
 public:
  using Vector = Eigen::VectorXd;

  int horizon() const { return horizon_; }
  /// Solves (27) with Algorithm 1 for the model (whose horizon must be this solver's) and x; with
  /// `limits` (null or empty: none; its horizon must be this solver's) every iteration's (36) is
  /// the QP over its rows, M⁻¹v by the kernel's own solve.
  HorizonSolve<double> Solve(const HorizonModel<double>& model, const StateVector<double>& x,
                             const AlmOptions<double>& options, HorizonLimits* limits = nullptr) {
    if (!Bind(model, limits)) return {};
    return internal::SolveHorizonAlm(self(), model, x, options, limits_,
                                     [&] { return model.horizon == horizon_ && self().Prepare(x); });
  }
  /// The exact multiplier of the same problem (RunSecantLoop: `newton` on HorizonController);
  /// `warm_ratio` (in/out, may be null) the last λ*'s offset over λ_low.
  HorizonSolve<double> SolveSecant(const HorizonModel<double>& model, const StateVector<double>& x,
                                   const NewtonOptions<double>& options, HorizonLimits* limits = nullptr,
                                   double* warm_ratio = nullptr) {
    if (!Bind(model, limits)) return {};
    return internal::SolveHorizonSecant(
        self(), model, x, options, limits_, [&] { return model.horizon == horizon_ && self().Prepare(x); }, warm_ratio);
  }
  const Vector& U() const { return u_; }
  /// Refinement steps of the last solve (largest over its iterations).
  int RefinementSteps() const { return refinement_steps_; }

  // --- the kernel's shared part ---
  double InputSquaredNorm() const { return u_.squaredNorm(); }
  double InputWeightCost() const { return internal::StageInputCost(model_->Q2, u_, horizon_); }
  double StateCost(double offset, double* worst_case_squared) const {
    double cost = 0;
    StateCosts(h_, beta_, nc_, model_->lambda_low, offset, &cost, worst_case_squared);
    return cost;
  }
  bool Finite() const { return internal::AllFinite(u_); }
  /// RunSecantLoop's λ → ∞ test (HorizonAsymptoticTerms), after Prepare.
  void AsymptoticTerms(double* state_term, double* input_term) {
    HorizonAsymptoticTerms(*model_, x0_, asymptotic_z_, asymptotic_v_, state_term, input_term);
  }
  /// L''(λ) and d‖U‖²/dλ at the point of the last Factor and Solve, as DenseHorizonAlm::Derivatives,
  /// with Fᵀ applied by the adjoint recursion (PredictionOperator) and M⁻¹ by one more solve of the
  /// kernel, refined once (ψ' steers the Newton step only).
  bool Derivatives(double f2, double offset, double* curvature, double* input_norm_rate) {
    const HorizonModel<double>& m = *model_;
    // Σ_j r_j²β_j R_jᵀ = Fᵀ(blockwise V_b (r² ⊙ β)_b): the blocks into asymptotic_z_, Fᵀ into asymptotic_v_.
    double pole_terms = 0;
    for (int b = 0; b <= horizon_; ++b) {
      StateVector<double> weighted;
      for (int i = 0; i < kStateDim; ++i) {
        const int j = kStateDim * b + i;
        weighted(i) = internal::PoleWeight(h_(j), beta_(j), m.lambda_low, offset, &pole_terms);
      }
      asymptotic_z_.segment<kStateDim>(kStateDim * b).noalias() = m.BlockVectors(b) * weighted;
    }
    OperatorOf(m).ApplyTranspose(asymptotic_z_, asymptotic_v_);
    g_ = f2 * u_ - asymptotic_v_;
    z_ = g_;
    self().SolveInputs(z_, 1);
    if (limits_ != nullptr && !limits_->ProjectOnActive(&z_)) return false;
    *curvature = 2.0 * (pole_terms - g_.dot(z_));
    *input_norm_rate = -2.0 * u_.dot(z_);
    return std::isfinite(*curvature) && std::isfinite(*input_norm_rate);
  }
  /// U moved to first order along dU/dλ (of the last Derivatives) by `step` in λ; false (U kept)
  /// when that would leave a row of the limits (U(λ) has a kink there). β is not moved.
  bool StepInputs(double step) { return internal::StepAlongInputRate(step, z_, limits_, &asymptotic_v_, &u_); }

 protected:
  /// Throws std::invalid_argument (naming `kernel`) for a horizon below 1; allocates the shared vectors.
  SimulatedHorizonKernel(int horizon, const char* kernel)
      : horizon_(CheckedHorizon(horizon, kernel)), nu_(kInputDim * horizon), nc_(kStateDim * (horizon + 1)) {
    for (Vector* v : {&u_, &asymptotic_v_, &g_, &z_}) *v = Vector::Zero(nu_);
    for (Vector* v : {&beta_, &h_, &asymptotic_z_}) *v = Vector::Zero(nc_);
  }
  /// Binds the model and the limits of one solve; false when the limits are for another horizon.
  bool Bind(const HorizonModel<double>& model, HorizonLimits* limits) {
    model_ = &model;
    refinement_steps_ = 0;
    limits_ = HorizonLimits::For(limits, horizon_);
    return limits == nullptr || limits->Empty() || limits_ != nullptr;
  }
  /// The part of Prepare both kernels need: x, the eigenvalues h of every block and β_0 = V_0ᵀx.
  void PrepareBlocks(const StateVector<double>& x) {
    x0_ = x;
    for (int b = 0; b <= horizon_; ++b) h_.segment<kStateDim>(kStateDim * b) = model_->BlockValues(b);
    beta_.head<kStateDim>() = model_->BlockVectors(0).transpose() * x;
  }
  /// A block's ω(λ) = V diag(λh/(λ − h)) Vᵀ, with λ = λ_low + offset (the offset kept apart, as
  /// the pole is resolved through it).
  StateMatrix<double> BlockWeight(const StateMatrix<double>& v, const StateVector<double>& h, double offset) const {
    const double lambda = model_->lambda_low + offset;
    StateVector<double> d;
    for (int i = 0; i < kStateDim; ++i) d(i) = lambda * h(i) / ((model_->lambda_low - h(i)) + offset);
    return StateMatrix<double>(v * d.asDiagonal() * v.transpose());
  }
  /// β_k = V_kᵀx_k for k = 1…p, the states of U by simulation from x.
  void SimulateStates() {
    StateVector<double> xk = x0_;
    for (int k = 1; k <= horizon_; ++k) {
      xk = model_->StageA(k - 1) * xk + model_->StageB(k - 1) * u_.segment<kInputDim>(kInputDim * (k - 1));
      beta_.segment<kStateDim>(kStateDim * k).noalias() = model_->BlockVectors(k).transpose() * xk;
    }
  }

  int horizon_, nu_, nc_;
  const HorizonModel<double>* model_{nullptr};
  HorizonLimits* limits_{nullptr};
  Vector u_, beta_, h_;
  Vector asymptotic_z_, asymptotic_v_;  // AsymptoticTerms' and Derivatives' work: 3(p+1) and 2p
  Vector g_, z_;                        // Derivatives' g and z (2p)
  StateVector<double> x0_ = StateVector<double>::Zero();
  int refinement_steps_{0};

 private:
  static int CheckedHorizon(int horizon, const char* kernel) {
    if (horizon < 1)
      throw std::invalid_argument(std::string(kernel) + ": the horizon must be at least 1, got " +
                                  std::to_string(horizon));
    return horizon;
  }
  Derived& self() { return static_cast<Derived&>(*this); }
};

}  // namespace almmpc
