#include "offline/csdp/csdp_backend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <vector>

#include <Eigen/Eigenvalues>

// CSDP's C API (1-based arrays, Fortran-ordered dense blocks). Kept out of the header: it
// declares BLAS/LAPACK prototypes without parameters, which would clash with other headers.
#include <csdp/declarations.h>

namespace almmpc {
namespace {

// ---------------------------------------------------------------------------------------------
// A dual-form SDP with one dense block and one diagonal block:
//   minimise aᵀy  s.t.  Σᵢ yᵢ [Dᵢ ⊕ diag(dᵢ)] − [C ⊕ diag(c)] ⪰ 0.
struct DualSdp {
  Eigen::MatrixXd dense_c;               // C (symmetric)
  Eigen::VectorXd diag_c;                // c (may be empty: no LP block)
  std::vector<Eigen::MatrixXd> dense_a;  // Dᵢ (symmetric)
  std::vector<Eigen::VectorXd> diag_a;   // dᵢ
  Eigen::VectorXd objective;             // a
  int NumVariables() const { return static_cast<int>(objective.size()); }
};

struct SdpOutput {
  int return_code = -1;
  Eigen::VectorXd y;
  double pobj = 0;
  double dobj = 0;
};

// Entries below this magnitude are treated as structural zeros of a constraint block.
constexpr double kStructuralZero = 0.0;

// Owns everything handed to CSDP; frees it in the destructor (CSDP's allocations with CSDP's
// free_* routines or free(), ours with the vectors).
class CsdpCall {
 public:
  explicit CsdpCall(const DualSdp& p) : k_(p.NumVariables()) {
    n1_ = static_cast<int>(p.dense_c.rows());
    n2_ = static_cast<int>(p.diag_c.size());
    nblocks_ = n2_ > 0 ? 2 : 1;
    n_ = n1_ + n2_;

    // C: block 1 dense (column-major, lda = n1), block 2 diagonal (1-based vector).
    c_blocks_.resize(nblocks_ + 1);
    c_dense_.assign(static_cast<std::size_t>(n1_) * n1_, 0.0);
    for (int j = 1; j <= n1_; ++j)
      for (int i = 1; i <= n1_; ++i) c_dense_[ijtok(i, j, n1_)] = p.dense_c(i - 1, j - 1);
    c_blocks_[1].blockcategory = MATRIX;
    c_blocks_[1].blocksize = n1_;
    c_blocks_[1].data.mat = c_dense_.data();
    if (n2_ > 0) {
      c_diag_.assign(n2_ + 1, 0.0);
      for (int i = 1; i <= n2_; ++i) c_diag_[i] = p.diag_c[i - 1];
      c_blocks_[2].blockcategory = DIAG;
      c_blocks_[2].blocksize = n2_;
      c_blocks_[2].data.vec = c_diag_.data();
    }
    c_.nblocks = nblocks_;
    c_.blocks = c_blocks_.data();

    a_.assign(k_ + 1, 0.0);
    for (int i = 1; i <= k_; ++i) a_[i] = p.objective[i - 1];

    // Constraint matrices: upper-triangle entries of each nonzero block, 1-based arrays.
    constraints_.resize(k_ + 1);
    blocks_.reserve(static_cast<std::size_t>(k_) * 2);
    for (int c = 1; c <= k_; ++c) {
      constraints_[c].blocks = nullptr;
      SparseBlock* last = nullptr;
      auto append = [&](SparseBlock&& b, int blocknum, int blocksize) {
        blocks_.push_back(std::move(b));
        SparseBlock& s = blocks_.back();
        s.Link(c, blocknum, blocksize);
        if (last == nullptr)
          constraints_[c].blocks = &s.rec;
        else
          last->rec.next = &s.rec;
        last = &s;
      };
      {
        SparseBlock b;
        const Eigen::MatrixXd& d = p.dense_a[c - 1];
        for (int i = 1; i <= n1_; ++i)
          for (int j = i; j <= n1_; ++j)
            if (std::abs(d(i - 1, j - 1)) > kStructuralZero) b.Add(i, j, d(i - 1, j - 1));
        if (!b.Empty()) append(std::move(b), 1, n1_);
      }
      if (n2_ > 0) {
        SparseBlock b;
        const Eigen::VectorXd& d = p.diag_a[c - 1];
        for (int i = 1; i <= n2_; ++i)
          if (std::abs(d[i - 1]) > kStructuralZero) b.Add(i, i, d[i - 1]);
        if (!b.Empty()) append(std::move(b), 2, n2_);
      }
    }
    // blocks_ never reallocates after reserve() (at most 2 blocks per constraint), so the
    // pointers linked above stay valid.
  }

