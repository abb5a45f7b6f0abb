// almmpc — the min-max problem (27) with a horizon chosen at run time: the model data without
// Φ and F, ‖F‖₂ by Lanczos from products with F and Fᵀ (F is never formed), and the dense
// condensed ALM path on preallocated storage (heap-allocated at construction, which is why it lives
// in horizon/ and not in online/). The sparse KKT path is sparse_kkt.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <type_traits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "horizon/horizon_limits.h"
#include "horizon/horizon_secant.h"
#include "online/alm_core.h"
#include "online/cholesky.h"
#include "online/prediction.h"

namespace almmpc {

/// A_k, B_k and the weights of (27) for horizon p, with the eigen-decompositions of γ̄Q1 and γ̄W
/// (the blocks of γ̄Q_w: blocks 0…p−1 are γ̄Q1, block p is γ̄W). f and λ_low as in Prediction.
/// With `stage_A`, `stage_B` (p entries each, owned by the caller; a prediction along the path)
/// stage i is x_{i+1} = A_i x_i + B_i u_i; without them every stage is A, B (the held point (17)).
template <typename Scalar>
struct HorizonModel {
  int horizon{0};
  StateMatrix<Scalar> A = StateMatrix<Scalar>::Identity();
  InputMatrix<Scalar> B = InputMatrix<Scalar>::Zero();
  const StateMatrix<Scalar>* stage_A{nullptr};
  const InputMatrix<Scalar>* stage_B{nullptr};
  InputWeight<Scalar> Q2 = InputWeight<Scalar>::Identity();
  StateMatrix<Scalar> q1_vectors = StateMatrix<Scalar>::Identity();  ///< eigenvectors of Q1 (columns)
  StateVector<Scalar> q1_values = StateVector<Scalar>::Zero();       ///< eigenvalues of γ̄Q1, ≥ 0
  StateMatrix<Scalar> w_vectors = StateMatrix<Scalar>::Identity();
  StateVector<Scalar> w_values = StateVector<Scalar>::Zero();
  Scalar gamma_bar{0};
  Scalar norm_F{0};
  Scalar g{0};
  Scalar f{0};
  Scalar lambda_low{0};
  bool valid{false};

  const StateMatrix<Scalar>& StageA(int i) const { return stage_A != nullptr ? stage_A[i] : A; }
  const InputMatrix<Scalar>& StageB(int i) const { return stage_B != nullptr ? stage_B[i] : B; }
  const StateMatrix<Scalar>& BlockVectors(int block) const { return block < horizon ? q1_vectors : w_vectors; }
  const StateVector<Scalar>& BlockValues(int block) const { return block < horizon ? q1_values : w_values; }
};

/// Products with F of (18) by simulation, for a horizon p: F v is the state sequence
/// [0; z_1; …; z_p] of z_{i+1} = A_i z_i + B_i v_i from z_0 = 0, and (Fᵀz)_j = B_jᵀμ_{j+1} with
/// μ_p = z_p, μ_i = z_i + A_iᵀμ_{i+1}. Stage i's matrices are A[i·stride], B[i·stride]: stride 0
/// holds one pair over the horizon, stride 1 runs along arrays of p. O(p) each; F is never formed.
template <typename Scalar>
struct PredictionOperator {
  const StateMatrix<Scalar>* A;
  const InputMatrix<Scalar>* B;
  int horizon;
  int stride{0};

