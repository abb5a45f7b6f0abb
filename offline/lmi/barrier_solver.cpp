#include "offline/lmi/barrier_solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include <Eigen/Cholesky>
#include <coin/IpDenseVector.hpp>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpIpoptData.hpp>
#include <coin/IpIteratesVector.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>

namespace almmpc {
namespace {

// The barrier objective with its work memory: the nonzero terms of each cone are found once
// per problem, and the matrices of one evaluation are reused by the next (an Ipopt solve
// evaluates tens of points of the same problem).
class BarrierEvaluator {
 public:
  void Reset(const BarrierProblem& problem) {
    problem_ = &problem;
    const std::size_t k = problem.cones.size();
    active_.assign(k, {});
    y_.resize(k);
    g_.resize(k);
    for (std::size_t c = 0; c < k; ++c) {
      const AffineMatrix& cone = problem.cones[c];
      for (std::size_t i = 0; i < cone.terms.size(); ++i)
        if (!cone.terms[i].isZero(0)) active_[c].push_back(static_cast<int>(i));
      y_[c].resize(active_[c].size());
    }
  }

  /// Value (and, if asked, gradient and Hessian) at z; false outside the domain.
  bool Evaluate(const Eigen::VectorXd& z, double* value, Eigen::VectorXd* gradient, Eigen::MatrixXd* hessian) {
    const BarrierProblem& problem = *problem_;
    const int n = problem.NumVariables();
    if (!z.allFinite()) return false;
    double f = problem.linear.dot(z);
    if (gradient) *gradient = problem.linear;
    if (hessian) hessian->setZero(n, n);
    const bool derivatives = gradient || hessian;
    for (std::size_t c = 0; c < problem.cones.size(); ++c) {
      const AffineMatrix& cone = problem.cones[c];
      const std::vector<int>& active = active_[c];
      Eigen::MatrixXd& g = g_[c];
      g = cone.constant;
      for (int i : active) g.noalias() += z[i] * cone.terms[static_cast<std::size_t>(i)];
      if (g.rows() == 1) {  // a scalar bound: log g, derivatives gᵢ/g
        const double s = g(0, 0);
        if (!(s > 0)) return false;
        f -= problem.mu * std::log(s);
        if (!derivatives) continue;
        for (int i : active) {
          const double yi = cone.terms[static_cast<std::size_t>(i)](0, 0) / s;
          if (gradient) (*gradient)[i] -= problem.mu * yi;
          if (hessian)
            for (int j : active) {
              if (j > i) break;
              const double h = problem.mu * yi * cone.terms[static_cast<std::size_t>(j)](0, 0) / s;
              (*hessian)(i, j) += h;
              if (j != i) (*hessian)(j, i) += h;
            }
        }
        continue;
      }
      llt_.compute(g);
      if (llt_.info() != Eigen::Success) return false;
      const auto l = llt_.matrixL();
      double log_det = 0;
      for (Eigen::Index i = 0; i < g.rows(); ++i) {
        const double d = llt_.matrixLLT()(i, i);
        if (!(d > 0)) return false;
        log_det += 2 * std::log(d);
      }
      f -= problem.mu * log_det;
      if (!derivatives) continue;
      // Yᵢ = L⁻¹ Gᵢ L⁻ᵀ: tr(G⁻¹Gᵢ) = tr(Yᵢ), tr(G⁻¹GᵢG⁻¹Gⱼ) = ⟨Yᵢ, Yⱼ⟩.
      std::vector<Eigen::MatrixXd>& y = y_[c];
      for (std::size_t a = 0; a < active.size(); ++a) {
        t_ = l.solve(cone.terms[static_cast<std::size_t>(active[a])]);
        y[a] = l.solve(t_.transpose()).transpose();
      }
      for (std::size_t a = 0; a < active.size(); ++a) {
        const int i = active[a];
        if (gradient) (*gradient)[i] -= problem.mu * y[a].trace();
        if (hessian)
          for (std::size_t b = 0; b <= a; ++b) {
            const int j = active[b];
            const double h = problem.mu * (y[a].cwiseProduct(y[b])).sum();
            (*hessian)(i, j) += h;
            if (j != i) (*hessian)(j, i) += h;
          }
      }
    }
    if (value) *value = f;
    return std::isfinite(f);
  }