  ~CsdpCall() {
    if (have_solution_) {
      free_mat(x_);
      free_mat(z_);
      std::free(y_);
    }
    if (have_work_) {
      free_mat(work1_);
      free_mat(work2_);
      free_mat(work3_);
      free_mat(zi_);
      free_mat(dz_);
      free_mat(dx_);
      free_mat_packed(bestx_);
      free_mat_packed(bestz_);
      free_mat_packed(cholxinv_);
      free_mat_packed(cholzinv_);
      for (sparseblock* f = fill_.blocks; f != nullptr;) {
        sparseblock* next = f->next;
        std::free(f->entries);
        std::free(f->iindices);
        std::free(f->jindices);
        std::free(f);
        f = next;
      }
    }
  }
  CsdpCall(const CsdpCall&) = delete;
  CsdpCall& operator=(const CsdpCall&) = delete;

  SdpOutput Solve(const CsdpOptions& options) {
    SdpOutput out;
    for (int c = 1; c <= k_; ++c)
      if (constraints_[c].blocks == nullptr) return out;  // an all-zero Aᵢ: not a valid problem

    // Parameters set here, never read from a param.csdp file (CSDP's initparams would read
    // one from the current directory) — and printlevel 0 keeps CSDP silent.
    paramstruc params{};
    params.axtol = options.axtol;
    params.atytol = options.atytol;
    params.objtol = options.objtol;
    params.pinftol = 1e8;
    params.dinftol = 1e8;
    params.maxiter = options.maxiter;
    params.minstepfrac = 0.90;
    params.maxstepfrac = 0.97;
    params.minstepp = 1e-8;
    params.minstepd = 1e-8;
    params.usexzgap = 1;
    params.tweakgap = 0;
    params.affine = 0;
    params.perturbobj = 0;  // no objective perturbation: we want the exact optimum
    params.fastmode = 0;
    const int printlevel = 0;

    // Which constraint blocks CSDP treats as sparse (its op_o needs the flag), and the links
    // of each block number across constraints (nextbyblock), in constraint order.
    std::vector<sparseblock*> byblock_last(nblocks_ + 1, nullptr);
    byblocks_.assign(nblocks_ + 1, nullptr);
    for (int c = 1; c <= k_; ++c) {
      for (sparseblock* b = constraints_[c].blocks; b != nullptr; b = b->next) {
        const bool dense = b->numentries > 0.25 * b->blocksize && b->numentries > 15;
        b->issparse = (c_.blocks[b->blocknum].blockcategory == DIAG || !dense) ? 1 : 0;
        b->nextbyblock = nullptr;
        if (byblock_last[b->blocknum] == nullptr)
          byblocks_[b->blocknum] = b;
        else
          byblock_last[b->blocknum]->nextbyblock = b;
        byblock_last[b->blocknum] = b;
      }
    }

    alloc_mat(c_, &work1_);
    alloc_mat(c_, &work2_);
    alloc_mat(c_, &work3_);
    alloc_mat(c_, &zi_);
    alloc_mat(c_, &dz_);
    alloc_mat(c_, &dx_);
    alloc_mat_packed(c_, &bestx_);
    alloc_mat_packed(c_, &bestz_);
    alloc_mat_packed(c_, &cholxinv_);
    alloc_mat_packed(c_, &cholzinv_);
    fill_.blocks = nullptr;
    makefill(k_, c_, constraints_.data(), &fill_, work1_, printlevel);
    have_work_ = true;
    sort_entries(k_, c_, constraints_.data());

    const std::size_t nk = static_cast<std::size_t>(std::max(n_, k_)) + 1;
    std::vector<std::vector<double>> workvec(8, std::vector<double>(nk, 0.0));
    std::vector<double> diag_o(nk, 0.0);
    std::vector<double> besty(k_ + 1, 0.0), rhs(k_ + 1, 0.0), dy(k_ + 1, 0.0), dy1(k_ + 1, 0.0), fp(k_ + 1, 0.0);
    const int ldam = (k_ % 2 == 0) ? k_ + 1 : k_;
    std::vector<double> o(static_cast<std::size_t>(ldam) * ldam, 0.0);

    initsoln(n_, k_, c_, a_.data(), constraints_.data(), &x_, &y_, &z_);
    have_solution_ = true;

    double pobj = 0, dobj = 0;
    out.return_code = sdp(n_, k_, c_, a_.data(), 0.0, constraints_.data(), byblocks_.data(), fill_, x_, y_, z_,
                          cholxinv_, cholzinv_, &pobj, &dobj, work1_, work2_, work3_, workvec[0].data(),
                          workvec[1].data(), workvec[2].data(), workvec[3].data(), workvec[4].data(), workvec[5].data(),
                          workvec[6].data(), workvec[7].data(), diag_o.data(), bestx_, besty.data(), bestz_, zi_,
                          o.data(), rhs.data(), dz_, dx_, dy.data(), dy1.data(), fp.data(), printlevel, params);
    out.pobj = pobj;
    out.dobj = dobj;
    out.y.resize(k_);
    for (int i = 1; i <= k_; ++i) out.y[i - 1] = y_[i];
    return out;
  }

