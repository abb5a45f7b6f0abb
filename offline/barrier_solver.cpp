#include "offline/barrier_solver.h"

#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Cholesky>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>

namespace almmpc {

bool EvaluateBarrier(const BarrierProblem& problem, const Eigen::VectorXd& z, double* value, Eigen::VectorXd* gradient,
                     Eigen::MatrixXd* hessian) {
  const int n = problem.NumVariables();
  if (!z.allFinite()) return false;
  double f = problem.linear.dot(z);
  if (gradient) *gradient = problem.linear;
  if (hessian) hessian->setZero(n, n);
  std::vector<Eigen::MatrixXd> y(static_cast<std::size_t>(n));
  for (const AffineMatrix& cone : problem.cones) {
    const Eigen::MatrixXd g = cone.Evaluate(z);
    Eigen::LLT<Eigen::MatrixXd> llt(g);
    if (llt.info() != Eigen::Success) return false;
    const Eigen::MatrixXd& l = llt.matrixL();
    double log_det = 0;
    for (Eigen::Index i = 0; i < l.rows(); ++i) {
      if (!(l(i, i) > 0)) return false;
      log_det += 2 * std::log(l(i, i));
    }
    f -= problem.mu * log_det;
    if (!gradient && !hessian) continue;
    // Yᵢ = L⁻¹ Gᵢ L⁻ᵀ: tr(G⁻¹Gᵢ) = tr(Yᵢ), tr(G⁻¹GᵢG⁻¹Gⱼ) = ⟨Yᵢ, Yⱼ⟩.
    for (int i = 0; i < n; ++i) {
      const Eigen::MatrixXd& gi = cone.terms[static_cast<std::size_t>(i)];
      if (gi.isZero(0)) {
        y[static_cast<std::size_t>(i)].resize(0, 0);
        continue;
      }
      Eigen::MatrixXd t = llt.matrixL().solve(gi);
      y[static_cast<std::size_t>(i)] = llt.matrixL().solve(t.transpose()).transpose();
    }
    for (int i = 0; i < n; ++i) {
      const auto& yi = y[static_cast<std::size_t>(i)];
      if (yi.size() == 0) continue;
      if (gradient) (*gradient)[i] -= problem.mu * yi.trace();
      if (hessian) {
        for (int j = 0; j <= i; ++j) {
          const auto& yj = y[static_cast<std::size_t>(j)];
          if (yj.size() == 0) continue;
          const double h = problem.mu * (yi.cwiseProduct(yj)).sum();
          (*hessian)(i, j) += h;
          if (j != i) (*hessian)(j, i) += h;
        }
      }
    }
  }
  if (value) *value = f;
  return std::isfinite(f);
}

namespace {

using Ipopt::Index;
using Ipopt::Number;

class BarrierTnlp : public Ipopt::TNLP {
 public:
  BarrierTnlp(const BarrierProblem& problem, const Eigen::VectorXd& z0) : problem_(problem), z0_(z0) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = problem_.NumVariables();
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = n * (n + 1) / 2;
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
    if (!Update(n, x)) return false;
    obj_value = value_;
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    if (!Update(n, x)) return false;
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
    if (!Update(n, x)) return false;
    Index k = 0;
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * hessian_(i, j);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    z_final_ = Eigen::Map<const Eigen::VectorXd>(x, n);
  }

  Ipopt::SolverReturn status() const { return status_; }
  const Eigen::VectorXd& z_final() const { return z_final_; }

 private:
  bool Update(Index n, const Number* x) {
    Eigen::Map<const Eigen::VectorXd> z(x, n);
    if (have_ && z == z_) return ok_;
    z_ = z;
    have_ = true;
    ok_ = EvaluateBarrier(problem_, z_, &value_, &gradient_, &hessian_);
    return ok_;
  }

  const BarrierProblem& problem_;
  Eigen::VectorXd z0_;
  Eigen::VectorXd z_;
  bool have_ = false;
  bool ok_ = false;
  double value_ = 0;
  Eigen::VectorXd gradient_;
  Eigen::MatrixXd hessian_;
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
      {Ipopt::Maximum_Iterations_Exceeded, "Maximum_Iterations_Exceeded"},
      {Ipopt::Restoration_Failed, "Restoration_Failed"},
      {Ipopt::Error_In_Step_Computation, "Error_In_Step_Computation"},
      {Ipopt::Invalid_Number_Detected, "Invalid_Number_Detected"}};
  for (const auto& [status, name] : kNames)
    if (status == s) return name;
  return "Ipopt_Error";
}

// Scaled Newton decrement δ below which an iterate counts as the barrier minimiser: the
// barrier-value suboptimality is then about μδ²/2 ≤ 5e-7 μ, and the central-path gap bounds
// hold up to a factor 1 + δ (self-concordance).
constexpr double kNewtonDecrementTolerance = 1e-3;

}  // namespace

struct BarrierSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
};

BarrierSolver::BarrierSolver() : impl_(std::make_unique<Impl>()) {
  impl_->app = IpoptApplicationFactory();
  auto& options = *impl_->app->Options();
  options.SetIntegerValue("print_level", 0);
  options.SetStringValue("sb", "yes");
  options.SetStringValue("hessian_approximation", "exact");
  options.SetStringValue("nlp_scaling_method", "none");
  options.SetNumericValue("tol", 1e-9);
  options.SetNumericValue("acceptable_tol", 1e-6);
  options.SetIntegerValue("acceptable_iter", 2);
  options.SetIntegerValue("max_iter", 100);
  options.SetStringValue("mu_strategy", "monotone");
  impl_->app->Initialize();
}

BarrierSolver::~BarrierSolver() = default;

BarrierResult BarrierSolver::Minimize(const BarrierProblem& problem, const Eigen::VectorXd& z0) {
  BarrierResult result;
  result.z = z0;
  Ipopt::SmartPtr<BarrierTnlp> tnlp = new BarrierTnlp(problem, z0);
  const Ipopt::ApplicationReturnStatus status = impl_->app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(tnlp)));
  result.ipopt_status = StatusName(status);
  Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = impl_->app->Statistics();
  if (IsValid(stats)) result.iterations = stats->IterationCount();
  // Keep the final iterate only if it lies in the domain (it always should: Ipopt never
  // accepts a point whose evaluation failed).
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;
  double value = 0;
  if (tnlp->z_final().size() == z0.size() && EvaluateBarrier(problem, tnlp->z_final(), &value, &gradient, &hessian)) {
    result.z = tnlp->z_final();
  } else {
    EvaluateBarrier(problem, z0, &value, &gradient, &hessian);
  }
  result.objective = value;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(hessian);
  const double decrement2 = gradient.dot(ldlt.solve(gradient));
  result.newton_decrement = std::sqrt(std::max(0.0, decrement2));
  // The decrement is measured against μ: the objective is μ·(barrier) + cᵀz, whose Newton
  // decrement relative to the self-concordant scale is δ/√μ.
  const double scaled = result.newton_decrement / std::sqrt(problem.mu);
  // Ipopt's own tolerances are absolute in the gradient; the decrement is the scale-free
  // test of centrality that the path-following bounds rely on, so it decides.
  result.converged = std::isfinite(scaled) && scaled < kNewtonDecrementTolerance;
  return result;
}

}  // namespace almmpc