  template <typename In, typename Out>
  void Apply(const In& v, Out& z) const {  // z (3(p+1)) = F v (2p)
    z.template head<kStateDim>().setZero();
    for (int i = 0; i < horizon; ++i)
      z.template segment<kStateDim>(kStateDim * (i + 1)).noalias() =
          A[i * stride] * z.template segment<kStateDim>(kStateDim * i) +
          B[i * stride] * v.template segment<kInputDim>(kInputDim * i);
  }
  template <typename In, typename Out>
  void ApplyTranspose(const In& z, Out& v) const {  // v (2p) = Fᵀ z (3(p+1))
    StateVector<Scalar> mu = StateVector<Scalar>::Zero();
    for (int i = horizon; i >= 1; --i) {
      // μ_{p+1} = 0: A_p is not a stage (and not read when the arrays have p entries).
      if (i == horizon)
        mu = z.template segment<kStateDim>(kStateDim * i);
      else
        mu = z.template segment<kStateDim>(kStateDim * i) + A[i * stride].transpose() * mu;
      v.template segment<kInputDim>(kInputDim * (i - 1)).noalias() = B[(i - 1) * stride].transpose() * mu;
    }
  }
};

/// The operator of a model: its stages when it has them, else A, B held.
template <typename Scalar>
PredictionOperator<Scalar> OperatorOf(const HorizonModel<Scalar>& m) {
  if (m.stage_A != nullptr && m.stage_B != nullptr) return {m.stage_A, m.stage_B, m.horizon, 1};
  return {&m.A, &m.B, m.horizon, 0};
}

namespace internal {

/// Number of eigenvalues of the symmetric tridiagonal matrix (diagonal a, off-diagonal b) below x
/// (Sturm sequence).
template <typename Scalar, typename Diagonal, typename OffDiagonal>
int EigenvaluesBelow(const Diagonal& a, const OffDiagonal& b, int n, Scalar x) {
  int count = 0;
  Scalar d = 1;
  for (int i = 0; i < n; ++i) {
    const Scalar b2 = i > 0 ? b(i - 1) * b(i - 1) : Scalar(0);
    d = (a(i) - x) - (i > 0 ? b2 / d : Scalar(0));
    if (d == Scalar(0)) d = -std::numeric_limits<Scalar>::epsilon() * (std::abs(x) + Scalar(1));
    if (d < Scalar(0)) ++count;
  }
  return count;
}

}  // namespace internal

/// ‖F‖₂ by Lanczos on FᵀF with full reorthogonalisation, from products with F and Fᵀ only.
/// The largest Ritz value (found by bisection on the tridiagonal matrix) rises monotonically to
/// λ_max(FᵀF); the iteration stops when it moves by less than 4ε relative, when the Krylov space
/// is invariant, or after 2p steps (the Krylov space is then the whole space). Storage for the
/// basis (2p × 2p at most) is allocated at construction; Compute never allocates.
template <typename Scalar>
class NormEstimator {
 public:
  using Vector = Eigen::VectorX<Scalar>;
  explicit NormEstimator(int horizon) : horizon_(horizon), n_(kInputDim * horizon) {
    basis_.resize(n_, n_);  // the Krylov basis, 2p vectors at most
    for (Vector* v : {&alpha_, &beta_, &w_}) v->resize(n_);
    z_.resize(kStateDim * (horizon + 1));
  }

  int horizon() const { return horizon_; }

  /// ‖F‖₂ for A, B held over the horizon; `steps` (optional) receives the number of Lanczos steps.
  Scalar Compute(const StateMatrix<Scalar>& a, const InputMatrix<Scalar>& b, int* steps = nullptr) {
    return Compute(PredictionOperator<Scalar>{&a, &b, horizon_}, steps);
  }
  /// ‖F‖₂ of any operator of this horizon (stage by stage).
  Scalar Compute(const PredictionOperator<Scalar>& op, int* steps = nullptr) {
    // A fixed, deterministic start vector with no special structure (a linear congruential sequence).
    std::uint32_t state = 12345u;
    for (int i = 0; i < n_; ++i) {
      state = state * 1664525u + 1013904223u;
      basis_(i, 0) = Scalar(0.5) + Scalar(state >> 8) / Scalar(1u << 24);
    }
    basis_.col(0) /= basis_.col(0).norm();
    Scalar ritz = 0;
    int k = 0;
    for (; k < n_; ++k) {
      op.Apply(basis_.col(k), z_);
      op.ApplyTranspose(z_, w_);
      alpha_(k) = w_.dot(basis_.col(k));
      for (int pass = 0; pass < 2; ++pass)  // full reorthogonalisation, twice is enough
        for (int m = 0; m <= k; ++m) w_ -= basis_.col(m).dot(w_) * basis_.col(m);
      beta_(k) = w_.norm();
      const Scalar next = LargestRitzValue(k + 1, ritz);
      const bool invariant =
          !(beta_(k) > Scalar(64) * std::numeric_limits<Scalar>::epsilon() * std::max(next, Scalar(1e-300)));
      const bool settled = k > 0 && next - ritz <= Scalar(4) * std::numeric_limits<Scalar>::epsilon() * next;
      ritz = next;
      if (invariant || settled || k + 1 == n_) {
        ++k;
        break;
      }
      basis_.col(k + 1) = w_ / beta_(k);
    }
    if (steps) *steps = k;
    return ritz > Scalar(0) ? std::sqrt(ritz) : Scalar(0);
  }