 private:
  const BarrierProblem* problem_ = nullptr;
  std::vector<std::vector<int>> active_;
  std::vector<std::vector<Eigen::MatrixXd>> y_;
  std::vector<Eigen::MatrixXd> g_;
  Eigen::MatrixXd t_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

// √(gᵀH⁻¹g/μ): the Newton decrement of the barrier objective on the self-concordant scale
// (the objective is μ·barrier + cᵀz); +∞ if H is not positive definite.
double ScaledDecrement(const Eigen::VectorXd& gradient, const Eigen::MatrixXd& hessian, double mu) {
  Eigen::LDLT<Eigen::MatrixXd> ldlt(hessian);
  if (ldlt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const double decrement2 = gradient.dot(ldlt.solve(gradient));
  return std::sqrt(std::max(0.0, decrement2)) / std::sqrt(mu);
}

}  // namespace

bool EvaluateBarrier(const BarrierProblem& problem, const Eigen::VectorXd& z, double* value, Eigen::VectorXd* gradient,
                     Eigen::MatrixXd* hessian) {
  BarrierEvaluator evaluator;
  evaluator.Reset(problem);
  return evaluator.Evaluate(z, value, gradient, hessian);
}

namespace {

using Ipopt::Index;
using Ipopt::Number;

// Scaled Newton decrement δ below which an iterate counts as the barrier minimiser: the
// barrier-value suboptimality is then about μδ²/2 ≤ 5e-7 μ, and the central-path gap bounds
// hold up to a factor 1 + δ (self-concordance).
constexpr double kNewtonDecrementTolerance = 1e-3;

// One TNLP per problem size, reused by every solve of that size (Ipopt's ReOptimizeTNLP keeps
// the algorithm objects and MUMPS' symbolic analysis). It stops Ipopt itself, from the
// intermediate callback, once the scaled Newton decrement at the current iterate is below the
// problem's `stop_decrement`, or below kNewtonDecrementTolerance and no longer falling
// quadratically (rounding then dominates the Newton step).
class BarrierTnlp : public Ipopt::TNLP {
 public:
  explicit BarrierTnlp(int n) : n_(n) {}

  void Reset(const BarrierProblem& problem, const Eigen::VectorXd& z0) {
    problem_ = &problem;
    evaluator_.Reset(problem);
    z0_ = z0;
    have_value_ = have_derivatives_ = false;
    stopped_ = false;
    previous_decrement_ = std::numeric_limits<double>::infinity();
    status_ = Ipopt::INTERNAL_ERROR;
    z_final_.resize(0);
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = n_ * (n_ + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index, Number*, Number*) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = -2e19;  // below nlp_lower_bound_inf: free variables
      x_u[i] = 2e19;
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (!init_x) return false;
    for (Index i = 0; i < n; ++i) x[i] = z0_[i];
    return true;
  }
  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    Eigen::Map<const Eigen::VectorXd> z(x, n);
    if (!(have_value_ && z == value_z_)) {
      value_z_ = z;
      have_value_ = true;
      value_ok_ = evaluator_.Evaluate(value_z_, &value_, nullptr, nullptr);
    }
    obj_value = value_;
    return value_ok_;
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    if (!Derivatives(Eigen::Map<const Eigen::VectorXd>(x, n))) return false;
    for (Index i = 0; i < n; ++i) grad_f[i] = gradient_[i];
    return true;
  }
  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override { return true; }
  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index, const Number*, bool, Index, Index* i_row,
              Index* j_col, Number* values) override {
    if (values == nullptr) {
      Index k = 0;
      for (Index i = 0; i < n; ++i)
        for (Index j = 0; j <= i; ++j) i_row[k] = i, j_col[k] = j, ++k;
      return true;
    }
    if (!Derivatives(Eigen::Map<const Eigen::VectorXd>(x, n))) return false;
    Index k = 0;
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * hessian_(i, j);
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number, Number, Number,
                             Number, Index, const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (ip_data == nullptr || !IsValid(ip_data->curr())) return true;
    const auto* x = dynamic_cast<const Ipopt::DenseVector*>(GetRawPtr(ip_data->curr()->x()));
    if (x == nullptr || x->Dim() != n_) return true;
    const Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(x->ExpandedValues(), n_);
    if (!Derivatives(z)) return true;
    const double decrement = ScaledDecrement(gradient_, hessian_, problem_->mu);
    const bool stalled = decrement < kNewtonDecrementTolerance && decrement > 0.1 * previous_decrement_;
    previous_decrement_ = decrement;
    if (decrement <= problem_->stop_decrement || stalled) {
      stopped_ = true;
      z_stop_ = z;
      return false;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    z_final_ = Eigen::Map<const Eigen::VectorXd>(x, n);
  }

  bool stopped() const { return stopped_; }
  /// The iterate Ipopt ended on (the callback's when it stopped Ipopt).
  const Eigen::VectorXd& z_final() const { return stopped_ ? z_stop_ : z_final_; }
  BarrierEvaluator& evaluator() { return evaluator_; }

 private:
  bool Derivatives(const Eigen::VectorXd& z) {
    if (have_derivatives_ && z == derivatives_z_) return derivatives_ok_;
    derivatives_z_ = z;
    have_derivatives_ = true;
    derivatives_ok_ = evaluator_.Evaluate(derivatives_z_, &derivatives_value_, &gradient_, &hessian_);
    return derivatives_ok_;
  }

  const int n_;
  const BarrierProblem* problem_ = nullptr;
  BarrierEvaluator evaluator_;
  Eigen::VectorXd z0_;
  Eigen::VectorXd value_z_, derivatives_z_;
  bool have_value_ = false, value_ok_ = false;
  bool have_derivatives_ = false, derivatives_ok_ = false;
  double value_ = 0, derivatives_value_ = 0;
  Eigen::VectorXd gradient_;
  Eigen::MatrixXd hessian_;
  bool stopped_ = false;
  double previous_decrement_ = std::numeric_limits<double>::infinity();
  Eigen::VectorXd z_stop_;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
  Eigen::VectorXd z_final_;
};

const char* StatusName(Ipopt::ApplicationReturnStatus s) {
  static constexpr std::pair<Ipopt::ApplicationReturnStatus, const char*> kNames[] = {
      {Ipopt::Solve_Succeeded, "Solve_Succeeded"},
      {Ipopt::Solved_To_Acceptable_Level, "Solved_To_Acceptable_Level"},
      {Ipopt::Infeasible_Problem_Detected, "Infeasible_Problem_Detected"},
      {Ipopt::Search_Direction_Becomes_Too_Small, "Search_Direction_Becomes_Too_Small"},
      {Ipopt::Diverging_Iterates, "Diverging_Iterates"},
      {Ipopt::User_Requested_Stop, "User_Requested_Stop"},
      {Ipopt::Maximum_Iterations_Exceeded, "Maximum_Iterations_Exceeded"},
      {Ipopt::Restoration_Failed, "Restoration_Failed"},
      {Ipopt::Error_In_Step_Computation, "Error_In_Step_Computation"},
      {Ipopt::Invalid_Number_Detected, "Invalid_Number_Detected"}};
  for (const auto& [status, name] : kNames)
    if (status == s) return name;
  return "Ipopt_Error";
}

}  // namespace

// One Ipopt application and one TNLP per problem size: after the first solve of a size,
// ReOptimizeTNLP reuses the algorithm objects (no rebuild of the strategies, no new MUMPS
// instance) and the solve costs only its iterations.
struct BarrierSolver::Impl {
  struct Slot {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
    Ipopt::SmartPtr<BarrierTnlp> tnlp;
    bool solved = false;
  };
  std::map<int, Slot> slots;

