// almmpc — the sparse KKT path of Algorithm 1 (see sparse_kkt.h).
#include "horizon/sparse_kkt.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

extern "C" {
#include <amd.h>
#include <ldl.h>
}

namespace almmpc {

namespace {
constexpr int kMaxRefinementSteps = 50;
}  // namespace

SparseHorizonAlm::SparseHorizonAlm(int horizon)
    : SimulatedHorizonKernel(horizon, "SparseHorizonAlm"), nx_(kStateDim * horizon), n_(nu_ + 2 * nx_) {
  BuildUpperPattern();
  BuildFullPattern();
  AnalyseAndAllocate();
}

// Upper triangle of K, column by column, rows ascending (u block, then x, then ν).
void SparseHorizonAlm::BuildUpperPattern() {
  ap_.assign(n_ + 1, 0);
  ai_.clear();
  auto entry = [&](int row) { ai_.push_back(row); };
  for (int i = 0; i < horizon_; ++i) {  // u_i: 2×2 upper
    const int u = UIndex(i);
    ap_[u] = static_cast<int>(ai_.size());
    r_pos_.push_back(static_cast<int>(ai_.size()));
    entry(u);
    ap_[u + 1] = static_cast<int>(ai_.size());
    r_pos_.push_back(static_cast<int>(ai_.size()));
    entry(u);
    r_pos_.push_back(static_cast<int>(ai_.size()));
    entry(u + 1);
  }
  for (int k = 1; k <= horizon_; ++k) {  // x_k: 3×3 upper
    const int x = XIndex(k);
    for (int c = 0; c < kStateDim; ++c) {
      ap_[x + c] = static_cast<int>(ai_.size());
      for (int r = 0; r <= c; ++r) {
        w_pos_.push_back(static_cast<int>(ai_.size()));
        entry(x + r);
      }
    }
  }
  for (int k = 1; k <= horizon_; ++k) {  // ν_k: −Bᵀ (u_{k−1}), −Aᵀ (x_{k−1}), I (x_k), −δ
    for (int c = 0; c < kStateDim; ++c) {
      ap_[NuIndex(k) + c] = static_cast<int>(ai_.size());
      for (int r = 0; r < kInputDim; ++r) entry(UIndex(k - 1) + r);
      if (k >= 2)
        for (int r = 0; r < kStateDim; ++r) entry(XIndex(k - 1) + r);
      entry(XIndex(k) + c);
      entry(NuIndex(k) + c);
    }
  }
  ap_[n_] = static_cast<int>(ai_.size());
  ax_.assign(ai_.size(), 0.0);
  ax0_.assign(ai_.size(), 0.0);
}

// The full symmetric pattern (LDL with a permutation reads the upper triangle of PKPᵀ, which
// draws on both triangles of K); rows come out sorted because columns are visited in order.
void SparseHorizonAlm::BuildFullPattern() {
  std::vector<std::vector<int>> rows(n_), sources(n_);
  for (int j = 0; j < n_; ++j) {
    for (int p = ap_[j]; p < ap_[j + 1]; ++p) {
      const int i = ai_[p];
      rows[j].push_back(i);
      sources[j].push_back(p);
      if (i != j) {
        rows[i].push_back(j);
        sources[i].push_back(p);
      }
    }
  }
  kp_.assign(n_ + 1, 0);
  for (int j = 0; j < n_; ++j) {
    kp_[j] = static_cast<int>(ki_.size());
    ki_.insert(ki_.end(), rows[j].begin(), rows[j].end());
    k_source_.insert(k_source_.end(), sources[j].begin(), sources[j].end());
  }
  kp_[n_] = static_cast<int>(ki_.size());
  kx_.assign(ki_.size(), 0.0);
}

// AMD ordering and the symbolic factorisation, once; then the buffers of the step.
void SparseHorizonAlm::AnalyseAndAllocate() {
  perm_.assign(n_, 0);
  perm_inv_.assign(n_, 0);
  double control[AMD_CONTROL], info[AMD_INFO];
  amd_defaults(control);
  if (amd_order(n_, kp_.data(), ki_.data(), perm_.data(), control, info) != AMD_OK)
    throw std::runtime_error("SparseHorizonAlm: AMD ordering failed");
  lp_.assign(n_ + 1, 0);
  parent_.assign(n_, 0);
  lnz_.assign(n_, 0);
  flag_.assign(n_, 0);
  pattern_.assign(n_, 0);
  ldl_symbolic(n_, kp_.data(), ki_.data(), lp_.data(), parent_.data(), lnz_.data(), flag_.data(), perm_.data(),
               perm_inv_.data());
  li_.assign(std::max(1, lp_[n_]), 0);
  lx_.assign(std::max(1, lp_[n_]), 0.0);
  d_.assign(n_, 0.0);
  y_.assign(n_, 0.0);
  rhs_.assign(n_, 0.0);
  sol_.assign(n_, 0.0);
  res_.assign(n_, 0.0);
  corr_.assign(n_, 0.0);
  magnitude_.assign(n_, 0.0);
  work_.assign(n_, 0.0);
  qp_rhs_.assign(n_, 0.0);
  qp_sol_.assign(n_, 0.0);
}

bool SparseHorizonAlm::Prepare(const StateVector<double>& x) {
  const HorizonModel<double>& m = *model_;
  // Dual columns: the dynamics, and −δ on the diagonal of K_δ (0 in K₀).
  for (int k = 1; k <= horizon_; ++k) {
    for (int c = 0; c < kStateDim; ++c) {
      int pos = ap_[NuIndex(k) + c];
      for (int r = 0; r < kInputDim; ++r, ++pos) ax_[pos] = ax0_[pos] = -m.StageB(k - 1)(c, r);
      if (k >= 2)
        for (int r = 0; r < kStateDim; ++r, ++pos) ax_[pos] = ax0_[pos] = -m.StageA(k - 1)(c, r);
      ax_[pos] = ax0_[pos] = 1.0;
      ++pos;
      ax_[pos] = -regularization_;
      ax0_[pos] = 0.0;
    }
  }
  std::fill(rhs_.begin(), rhs_.end(), 0.0);
  const StateVector<double> ax = m.StageA(0) * x;
  for (int c = 0; c < kStateDim; ++c) rhs_[NuIndex(1) + c] = ax(c);
  PrepareBlocks(x);
  return internal::AllFinite(ax);
}

bool SparseHorizonAlm::Factor(double offset, double diagonal) {
  const HorizonModel<double>& m = *model_;
  // H: Q2 + dI blocks and ω_k blocks; K_δ adds ε on the primal diagonal.
  const double r00 = m.Q2(0, 0) + diagonal, r01 = m.Q2(0, 1), r11 = m.Q2(1, 1) + diagonal;
  for (int i = 0; i < horizon_; ++i) {
    const int* pos = &r_pos_[3 * i];
    ax0_[pos[0]] = r00;
    ax0_[pos[1]] = r01;
    ax0_[pos[2]] = r11;
    ax_[pos[0]] = r00 + regularization_;
    ax_[pos[1]] = r01;
    ax_[pos[2]] = r11 + regularization_;
  }
  const StateMatrix<double> omega_q1 = BlockWeight(m.q1_vectors, m.q1_values, offset);
  const StateMatrix<double> omega_w = BlockWeight(m.w_vectors, m.w_values, offset);
  static constexpr int kRow[6] = {0, 0, 1, 0, 1, 2};
  static constexpr int kCol[6] = {0, 1, 1, 2, 2, 2};
  for (int k = 1; k <= horizon_; ++k) {
    const StateMatrix<double>& w = (k < horizon_) ? omega_q1 : omega_w;
    const int* pos = &w_pos_[6 * (k - 1)];
    for (int e = 0; e < 6; ++e) {
      const double value = w(kRow[e], kCol[e]);
      ax0_[pos[e]] = value;
      ax_[pos[e]] = value + (kRow[e] == kCol[e] ? regularization_ : 0.0);
    }
  }
  for (std::size_t e = 0; e < kx_.size(); ++e) kx_[e] = ax_[k_source_[e]];
  const int done =
      ldl_numeric(n_, kp_.data(), ki_.data(), kx_.data(), lp_.data(), parent_.data(), lnz_.data(), li_.data(),
                  lx_.data(), d_.data(), y_.data(), pattern_.data(), flag_.data(), perm_.data(), perm_inv_.data());
  if (done != n_) return false;
  int positive = 0, negative = 0;
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(d_[i])) return false;
    if (d_[i] > 0.0)
      ++positive;
    else if (d_[i] < 0.0)
      ++negative;
  }
  return positive == nu_ + nx_ && negative == nx_;
}