 private:
  // Largest eigenvalue of the leading m×m tridiagonal block, by bisection from [lower, Gershgorin].
  Scalar LargestRitzValue(int m, Scalar lower) const {
    Scalar upper = 0;
    for (int i = 0; i < m; ++i) {
      const Scalar left = i > 0 ? std::abs(beta_(i - 1)) : Scalar(0);
      const Scalar right = i + 1 < m ? std::abs(beta_(i)) : Scalar(0);
      upper = std::max(upper, alpha_(i) + left + right);
    }
    Scalar lo = std::min(lower, upper);
    Scalar hi = upper;
    for (int it = 0; it < 200 && hi - lo > Scalar(2) * std::numeric_limits<Scalar>::epsilon() * hi; ++it) {
      const Scalar mid = Scalar(0.5) * (lo + hi);
      if (internal::EigenvaluesBelow(alpha_, beta_, m, mid) == m)
        hi = mid;  // every eigenvalue is below mid
      else
        lo = mid;
    }
    return hi;
  }

  int horizon_, n_;
  Eigen::MatrixX<Scalar> basis_;
  Vector alpha_, beta_, w_, z_;
};

namespace internal {

/// ‖F_0‖₂ of F's first block column (the response to u_0 alone, PredictionWeights::first_input_only):
/// the largest eigenvalue of the 2×2 F_0ᵀF_0, F_0 by simulation. Never allocates.
template <typename Scalar>
Scalar FirstColumnNorm(const PredictionOperator<Scalar>& op) {
  InputWeight<Scalar> g0 = InputWeight<Scalar>::Zero();
  InputMatrix<Scalar> z = op.B[0];  // x_1, x_2, … of u_0 = e_0 and e_1, column by column
  for (int i = 1; i <= op.horizon; ++i) {
    g0.noalias() += z.transpose() * z;
    if (i < op.horizon) z = op.A[i * op.stride] * z;
  }
  return NormFromGram2x2(g0);
}

}  // namespace internal

/// Builds the HorizonModel: checks the weights as MakePrediction does, eigen-decomposes γ̄Q1 and
/// γ̄W, and computes ‖F‖₂ with `norm` (whose horizon is the model's). With `stage_A`, `stage_B`
/// (p entries each, kept alive by the caller while the model is used; stage 0 is A, B) the
/// prediction runs along them. Never allocates.
template <typename Scalar>
HorizonModel<Scalar> MakeHorizonModel(const StateMatrix<Scalar>& A, const InputMatrix<Scalar>& B,
                                      const PredictionWeights<Scalar>& weights, NormEstimator<Scalar>& norm,
                                      int horizon, const StateMatrix<Scalar>* stage_A = nullptr,
                                      const InputMatrix<Scalar>* stage_B = nullptr) {
  HorizonModel<Scalar> m;
  m.horizon = horizon;
  if (horizon < 1 || norm.horizon() != horizon || !internal::InputsUsable(A, B, weights)) return m;
  m.A = A;
  m.B = B;
  if (stage_A != nullptr && stage_B != nullptr) {
    for (int i = 0; i < horizon; ++i)
      if (!internal::AllFinite(stage_A[i]) || !internal::AllFinite(stage_B[i])) return m;
    m.stage_A = stage_A;
    m.stage_B = stage_B;
  }
  m.gamma_bar = weights.gamma_bar;
  m.Q2 = Scalar(0.5) * (weights.Q2 + weights.Q2.transpose());
  Eigen::LLT<InputWeight<Scalar>> q2_llt(m.Q2);
  if (q2_llt.info() != Eigen::Success) return m;
  const StateMatrix<Scalar> q1 = Scalar(0.5) * (weights.Q1 + weights.Q1.transpose());
  const StateMatrix<Scalar> w = Scalar(0.5) * (weights.W + weights.W.transpose());
  const bool q1_psd = internal::DecomposeBlock(q1, weights.gamma_bar, &m.q1_vectors, &m.q1_values);
  const bool w_psd = internal::DecomposeBlock(w, weights.gamma_bar, &m.w_vectors, &m.w_values);
  const bool psd = q1_psd && w_psd;
  m.lambda_low = std::max(m.q1_values.maxCoeff(), m.w_values.maxCoeff());
  if (!psd || !(m.lambda_low > Scalar(0))) return m;
  const PredictionOperator<Scalar> op = OperatorOf(m);
  m.norm_F = weights.first_input_only ? internal::FirstColumnNorm(op) : norm.Compute(op);
  m.g = weights.error_bound / (std::sqrt(weights.alpha_u) * weights.range);
  m.f = m.g * m.norm_F;
  m.valid = std::isfinite(m.f) && std::isfinite(m.lambda_low);
  return m;
}

/// The terms of λ²L'(λ) as λ → ∞ with U = 0 inside the limits: λ²L' → input/f² − state, with
/// state = ‖HΦx‖² and input = ‖FᵀHΦx‖² (H = γ̄Q_w blockwise; as CondensedAlmKernel::AsymptoticTerms).
/// `z` (3(p+1)) and `v` (2p) are the caller's work vectors.
template <typename Scalar, typename Z, typename V>
void HorizonAsymptoticTerms(const HorizonModel<Scalar>& m, const StateVector<Scalar>& x, Z& z, V& v, Scalar* state_term,
                            Scalar* input_term) {
  StateVector<Scalar> free = x;
  Scalar state = 0;
  for (int b = 0; b <= m.horizon; ++b) {
    const StateVector<Scalar> hc = m.BlockValues(b).cwiseProduct(m.BlockVectors(b).transpose() * free);
    state += hc.squaredNorm();
    z.template segment<kStateDim>(kStateDim * b).noalias() = m.BlockVectors(b) * hc;
    if (b < m.horizon) free = m.StageA(b) * free;
  }
  OperatorOf(m).ApplyTranspose(z, v);
  *state_term = state;
  *input_term = v.squaredNorm();
}

/// What a runtime-horizon ALM solve reports; U stays in the solver (Solver::U()).
template <typename Scalar>
struct HorizonSolve {
  SolverStatus status{SolverStatus::kInvalidProblem};
  InputVector<Scalar> u = InputVector<Scalar>::Zero();  ///< first block of U.
  Scalar lambda{0};
  Scalar cost{0};  ///< L_h + (1−γ̄)‖Φx‖²_{Q_w}, as SolverResult::cost.
  int iterations{0};
  bool clamped{false};
};

namespace internal {

/// ‖Φx‖²_{Q_w}/γ̄ … written as Σ_j h_j β_j² over the eigen-coordinates of the free response
/// Φx = [x; Ax; …; A^p x], divided by γ̄ (h are eigenvalues of γ̄Q_w). Used for the (1−γ̄) rest.
template <typename Scalar>
Scalar FreeResponseCost(const HorizonModel<Scalar>& m, const StateVector<Scalar>& x) {
  Scalar sum = 0;
  StateVector<Scalar> z = x;
  for (int b = 0; b <= m.horizon; ++b) {
    const StateVector<Scalar> c = m.BlockVectors(b).transpose() * z;
    sum += c.dot(m.BlockValues(b).cwiseProduct(c));
    if (b < m.horizon) z = m.StageA(b) * z;
  }
  return sum / m.gamma_bar;
}

/// Σ_i u_iᵀQ2u_i over the p inputs of U (the kernels' InputWeightCost).
template <typename Scalar, typename Inputs>
Scalar StageInputCost(const InputWeight<Scalar>& q2, const Inputs& u, int horizon) {
  Scalar sum = 0;
  for (int i = 0; i < horizon; ++i) {
    const InputVector<Scalar> ui = u.template segment<kInputDim>(kInputDim * i);
    sum += ui.dot(q2 * ui);
  }
  return sum;
}

/// r_j²β_j, with r_j = h_j/(λ − h_j) and λ = λ_low + offset: the weight of R_jᵀ in the gradient g
/// of the kernels' Derivatives. Adds r_j²β_j²/(λ − h_j), the coordinate's part of L'', to *pole_terms.
template <typename Scalar>
Scalar PoleWeight(Scalar h, Scalar beta, Scalar lambda_low, Scalar offset, Scalar* pole_terms) {
  const Scalar gap = (lambda_low - h) + offset;
  const Scalar ratio = h / gap;
  const Scalar weight = ratio * ratio * beta;
  *pole_terms += weight * beta / gap;
  return weight;
}

/// The kernels' StepInputs: U moved to first order along dU/dλ = −z by `step` in λ, formed in
/// `scratch`; false (U kept) when that would leave a row of `limits` (null: none; only a double
/// kernel has limits).
template <typename Scalar, typename Vector>
bool StepAlongInputRate(Scalar step, const Vector& z, const HorizonLimits* limits, Vector* scratch, Vector* u) {
  *scratch = *u - step * z;
  if constexpr (std::is_same_v<Scalar, double>) {
    if (limits != nullptr && !limits->Admits(*scratch, *u)) return false;
  }
  *u = *scratch;
  return true;
}

/// The common frame of the runtime-horizon solvers: validity, x = 0, the search and the result.
/// With limits (`limits` non-null and not empty) x = 0 is solved unless U = 0 meets every row.
/// `run(limit, zero_interior)` is the search on the prepared kernel (RunAlmLoop or RunSecantLoop),
/// `limit` the value of L as λ → ∞ (γ̄‖Φx‖²_{Q_w} when U = 0 meets the limits, else ∞),
/// `zero_interior` whether U = 0 is strictly inside every row.
template <typename Scalar, typename Kernel, typename Prepare, typename Run>
HorizonSolve<Scalar> SolveHorizonWith(Kernel& kernel, const HorizonModel<Scalar>& model, const StateVector<Scalar>& x,
                                      bool options_valid, Scalar start_lambda, const HorizonLimits* limits,
                                      const Prepare& prepare, const Run& run) {
  HorizonSolve<Scalar> result;
  if (!model.valid || !AllFinite(x) || !options_valid) return result;
  result.lambda = start_lambda;
  const bool zero_feasible = limits == nullptr || limits->rows().AdmitsZero();
  if (x.isZero(Scalar(0)) && zero_feasible) {
    result.status = SolverStatus::kZeroState;
    return result;
  }
  if (!prepare()) return result;
  const Scalar free_cost = FreeResponseCost(model, x);
  const bool zero_interior = limits == nullptr || limits->rows().StrictlyAdmitsZero();
  const AlmLoopResult<Scalar> loop =
      run(zero_feasible ? model.gamma_bar * free_cost : std::numeric_limits<Scalar>::infinity(), zero_interior);
  const bool zero = loop.status == SolverStatus::kLambdaAtInfinity;  // U = 0, the kernel's U is another λ's
  if (loop.iterations > 0 && !zero) result.u = kernel.U().template head<kInputDim>();
  result.lambda = loop.lambda;
  result.cost = loop.cost + (Scalar(1) - model.gamma_bar) * free_cost;
  result.iterations = loop.iterations;
  result.status = loop.status;
  result.clamped = loop.clamped;
  return result;
}

/// Algorithm 1 (RunAlmLoop) in the frame of SolveHorizonWith.
template <typename Scalar, typename Kernel, typename Prepare>
HorizonSolve<Scalar> SolveHorizonAlm(Kernel& kernel, const HorizonModel<Scalar>& model, const StateVector<Scalar>& x,
                                     const AlmOptions<Scalar>& options, const HorizonLimits* limits,
                                     const Prepare& prepare) {
  return SolveHorizonWith(kernel, model, x, options.IsValid(),
                          model.lambda_low * (Scalar(1) + options.lambda_start_offset), limits, prepare,
                          [&](Scalar, bool) { return RunAlmLoop(kernel, model.lambda_low, model.f, options); });
}

/// The exact multiplier (RunSecantLoop, `newton` on HorizonController) in the frame of SolveHorizonWith.
template <typename Scalar, typename Kernel, typename Prepare>
HorizonSolve<Scalar> SolveHorizonSecant(Kernel& kernel, const HorizonModel<Scalar>& model, const StateVector<Scalar>& x,
                                        const NewtonOptions<Scalar>& options, const HorizonLimits* limits,
                                        const Prepare& prepare, Scalar* warm_ratio) {
  return SolveHorizonWith(
      kernel, model, x, options.IsValid(), model.lambda_low, limits, prepare, [&](Scalar limit, bool zero_interior) {
        return RunSecantLoop(kernel, model.lambda_low, model.f, limit, zero_interior, options, warm_ratio);
      });
}

}  // namespace internal

/// Algorithm 1 on the condensed system (36) for a runtime horizon p, on storage allocated at
/// construction (Solve never allocates). The same grouped form as CondensedAlmKernel: F is formed
/// column by column by simulation, R_j = v_jᵀF_block, and Fᵀω(λ)F = Σ_g d_g(λ)M_g over six groups.
/// Cost per iteration O(p³) (the Cholesky factorisation of the 2p×2p matrix); per solve O(p³).
template <typename Scalar>
class DenseHorizonAlm {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  static constexpr int kGroups = 2 * kStateDim;