  Slot& For(int n) {
    Slot& slot = slots[n];
    if (IsNull(slot.app)) {
      slot.app = IpoptApplicationFactory();
      auto& options = *slot.app->Options();
      options.SetIntegerValue("print_level", 0);
      options.SetStringValue("sb", "yes");
      options.SetStringValue("hessian_approximation", "exact");
      options.SetStringValue("nlp_scaling_method", "none");
      // The intermediate callback stops Ipopt on the scale-free Newton decrement. Ipopt's own
      // tests are absolute in the gradient, which at small μ is tiny long before the iterate is
      // centred: its tolerance is set below any gradient met here, and its "acceptable"
      // termination is off.
      options.SetNumericValue("tol", 1e-14);
      options.SetIntegerValue("acceptable_iter", 0);
      options.SetIntegerValue("max_iter", 100);
      options.SetStringValue("mu_strategy", "monotone");
      // One linear solve per iteration: Ipopt still refines when the residual is too large
      // (max_refinement_steps, residual_ratio_max keep their defaults).
      options.SetIntegerValue("min_refinement_steps", 0);
      // No options file: an ipopt.opt in the working directory must not change the solves.
      slot.app->Initialize(std::string());
      slot.tnlp = new BarrierTnlp(n);
    }
    return slot;
  }
};

BarrierSolver::BarrierSolver() : impl_(std::make_unique<Impl>()) {}

BarrierSolver::~BarrierSolver() = default;

BarrierResult BarrierSolver::Minimize(const BarrierProblem& problem, const Eigen::VectorXd& z0) {
  BarrierResult result;
  result.z = z0;
  Impl::Slot& slot = impl_->For(problem.NumVariables());
  BarrierTnlp& tnlp = *slot.tnlp;
  tnlp.Reset(problem, z0);
  const Ipopt::SmartPtr<Ipopt::TNLP> nlp(GetRawPtr(slot.tnlp));
  const Ipopt::ApplicationReturnStatus status =
      slot.solved ? slot.app->ReOptimizeTNLP(nlp) : slot.app->OptimizeTNLP(nlp);
  slot.solved = true;
  result.ipopt_status = StatusName(status);
  Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = slot.app->Statistics();
  if (IsValid(stats)) result.iterations = stats->IterationCount();
  // Keep the final iterate only if it lies in the domain (it always should: Ipopt never
  // accepts a point whose evaluation failed).
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;
  double value = 0;
  BarrierEvaluator& evaluator = tnlp.evaluator();
  if (tnlp.z_final().size() == z0.size() && evaluator.Evaluate(tnlp.z_final(), &value, &gradient, &hessian)) {
    result.z = tnlp.z_final();
  } else {
    evaluator.Evaluate(z0, &value, &gradient, &hessian);
  }
  result.objective = value;
  // The decrement is measured against μ: the objective is μ·(barrier) + cᵀz, whose Newton
  // decrement relative to the self-concordant scale is δ/√μ.
  const double scaled = ScaledDecrement(gradient, hessian, problem.mu);
  result.newton_decrement = scaled * std::sqrt(problem.mu);
  // Ipopt's own tolerances are absolute in the gradient; the decrement is the scale-free
  // test of centrality that the path-following bounds rely on, so it decides.
  result.converged = std::isfinite(scaled) && scaled < kNewtonDecrementTolerance;
  return result;
}

}  // namespace almmpc