void SparseHorizonAlm::Multiply(const double* in, double* out, double* magnitude) const {
  std::fill(out, out + n_, 0.0);
  std::fill(magnitude, magnitude + n_, 0.0);
  for (int j = 0; j < n_; ++j) {
    for (int p = ap_[j]; p < ap_[j + 1]; ++p) {
      const int i = ai_[p];
      out[i] += ax0_[p] * in[j];
      magnitude[i] += std::abs(ax0_[p] * in[j]);
      if (i != j) {
        out[j] += ax0_[p] * in[i];
        magnitude[j] += std::abs(ax0_[p] * in[i]);
      }
    }
  }
}

void SparseHorizonAlm::SolveRefined(const std::vector<double>& rhs, std::vector<double>& sol, int max_steps) {
  auto solve_in_place = [&](const std::vector<double>& b, std::vector<double>& x) {
    ldl_perm(n_, work_.data(), const_cast<double*>(b.data()), perm_.data());  // LDL reads B only
    ldl_lsolve(n_, work_.data(), lp_.data(), li_.data(), lx_.data());
    ldl_dsolve(n_, work_.data(), d_.data());
    ldl_ltsolve(n_, work_.data(), lp_.data(), li_.data(), lx_.data());
    ldl_permt(n_, x.data(), work_.data(), perm_.data());
  };
  solve_in_place(rhs, sol);
  // Refinement against K₀ for as long as the residual shrinks: the KKT matrix can be far worse
  // conditioned than (36) (ω(λ₁) ~ 1e6 γ̄Q_w, powers of A), so a small normwise backward error
  // alone does not give U to 1e-9; refining to stagnation does (tests/horizon: ≤ 1e-11 against
  // long double). It also stops when the componentwise backward error max_i |r_i|/(|K₀||x| + |b|)_i
  // is at the rounding of the product (2ε, as LAPACK's refinement): a further correction in double
  // is then rounding, and the residual that would show it stagnating is not computed.
  int steps = 0;
  double previous = std::numeric_limits<double>::infinity();
  const double eps = std::numeric_limits<double>::epsilon();
  for (; steps < max_steps; ++steps) {
    Multiply(sol.data(), res_.data(), magnitude_.data());
    double res_norm = 0, backward = 0;
    for (int i = 0; i < n_; ++i) {
      res_[i] = rhs[i] - res_[i];
      const double r = std::abs(res_[i]), scale = magnitude_[i] + std::abs(rhs[i]);
      res_norm = std::max(res_norm, r);
      if (r > 0.0) backward = std::max(backward, scale > 0.0 ? r / scale : std::numeric_limits<double>::infinity());
    }
    if (!(res_norm > 0.0) || !(res_norm < previous)) break;  // also stops on NaN
    if (backward <= 2.0 * eps) break;
    previous = res_norm;
    solve_in_place(res_, corr_);
    for (int i = 0; i < n_; ++i) sol[i] += corr_[i];
  }
  refinement_steps_ = std::max(refinement_steps_, steps);
}