  explicit DenseHorizonAlm(int horizon)
      : horizon_(horizon),
        nu_(kInputDim * horizon),
        nc_(kStateDim * (horizon + 1)),
        r_(nc_, nu_),
        s_(nc_),
        h_(nc_),
        beta_(nc_),
        rhs_(nu_),
        u_(nu_),
        column_(nu_),
        state_(nc_),
        g_(nu_),
        z_(nu_),
        factor_(nu_, nu_) {
    for (auto& m : m_) m.resize(nu_, nu_);
    for (auto& n : n_) n.resize(nu_);
  }

  int horizon() const { return horizon_; }

  /// Solves (27) with Algorithm 1 for the model (whose horizon must be this solver's) and x; with
  /// `limits` (null or empty: none; its horizon must be this solver's) every iteration's (36) is
  /// the QP over its rows. double only, as HorizonLimits.
  HorizonSolve<Scalar> Solve(const HorizonModel<Scalar>& model, const StateVector<Scalar>& x,
                             const AlmOptions<Scalar>& options, HorizonLimits* limits = nullptr) {
    if (!Bind(model, limits)) return {};
    return internal::SolveHorizonAlm(*this, model, x, options, limits_,
                                     [&] { return model.horizon == horizon_ && Prepare(x); });
  }

  /// The exact multiplier of the same problem (RunSecantLoop: `newton` on HorizonController);
  /// `warm_ratio` (in/out, may be null) the last λ*'s offset over λ_low.
  HorizonSolve<Scalar> SolveSecant(const HorizonModel<Scalar>& model, const StateVector<Scalar>& x,
                                   const NewtonOptions<Scalar>& options, HorizonLimits* limits = nullptr,
                                   Scalar* warm_ratio = nullptr) {
    if (!Bind(model, limits)) return {};
    return internal::SolveHorizonSecant(
        *this, model, x, options, limits_, [&] { return model.horizon == horizon_ && Prepare(x); }, warm_ratio);
  }

