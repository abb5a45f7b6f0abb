#include "offline/lmi/lmi_solver.h"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "online/enum_names.h"

namespace almmpc {
namespace {

// Barrier weight reduction per stage of the max-margin path (phase I included). Each stage
// starts from the tangent prediction of the next centre (Predict), so a long step costs few
// Ipopt iterations: 0.02 takes fewer iterations in all than 0.1 or 0.05 on Example 1.
constexpr double kMuFactor = 0.02;
// The min-alpha path keeps its step (its inner problems stall near their optimum).
constexpr double kLinearPathMuFactor = 0.1;
// Scaled Newton decrement at which a max-margin stage stops centring: below the acceptance
// threshold 1e-3 of BarrierSolver, where the gap bound 2·degree·μ holds with room.
constexpr double kPathStopDecrement = 5e-4;

// The affine function −M(x) − margin·I (≻ 0 is the certified feasible set).
AffineMatrix NegatedLmi(const LmiProblem& p, double margin) {
  AffineMatrix g;
  g.constant = -p.lmi.constant - margin * Eigen::MatrixXd::Identity(kLmiSize, kLmiSize);
  for (const auto& term : p.lmi.terms) g.terms.push_back(-term);
  return g;
}

std::vector<AffineMatrix> ScalarCones(const LmiProblem& p, int extra_variables) {
  std::vector<AffineMatrix> cones;
  for (const auto& [offset, coefficients] : p.scalar_bounds) {
    AffineMatrix g;
    g.constant = Eigen::MatrixXd::Constant(1, 1, offset);
    for (Eigen::Index i = 0; i < coefficients.size(); ++i)
      g.terms.push_back(Eigen::MatrixXd::Constant(1, 1, coefficients[i]));
    for (int i = 0; i < extra_variables; ++i) g.terms.push_back(Eigen::MatrixXd::Zero(1, 1));
    cones.push_back(std::move(g));
  }
  return cones;
}

int BarrierDegree(const BarrierProblem& b) {
  int degree = 0;
  for (const auto& cone : b.cones) degree += static_cast<int>(cone.constant.rows());
  return degree;
}

double MaxEig(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

// A point that satisfies the scalar bounds strictly and the W̄ ≤ Q₁⁻¹ block with room.
Eigen::VectorXd DefaultStart(const LmiProblem& p) {
  LmiVariables v;
  v.Wbar = 0.5 * Eigen::Vector3d(1 / p.params.q1[0], 1 / p.params.q1[1], 1 / p.params.q1[2]).asDiagonal();
  v.Sbar.setZero();
  v.m = 1;
  v.nu = 0.5 * p.params.NuBoundPerM();
  return PackLmiVariables(v, p.multiplier);
}

bool StrictlyFeasible(const LmiProblem& p, const Eigen::VectorXd& x, double margin) {
  BarrierProblem b;
  b.linear = Eigen::VectorXd::Zero(x.size());
  b.cones = ScalarCones(p, 0);
  b.cones.push_back(NegatedLmi(p, margin));
  double value;
  return EvaluateBarrier(b, x, &value, nullptr, nullptr);
}

// Moves the centre z(μ) of `b` towards z(σμ) along the central path's tangent: with the
// objective's gradient g and Hessian H at z (g = 0 at the exact centre), dz/dμ = −H⁻¹(g − c)/μ,
// so the first-order prediction is z + (1 − σ) H⁻¹(g − c). The step is halved until the point
// stays strictly inside the domain (z is kept if none does); Ipopt then centres from there.
void Predict(const BarrierProblem& b, double sigma, Eigen::VectorXd* z) {
  double value = 0;
  Eigen::VectorXd g;
  Eigen::MatrixXd h;
  if (!EvaluateBarrier(b, *z, &value, &g, &h)) return;
  const Eigen::LLT<Eigen::MatrixXd> llt(h);
  if (llt.info() != Eigen::Success) return;
  const Eigen::VectorXd step = (1 - sigma) * llt.solve(g - b.linear);
  if (!step.allFinite()) return;
  for (double alpha = 1; alpha > 1e-3; alpha *= 0.5) {
    const Eigen::VectorXd trial = *z + alpha * step;
    if (EvaluateBarrier(b, trial, &value, nullptr, nullptr)) {
      *z = trial;
      return;
    }
  }
}

struct PathResult {
  Eigen::VectorXd x;
  double t = 0;
  bool proved_infeasible = false;
  bool converged = false;
};

// min t s.t. tI − M(x) ≻ 0 and the scalar bounds, by a barrier path from x0. `phase_one`:
// return as soon as a well-centred iterate has λ_max(M(x)) < −margin with a gap that cannot
// undo it (a strictly feasible start for the other objectives); otherwise run to
// options.relative_gap. Ipopt iterations and stages are added to `stats`.
PathResult MaxMarginPath(const LmiProblem& p, const Eigen::VectorXd& x0, const LmiOptions& options,
                         BarrierSolver& solver, bool phase_one, LmiSolution* stats) {
  const int n = p.NumVariables();
  BarrierProblem b;
  b.linear = Eigen::VectorXd::Zero(n + 1);
  b.linear[n] = 1;
  b.cones = ScalarCones(p, 1);
  AffineMatrix cone;
  cone.constant = -p.lmi.constant;
  for (const auto& term : p.lmi.terms) cone.terms.push_back(-term);
  cone.terms.push_back(Eigen::MatrixXd::Identity(kLmiSize, kLmiSize));
  b.cones.push_back(std::move(cone));
  const int degree = BarrierDegree(b);

  Eigen::VectorXd z(n + 1);
  z.head(n) = x0;
  const double eig0 = MaxEig(p.lmi.Evaluate(x0));
  // Start t a distance s₀ above λ_max(M(x₀)) with μ₀ = s₀/degree. A start that already
  // satisfies the LMI (a warm start) begins at its own scale |λ_max|, and so does phase I, which
  // only has to reach λ_max < −margin; the full path from an infeasible start begins at
  // max(1, λ_max), which takes fewer Ipopt iterations in all on Example 1.
  const double s0 = eig0 < 0 ? std::max(std::abs(eig0), 1e-12) : phase_one ? std::max(eig0, 1e-2) : std::max(1.0, eig0);
  z[n] = eig0 + s0;
  b.mu = s0 / degree;
  b.stop_decrement = kPathStopDecrement;
  PathResult out;
  double achieved_gap = std::numeric_limits<double>::infinity();  // of the last centred stage
  for (int stage = 0; stage < options.max_stages; ++stage) {
    const BarrierResult r = solver.Minimize(b, z);
    stats->iterations += r.iterations;
    stats->stages += 1;
    stats->newton_decrement = r.newton_decrement;
    z = r.z;  // always strictly inside the domain, centred or not
    const double t = z[n];
    out.x = z.head(n);
    out.t = MaxEig(p.lmi.Evaluate(out.x));
    if (!r.converged) {
      // At very small μ Ipopt cannot centre any further (its tolerances are absolute): keep
      // what the last centred stage guaranteed if it is within kLmiAcceptableRelativeGap.
      out.converged = achieved_gap <= kLmiAcceptableRelativeGap * std::max(std::abs(t), 1e-300);
      return out;
    }
    const double gap = 2.0 * degree * b.mu;  // ≥ t(μ) − t* near the central path
    achieved_gap = gap;
    // Any strictly feasible point starts the analytic center: its solve is certified itself.
    if (phase_one && out.t < -options.margin && StrictlyFeasible(p, out.x, options.margin)) {
      out.converged = true;
      return out;
    }
    // t* ≥ t − gap > −margin: no certified point exists. Keep following the path so that the
    // reported best margin is the optimum, not just a bound.
    if (t - gap > -options.margin) out.proved_infeasible = true;
    if (gap <= options.relative_gap * std::max(std::abs(t), 1e-300)) {
      out.converged = true;
      return out;
    }
    Predict(b, kMuFactor, &z);
    b.mu *= kMuFactor;
  }
  return out;
}

// Analytic center of {x : −M(x) − margin I ≻ 0, W̄ ≻ 0, scalar bounds}.
BarrierResult AnalyticCenter(const LmiProblem& p, const Eigen::VectorXd& x0, double margin, BarrierSolver& solver,
                             LmiSolution* stats) {
  BarrierProblem b;
  b.linear = Eigen::VectorXd::Zero(p.NumVariables());
  b.cones = ScalarCones(p, 0);
  b.cones.push_back(NegatedLmi(p, margin));
  b.cones.push_back(p.wbar);
  b.mu = 1;
  const BarrierResult r = solver.Minimize(b, x0);
  stats->iterations += r.iterations;
  stats->stages += 1;
  stats->newton_decrement = r.newton_decrement;
  return r;
}

// min cᵀx over {−M(x) − margin I ≻ 0, scalar bounds} by a barrier path from x0.
bool LinearObjectivePath(const LmiProblem& p, const Eigen::VectorXd& c, const Eigen::VectorXd& x0,
                         const LmiOptions& options, double relative_gap, BarrierSolver& solver, LmiSolution* stats,
                         Eigen::VectorXd* x) {
  BarrierProblem b;
  // Unit-scale objective: Ipopt's tolerances are absolute in the gradient.
  b.linear = c / c.cwiseAbs().maxCoeff();
  b.cones = ScalarCones(p, 0);
  b.cones.push_back(NegatedLmi(p, options.margin));
  const int degree = BarrierDegree(b);
  *x = x0;
  // Scale of the objective: Σ|cᵢxᵢ| stays away from 0 even where cᵀx → 0 (Dinkelbach).
  auto scale = [&](const Eigen::VectorXd& v) { return std::max(b.linear.cwiseAbs().dot(v.cwiseAbs()), 1e-300); };
  b.mu = scale(x0) / degree;
  for (int stage = 0; stage < options.max_stages; ++stage) {
    const BarrierResult r = solver.Minimize(b, *x);
    stats->iterations += r.iterations;
    stats->stages += 1;
    stats->newton_decrement = r.newton_decrement;
    *x = r.z;
    if (!r.converged) return false;
    if (degree * b.mu <= relative_gap * scale(*x)) return true;
    b.mu *= kLinearPathMuFactor;
  }
  return false;
}

// min α_u from the analytic centre x (kMinAlpha), into x. nullptr when the path converged, else why not.
const char* MinimizeAlphaU(const LmiProblem& problem, const LmiOptions& options, BarrierSolver& solver, LmiSolution* s,
                           Eigen::VectorXd* x) {
  const int n = problem.NumVariables();
  const int nu = 12;
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  c[nu] = 1;
  if (problem.multiplier == Multiplier::kIdentity) {
    const Eigen::VectorXd start = *x;
    return LinearObjectivePath(problem, c, start, options, options.relative_gap, solver, s, x)
               ? nullptr
               : "min-alpha path did not converge";
  }
  // α_u ∝ ν′/m is linear-fractional: Dinkelbach's method, min ν′ − a·m with a updated
  // to the ratio at the minimiser, converges to min ν′/m (superlinearly). The inner
  // problems are ill-conditioned near their optimum (Ipopt stalls below a relative gap
  // of about 1e-7 there), so they are solved to kDinkelbachGap; the outer ratio is then
  // accurate to about the same relative size.
  constexpr double kDinkelbachGap = 1e-7;
  const Eigen::VectorXd start = *x;
  double ratio = (*x)[nu] / (*x)[13];
  for (int k = 0; k < 30; ++k) {
    c[13] = -ratio;
    Eigen::VectorXd xk;
    if (!LinearObjectivePath(problem, c, start, options, kDinkelbachGap, solver, s, &xk)) break;
    *x = xk;
    const double next = xk[nu] / xk[13];
    const bool done = std::abs(next - ratio) <= 1e-9 * ratio;
    ratio = next;
    if (done) return nullptr;
  }
  return "min-alpha (Dinkelbach) did not converge";
}

// The solution at x and its status: feasible only when the certificate holds (max_eig ≤ −margin,
// the scalar bound, 0 < α_u < 1) and the solve converged.
void CertifySolution(const LmiProblem& problem, const LmiOptions& options, const Eigen::VectorXd& x,
                     bool solve_converged, LmiSolution* s) {
  s->variables = UnpackLmiVariables(x, problem.multiplier);
  s->max_eig = LmiMaxEigenvalue(problem.params, problem.op, s->variables);
  s->alpha_u = s->variables.AlphaU(problem.params);
  if (options.objective == LmiObjective::kMinAlpha) s->objective_value = s->alpha_u;
  s->tau = s->variables.Tau();
  const bool certified = s->max_eig <= -options.margin && ScalarBoundSlack(problem.params, s->variables) > 0 &&
                         s->alpha_u > 0 && s->alpha_u < 1;
  if (certified && solve_converged) {
    s->status = LmiStatus::kFeasible;
    s->W = s->variables.W();
    s->K = s->variables.K();
  } else if (options.objective == LmiObjective::kMaxMargin && s->max_eig > -options.margin) {
    s->status = LmiStatus::kInfeasible;
    if (s->detail.empty()) s->detail = "max-margin optimum is above -margin";
  } else {
    s->status = LmiStatus::kFailed;
    if (s->detail.empty()) s->detail = "solution failed its certificate";
  }
}

}  // namespace

std::string ToString(LmiStatus status) {
  static constexpr std::array<const char*, 3> kNames{"feasible", "infeasible", "failed"};
  static_assert(NamesEveryValue(kNames, LmiStatus::kFailed));
  return EnumName(status, kNames);
}

Eigen::Matrix3d HeadingRotation(double angle_rad) {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  rotation(0, 0) = std::cos(angle_rad);
  rotation(0, 1) = -std::sin(angle_rad);
  rotation(1, 0) = std::sin(angle_rad);
  rotation(1, 1) = std::cos(angle_rad);
  return rotation;
}

LmiVariables RotateLmiVariables(const LmiVariables& v, double angle_rad) {
  const Eigen::Matrix3d rotation = HeadingRotation(angle_rad);
  LmiVariables out = v;
  out.Wbar = rotation * v.Wbar * rotation.transpose();
  out.Wbar = 0.5 * (out.Wbar + out.Wbar.transpose()).eval();
  out.Sbar = v.Sbar * rotation.transpose();
  return out;
}

LmiSolution SolveLmi(const LmiProblem& problem, const LmiOptions& options, BarrierSolver& solver,
                     const LmiVariables* warm_start) {
  const auto start_time = std::chrono::steady_clock::now();
  LmiSolution s;
  Eigen::VectorXd x;
  bool have_point = false;
  if (warm_start) {
    x = PackLmiVariables(*warm_start, problem.multiplier);
    if (StrictlyFeasible(problem, x, options.margin)) {
      have_point = true;
      s.warm_started = true;
    }
  }
  // A warm start that is not strictly feasible here still starts phase I close to the set.
  const Eigen::VectorXd x0 =
      warm_start && (have_point || ScalarBoundSlack(problem.params, *warm_start) > 0) ? x : DefaultStart(problem);
  // Whether the objective's solve ran to completion: a point that passes the certificate but
  // whose solve stopped early is not reported feasible (it is not the requested solution).
  bool solve_converged = true;
  auto not_converged = [&](std::string why) {
    solve_converged = false;
    s.detail = std::move(why);
  };
  if (options.objective == LmiObjective::kMaxMargin) {
    const PathResult path = MaxMarginPath(problem, x0, options, solver, false, &s);
    x = path.x;
    s.objective_value = path.t;
    if (!path.converged && !path.proved_infeasible) not_converged("max-margin path did not converge");
    have_point = true;
  } else {
    if (!have_point) {
      const PathResult phase_one = MaxMarginPath(problem, x0, options, solver, true, &s);
      x = phase_one.x;
      if (phase_one.proved_infeasible || !phase_one.converged) {
        s.variables = UnpackLmiVariables(x, problem.multiplier);
        s.max_eig = LmiMaxEigenvalue(problem.params, problem.op, s.variables);
        s.status = phase_one.proved_infeasible ? LmiStatus::kInfeasible : LmiStatus::kFailed;
        s.detail = phase_one.proved_infeasible
                       ? "phase I proves no point with max_eig <= -margin exists (optimal max_eig shown)"
                       : "phase I did not converge";
        s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
        return s;
      }
    }
    const BarrierResult center = AnalyticCenter(problem, x, options.margin, solver, &s);
    x = center.z;
    s.objective_value = center.objective;
    if (!center.converged)
      not_converged("analytic center: Ipopt " + center.ipopt_status + ", Newton decrement too large");
    if (options.objective == LmiObjective::kMinAlpha && center.converged) {
      if (const char* why = MinimizeAlphaU(problem, options, solver, &s, &x)) not_converged(why);
    }
  }
  CertifySolution(problem, options, x, solve_converged, &s);
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return s;
}

}  // namespace almmpc