 private:
  // One constraint block with its 1-based entry arrays (index 0 unused, as CSDP expects).
  struct SparseBlock {
    std::vector<double> entries{0.0};
    std::vector<int> iindices{0};
    std::vector<int> jindices{0};
    sparseblock rec{};
    void Add(int i, int j, double v) {
      entries.push_back(v);
      iindices.push_back(i);
      jindices.push_back(j);
    }
    bool Empty() const { return entries.size() <= 1; }
    // Fills the CSDP record; called once the block sits at its final address.
    void Link(int constraint, int blocknum, int blocksize) {
      rec.entries = entries.data();
      rec.iindices = iindices.data();
      rec.jindices = jindices.data();
      rec.numentries = static_cast<int>(entries.size()) - 1;
      rec.blocknum = blocknum;
      rec.blocksize = blocksize;
      rec.constraintnum = constraint;
      rec.next = nullptr;
      rec.nextbyblock = nullptr;
      rec.issparse = 1;
    }
  };

  int k_ = 0, n1_ = 0, n2_ = 0, n_ = 0, nblocks_ = 0;
  std::vector<blockrec> c_blocks_;
  std::vector<double> c_dense_, c_diag_, a_;
  blockmatrix c_{};
  std::vector<SparseBlock> blocks_;
  std::vector<constraintmatrix> constraints_;
  std::vector<sparseblock*> byblocks_;
  constraintmatrix fill_{};
  blockmatrix work1_{}, work2_{}, work3_{}, zi_{}, dz_{}, dx_{}, bestx_{}, bestz_{}, cholxinv_{}, cholzinv_{};
  blockmatrix x_{}, z_{};
  double* y_ = nullptr;
  bool have_work_ = false, have_solution_ = false;
};

SdpOutput SolveDualSdp(const DualSdp& p, const CsdpOptions& options) {
  CsdpCall call(p);
  return call.Solve(options);
}

bool Usable(int return_code) { return return_code == 0 || return_code == 3; }

double MaxEig(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

// The LMI part: Σ xᵢ(−Mᵢ) [+ t I] − (M₀ + shift I) ⪰ 0, i.e. M(x) + shift I ⪯ t I, and the
// problem's scalar bounds (plus `extra` ones) in the diagonal block. `with_t` appends t.
DualSdp LmiDualSdp(const LmiProblem& problem, double shift, bool with_t,
                   const std::vector<std::pair<double, Eigen::VectorXd>>& extra) {
  const int n = problem.NumVariables();
  const int k = n + (with_t ? 1 : 0);
  std::vector<std::pair<double, Eigen::VectorXd>> bounds = problem.scalar_bounds;
  bounds.insert(bounds.end(), extra.begin(), extra.end());
  const int nb = static_cast<int>(bounds.size());
  DualSdp s;
  s.dense_c = problem.lmi.constant + shift * Eigen::MatrixXd::Identity(kLmiSize, kLmiSize);
  s.diag_c.resize(nb);
  for (int j = 0; j < nb; ++j) s.diag_c[j] = -bounds[j].first;  // offset + cᵀx ≥ 0
  for (int i = 0; i < k; ++i) {
    if (i < n) {
      s.dense_a.push_back(-problem.lmi.terms[i]);
      Eigen::VectorXd d(nb);
      for (int j = 0; j < nb; ++j) d[j] = bounds[j].second[i];
      s.diag_a.push_back(d);
    } else {
      s.dense_a.push_back(Eigen::MatrixXd::Identity(kLmiSize, kLmiSize));
      s.diag_a.push_back(Eigen::VectorXd::Zero(nb));
    }
  }
  s.objective = Eigen::VectorXd::Zero(k);
  return s;
}

struct MarginOutcome {
  SdpOutput sdp;
  Eigen::VectorXd x;
  double t = 0;        // y_t (descaled)
  double max_eig = 0;  // λ_max(M(x)) (without the shift)
  double pobj = 0, dobj = 0;
  int solves = 0;
};

// min t s.t. M(x) + shift I ⪯ t I, bounds. CSDP's stopping test is relative to
// 1 + |pobj| + |dobj|, i.e. absolute for |t| ≪ 1: when the first solve finds |t| < 1 the
// objective is rescaled to a_t = 1/|t| (bounded) and the problem solved again, so that the
// gap test becomes relative to t itself.
MarginOutcome MinMaxEig(const LmiProblem& problem, double shift,
                        const std::vector<std::pair<double, Eigen::VectorXd>>& extra, const CsdpOptions& options,
                        bool rescale) {
  constexpr double kMaxObjectiveScale = 1e8;
  DualSdp s = LmiDualSdp(problem, shift, true, extra);
  const int n = problem.NumVariables();
  MarginOutcome out;
  double scale = 1.0;
  for (int pass = 0; pass < 2; ++pass) {
    s.objective.setZero();
    s.objective[n] = scale;
    out.sdp = SolveDualSdp(s, options);
    out.solves += 1;
    if (!Usable(out.sdp.return_code)) break;
    out.x = out.sdp.y.head(n);
    out.t = out.sdp.y[n];
    out.pobj = out.sdp.pobj / scale;
    out.dobj = out.sdp.dobj / scale;
    const double magnitude = std::abs(out.t);
    if (rescale && pass == 0 && magnitude < 1.0 && magnitude > 0)
      scale = std::min(1.0 / magnitude, kMaxObjectiveScale);
    else
      break;
  }
  if (out.x.size() == n) out.max_eig = MaxEig(problem.lmi.Evaluate(out.x));
  return out;
}

double AlphaOf(const LmiProblem& problem, const Eigen::VectorXd& x) {
  return UnpackLmiVariables(x, problem.multiplier).AlphaU(problem.params);
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

CsdpResult SolveMaxMarginCsdp(const LmiProblem& problem, const CsdpOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CsdpResult r;
  const MarginOutcome m = MinMaxEig(problem, 0.0, {}, options, true);
  r.return_code = m.sdp.return_code;
  r.sdp_solves = m.solves;
  r.ok = Usable(m.sdp.return_code) && m.x.size() == problem.NumVariables();
  if (r.ok) {
    r.x = m.x;
    r.t = m.t;
    r.max_eig = m.max_eig;
    r.value = m.max_eig;
    r.primal_objective = m.pobj;
    r.dual_objective = m.dobj;
  } else {
    r.detail = "CSDP returned " + std::to_string(m.sdp.return_code);
  }
  r.solve_time_s = Seconds(start);
  return r;
}

namespace {

// Identity multiplier: min ν s.t. M(x) + margin I ⪯ 0, bounds: one SDP. ν is of order 1–100, so
// CSDP's relative gap test is already relative to the objective.
CsdpResult MinAlphaIdentity(const LmiProblem& problem, double margin, const CsdpOptions& options) {
  const double per_nu = problem.params.error_bound * problem.params.error_bound /
                        (problem.params.range * problem.params.range);  // α_u = per_nu · ν (m = 1)
  CsdpResult r;
  DualSdp s = LmiDualSdp(problem, margin, false, {});
  s.objective[kValueNu] = 1.0;
  const SdpOutput o = SolveDualSdp(s, options);
  r.return_code = o.return_code;
  r.sdp_solves = 1;
  r.ok = Usable(o.return_code);
  if (r.ok) {
    r.x = o.y;
    r.max_eig = MaxEig(problem.lmi.Evaluate(r.x));
    r.value = AlphaOf(problem, r.x);
    r.primal_objective = per_nu * o.pobj;
    r.dual_objective = per_nu * o.dobj;
    r.lower_bound = r.primal_objective;
  } else {
    r.detail = "CSDP returned " + std::to_string(o.return_code);
  }
  return r;
}

// The scalar multiplier's bisection on α: α* ∈ (lo, hi]; proven_lo is the largest lo proven
// infeasible by CSDP's primal objective; `undecided` counts the steps taken as infeasible on
// CSDP's best guess.
struct AlphaBracket {
  double lo = 0, hi = 1;  // α_u ∈ (0, 1) by the problem's own bounds
  double proven_lo = 0;
  int undecided = 0;
};

// The max-margin feasibility subproblem at α: ν′ ≤ α m M²/Δ² ⇔ α_u ≤ α. Near the infimum
// t*(α) → 0 with a small slope (the optimal m is small, ~1e-4): the objective is rescaled (as for
// max-margin) to decide the sign of t* accurately; CSDP then often reports reduced accuracy
// (return code 3), which is still usable.
MarginOutcome AlphaTrial(const LmiProblem& problem, double margin, const CsdpOptions& options, double alpha) {
  Eigen::VectorXd c = Eigen::VectorXd::Zero(problem.NumVariables());
  c[kValueNu] = -1;
  c[kValueM] = alpha * problem.params.NuBoundPerM();
  return MinMaxEig(problem, margin, {{0.0, c}}, options, true);
}

// Counts a trial's solves and return code into r; whether CSDP's answer is usable.
bool CountTrial(const MarginOutcome& m, CsdpResult* r) {
  r->sdp_solves += m.solves;
  r->return_code = std::max(r->return_code, m.sdp.return_code);
  return Usable(m.sdp.return_code);
}

// The trial at α = 1. False when r is final: CSDP failed, or no point meets the margin.
bool StartAtAlphaOne(const LmiProblem& problem, double margin, const CsdpOptions& options, CsdpResult* r,
                     AlphaBracket* bracket) {
  const MarginOutcome m = AlphaTrial(problem, margin, options, bracket->hi);
  if (!CountTrial(m, r)) {
    r->detail = "CSDP returned " + std::to_string(m.sdp.return_code) + " at alpha = 1";
    return false;
  }
  r->x = m.x;
  r->max_eig = m.max_eig;
  if (m.max_eig > -margin) {
    r->detail = "infeasible: no point with max_eig <= -margin and alpha_u <= 1";
    r->lower_bound = 1;
    r->value = 1;
    return false;
  }
  bracket->hi = std::min(bracket->hi, AlphaOf(problem, m.x));
  return true;
}

// Halves the bracket until it is relatively narrower than the tolerance, or the step limit.
void BisectAlpha(const LmiProblem& problem, double margin, const CsdpOptions& options, CsdpResult* r, AlphaBracket* b) {
  for (int steps = 0; b->hi - b->lo > options.bisection_relative_tol * b->hi && steps < options.max_bisection_steps;) {
    ++steps;
    const double mid = 0.5 * (b->lo + b->hi);
    const MarginOutcome m = AlphaTrial(problem, margin, options, mid);
    if (!CountTrial(m, r)) {
      r->detail = "CSDP returned " + std::to_string(m.sdp.return_code) + " during bisection";
      return;
    }
    // Feasible: certified with Eigen on the point itself (λ_max(M(x)) ≤ −margin), whose own
    // α_u (≤ mid up to CSDP's infeasibility tolerance) is the new upper end. Infeasible:
    // CSDP's primal objective, a lower bound of the shifted optimum t*, is > 0.
    if (m.max_eig <= -margin) {
      const double own = AlphaOf(problem, m.x);
      if (own >= b->hi) {  // no progress (cannot happen beyond CSDP's tolerance): stop
        r->detail = "bisection stalled at CSDP's accuracy";
        return;
      }
      b->hi = own;
      r->x = m.x;
      r->max_eig = m.max_eig;
    } else {
      // Not certified feasible: α is taken as infeasible. It is proved so when CSDP's primal
      // objective (a lower bound of t*) is > 0; otherwise CSDP's bracket [pobj, λ_max + margin]
      // straddles 0 and the decision is only CSDP's best guess (counted, not a proof).
      b->lo = mid;
      if (m.pobj > 0)
        b->proven_lo = mid;
      else
        ++b->undecided;
    }
  }
}

// Scalar multiplier: bisection on α with max-margin feasibility subproblems.
CsdpResult MinAlphaScalar(const LmiProblem& problem, double margin, const CsdpOptions& options) {
  CsdpResult r;
  r.return_code = 0;
  AlphaBracket b;
  if (!StartAtAlphaOne(problem, margin, options, &r, &b)) return r;
  BisectAlpha(problem, margin, options, &r, &b);
  r.ok = Usable(r.return_code) && r.x.size() == problem.NumVariables() && r.max_eig <= -margin;
  if (r.ok && r.detail.empty() && b.hi - b.lo > options.bisection_relative_tol * b.hi)
    r.detail = "bisection step limit reached";
  if (b.undecided > 0)
    r.detail += (r.detail.empty() ? "" : "; ") + std::to_string(b.undecided) +
                " bisection steps undecided at CSDP's accuracy (taken as infeasible)";
  r.value = AlphaOf(problem, r.x);
  r.lower_bound = b.proven_lo;
  return r;
}

}  // namespace

CsdpResult SolveMinAlphaCsdp(const LmiProblem& problem, double margin, const CsdpOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CsdpResult r = problem.multiplier == Multiplier::kIdentity ? MinAlphaIdentity(problem, margin, options)
                                                             : MinAlphaScalar(problem, margin, options);
  r.solve_time_s = Seconds(start);
  return r;
}

}  // namespace almmpc