  const Vector& U() const { return u_; }

  // --- the kernel of RunAlmLoop and RunSecantLoop ---
  bool Factor(Scalar offset, Scalar diagonal) {
    const Scalar lambda = model_->lambda_low + offset;
    const Scalar low = model_->lambda_low;
    rhs_.setZero();
    for (int c = 0; c < nu_; ++c) {
      for (int r = c; r < nu_; ++r) factor_(r, c) = Scalar(0);
      factor_(c, c) = diagonal;
    }
    for (int i = 0; i < horizon_; ++i)
      for (int a = 0; a < kInputDim; ++a)
        for (int b = 0; b <= a; ++b) factor_(kInputDim * i + a, kInputDim * i + b) += model_->Q2(a, b);
    for (int g = 0; g < kGroups; ++g) {
      const Scalar d = lambda * group_h_[g] / ((low - group_h_[g]) + offset);
      if (d == Scalar(0)) continue;
      for (int c = 0; c < nu_; ++c)
        for (int r = c; r < nu_; ++r) factor_(r, c) += d * m_[g](r, c);
      rhs_ += d * n_[g];
    }
    return internal::CholeskyInPlace(factor_);
  }
  bool Solve() {  // false when the limits' QP fails
    u_ = -rhs_;
    internal::CholeskySolveInPlace(factor_, u_);
    if (limits_ != nullptr) {
      if constexpr (std::is_same_v<Scalar, double>) {
        const HorizonQpResult& qp =
            limits_->Refine([&](Vector& v) { internal::CholeskySolveInPlace(factor_, v); }, &u_);
        if (!QpSolved(qp.status)) return false;
      }
    }
    beta_ = s_;
    for (int c = 0; c < nu_; ++c) beta_ += r_.col(c) * u_(c);
    return true;
  }
  Scalar InputSquaredNorm() const { return u_.squaredNorm(); }
  Scalar InputWeightCost() const { return internal::StageInputCost(model_->Q2, u_, horizon_); }
  Scalar StateCost(Scalar offset, Scalar* worst_case_squared) const {
    Scalar cost = 0;
    StateCosts(h_, beta_, nc_, model_->lambda_low, offset, &cost, worst_case_squared);
    return cost;
  }
  bool Finite() const { return internal::AllFinite(u_); }
  /// RunSecantLoop's λ → ∞ test (HorizonAsymptoticTerms), after Prepare; uses the work vectors of Prepare.
  void AsymptoticTerms(Scalar* state_term, Scalar* input_term) {
    HorizonAsymptoticTerms(*model_, x0_, state_, column_, state_term, input_term);
  }
  /// L''(λ) and d‖U‖²/dλ at the point of the last Factor and Solve (λ = λ_low + offset), with the
  /// limits' active set held (as CondensedAlmKernel::Derivatives): g = f²U − Σ_j r_j²β_j R_jᵀ,
  /// z = M⁻¹g projected on the active rows, L'' = 2[Σ_j r_j²β_j²/(λ − h_j) − gᵀz], d‖U‖²/dλ = −2Uᵀz.
  /// One more solve on the held factor. False when the active rows' small system does not factor.
  bool Derivatives(Scalar f2, Scalar offset, Scalar* curvature, Scalar* input_norm_rate) {
    Scalar pole_terms = 0;
    for (int j = 0; j < nc_; ++j)
      state_(j) = internal::PoleWeight(h_(j), beta_(j), model_->lambda_low, offset, &pole_terms);
    g_ = f2 * u_;
    g_.noalias() -= r_.transpose() * state_;
    z_ = g_;
    internal::CholeskySolveInPlace(factor_, z_);
    if constexpr (std::is_same_v<Scalar, double>) {
      if (limits_ != nullptr && !limits_->ProjectOnActive(&z_)) return false;
    }
    *curvature = Scalar(2) * (pole_terms - g_.dot(z_));
    *input_norm_rate = Scalar(-2) * u_.dot(z_);
    return std::isfinite(*curvature) && std::isfinite(*input_norm_rate);
  }
  /// U moved to first order along dU/dλ = −z (of the last Derivatives) by `step` in λ; false (U
  /// kept) when that would leave a row of the limits (U(λ) has a kink there). β is not moved.
  bool StepInputs(Scalar step) { return internal::StepAlongInputRate(step, z_, limits_, &column_, &u_); }