void SparseHorizonAlm::SolveInputs(Vector& v, int max_steps) {
  for (int i = 0; i < nu_; ++i) qp_rhs_[i] = v(i);
  SolveRefined(qp_rhs_, qp_sol_, max_steps);
  for (int i = 0; i < nu_; ++i) v(i) = qp_sol_[i];
}

bool SparseHorizonAlm::Solve() {
  SolveRefined(rhs_, sol_, kMaxRefinementSteps);
  for (int i = 0; i < nu_; ++i) u_(i) = sol_[i];
  const HorizonModel<double>& m = *model_;
  bool moved = false;  // the limits' QP moved U off the unconstrained minimiser
  if (limits_ != nullptr) {
    const HorizonQpResult& qp = limits_->Refine([&](Vector& v) { SolveInputs(v, kMaxRefinementSteps); }, &u_);
    if (!QpSolved(qp.status)) return false;
    moved = qp.status == QpStatus::kSolved;
  }
  StateVector<double> xk = x0_;  // the states of U by simulation when the QP moved U
  for (int k = 1; k <= horizon_; ++k) {
    if (moved)
      xk = m.StageA(k - 1) * xk + m.StageB(k - 1) * u_.segment<kInputDim>(UIndex(k - 1));
    else
      xk = Eigen::Map<const StateVector<double>>(&sol_[XIndex(k)]);
    beta_.segment<kStateDim>(kStateDim * k).noalias() = m.BlockVectors(k).transpose() * xk;
  }
  return true;
}

}  // namespace almmpc
