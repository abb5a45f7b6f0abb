// almmpc — an independent SDP backend (CSDP, Debian libsdp) for cross-checking the Ipopt
// barrier solver on LMI (19). Test and benchmark use only: tables are solved with Ipopt.
//
// Both problems are written in CSDP's dual form
//   minimise aᵀy  subject to  Σᵢ yᵢ Aᵢ − C ⪰ 0,
// with one dense 16×16 block for the LMI (Aᵢ = −Mᵢ) and one diagonal (LP) block for the
// problem's scalar bounds gⱼ(x) = offset + cᵀx ≥ 0 (the closure of the strict bounds).
#pragma once

#include <string>

#include <Eigen/Core>

#include "offline/lmi/lmi_problem.h"

namespace almmpc {

/// CSDP's own tolerances and the bisection tolerance of the scalar min-alpha problem.
struct CsdpOptions {
  /// CSDP stops when the relative gap tr(XZ)/(1+|pobj|+|dobj|) is below objtol and the
  /// relative primal/dual infeasibilities are below axtol/atytol. The max-margin optimum of
  /// Example 1 is ~1e-4 while the denominator is ≥ 1, so CSDP's default 1e-8 would leave a
  /// relative error of ~1e-4 on t: the objective is also rescaled (see SolveMaxMarginCsdp).
  double objtol = 1e-10;
  double axtol = 1e-10;
  double atytol = 1e-10;
  int maxiter = 200;
  /// Scalar min-alpha: bisection stops when (hi − lo) ≤ bisection_relative_tol · hi.
  double bisection_relative_tol = 1e-9;
  int max_bisection_steps = 80;
};

struct CsdpResult {
  /// CSDP's return code of the (last) sdp() call: 0 solved, 1 primal infeasible, 2 dual
  /// infeasible, 3 solved to reduced accuracy, ≥ 4 failure (see CSDP's documentation).
  /// −1: not called. For the bisection: the worst (largest) code seen, 0/3 being usable.
  int return_code = -1;
  bool ok = false;  ///< every sdp() call returned 0 or 3 and `x` is meaningful.
  /// max-margin: t = λ_max(M(x)) at CSDP's x (Eigen; an upper bound of the optimum);
  /// min-alpha: α_u = Δ_u² ν′/(m M_u²) at CSDP's x.
  double value = 0;
  double t = 0;                 ///< max-margin: CSDP's y_t (its dual objective, descaled).
  double primal_objective = 0;  ///< CSDP's tr(CX), descaled (a lower bound of the optimum).
  double dual_objective = 0;    ///< CSDP's aᵀy, descaled.
  /// Scalar min-alpha bisection: the bracket [lower_bound, value] of the infimum of α_u:
  /// `value` is attained by a point with λ_max(M(x)) ≤ −margin (checked with Eigen),
  /// `lower_bound` was proved infeasible by CSDP (max-margin subproblem t* > −margin).
  double lower_bound = 0;
  Eigen::VectorXd x;        ///< decision vector, LmiProblem's layout (PackLmiVariables).
  double max_eig = 0;       ///< λ_max(M(x)), Eigen.
  int sdp_solves = 0;       ///< number of CSDP calls (1, or the bisection's count).
  double solve_time_s = 0;  ///< wall time of the whole call (data setup and CSDP).
  std::string detail;
};

/// min t s.t. M(x) ⪯ t I and gⱼ(x) ≥ 0. y = (x, t).
CsdpResult SolveMaxMarginCsdp(const LmiProblem& problem, const CsdpOptions& options = {});

/// min α_u s.t. M(x) ⪯ −margin I and gⱼ(x) ≥ 0.
/// identity multiplier: α_u = Δ²ν/M² is linear, one SDP: min ν.
/// scalar multiplier: α_u = Δ²ν′/(m M²) is linear-fractional (a generalised-eigenvalue
/// problem, quasi-convex): bisection on α. For a trial α the max-margin SDP
///   min t  s.t.  M(x) + margin I ⪯ t I,  gⱼ(x) ≥ 0,  α m M²/Δ² − ν′ ≥ 0
/// decides feasibility (t* ≤ 0 feasible). The feasible set grows with α (m ≥ 0), so the
/// sign of t* is monotone in α. A feasible trial point's own ratio ν′/m (≤ α) becomes the
/// upper end of the bracket, an infeasible α the lower end. The infimum need not be
/// attained (it may be approached as m → 0); the bracket is reported either way.
CsdpResult SolveMinAlphaCsdp(const LmiProblem& problem, double margin, const CsdpOptions& options = {});

}  // namespace almmpc