 private:
  /// Binds the model and the limits of one solve; false when the limits are refused (another
  /// horizon, or a Scalar other than double).
  bool Bind(const HorizonModel<Scalar>& model, HorizonLimits* limits) {
    model_ = &model;
    limits_ = HorizonLimits::For(limits, horizon_);
    return limits == nullptr || limits->Empty() || (limits_ != nullptr && std::is_same_v<Scalar, double>);
  }

  // R, s, h and the group sums M_g, n_g for this model and x.
  bool Prepare(const StateVector<Scalar>& x) {
    const HorizonModel<Scalar>& m = *model_;
    x0_ = x;
    const PredictionOperator<Scalar> op = OperatorOf(m);
    for (int c = 0; c < nu_; ++c) {  // column c of F, then of R = blockwise Vᵀ F
      column_.setZero();
      column_(c) = Scalar(1);
      op.Apply(column_, state_);
      for (int b = 0; b <= horizon_; ++b)
        r_.col(c).template segment<kStateDim>(kStateDim * b).noalias() =
            m.BlockVectors(b).transpose() * state_.template segment<kStateDim>(kStateDim * b);
    }
    StateVector<Scalar> z = x;
    for (int b = 0; b <= horizon_; ++b) {
      s_.template segment<kStateDim>(kStateDim * b).noalias() = m.BlockVectors(b).transpose() * z;
      h_.template segment<kStateDim>(kStateDim * b) = m.BlockValues(b);
      if (b < horizon_) z = m.StageA(b) * z;
    }
    for (int g = 0; g < kGroups; ++g) {
      m_[g].setZero();
      n_[g].setZero();
      group_h_[g] = g < kStateDim ? m.q1_values(g) : m.w_values(g - kStateDim);
    }
    for (int j = 0; j < nc_; ++j) {
      const int b = j / kStateDim, i = j % kStateDim;
      const int g = (b < horizon_) ? i : kStateDim + i;
      for (int c = 0; c < nu_; ++c) {
        const Scalar rc = r_(j, c);
        if (rc == Scalar(0)) continue;
        for (int r = c; r < nu_; ++r) m_[g](r, c) += r_(j, r) * rc;  // lower triangle
        n_[g](c) += rc * s_(j);
      }
    }
    return AllFiniteRows();
  }
  bool AllFiniteRows() const { return internal::AllFinite(r_) && internal::AllFinite(s_); }

  int horizon_, nu_, nc_;
  const HorizonModel<Scalar>* model_{nullptr};
  HorizonLimits* limits_{nullptr};
  Matrix r_;
  Vector s_, h_, beta_, rhs_, u_, column_, state_, g_, z_;
  std::array<Matrix, kGroups> m_;
  std::array<Vector, kGroups> n_;
  std::array<Scalar, kGroups> group_h_{};
  Matrix factor_;
  StateVector<Scalar> x0_ = StateVector<Scalar>::Zero();
};

}  // namespace almmpc
