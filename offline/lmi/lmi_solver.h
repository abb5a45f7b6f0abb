// almmpc — LMI (19) solved for W, α_u and K at one operating point, with a certificate.
#pragma once

#include <string>

#include <Eigen/Core>

#include "offline/lmi/barrier_solver.h"
#include "offline/lmi/lmi_problem.h"

namespace almmpc {

enum class LmiStatus {
  kFeasible,    ///< certified: λ_max(M(x)) ≤ −margin and 0 < α_u < 1, checked with Eigen.
  kInfeasible,  ///< no x with M(x) ≤ −margin exists (the phase I optimum proves it).
  kFailed,      ///< the solver stopped without a certified point or a proof.
};
std::string ToString(LmiStatus status);

/// Relative duality gap a path-following stage may stop at when Ipopt can no longer centre at
/// LmiOptions::relative_gap (its tolerances are absolute): the max-margin optimum t* is then
/// known to |t − t*| ≤ kLmiAcceptableRelativeGap · |t|.
inline constexpr double kLmiAcceptableRelativeGap = 1e-6;

struct LmiOptions {
  LmiObjective objective = LmiObjective::kAnalyticCenter;
  double margin = 1e-9;
  /// Path-following stops when the duality-gap bound (barrier degree × μ) falls below this
  /// fraction of the objective's magnitude (max-margin, min-alpha).
  double relative_gap = 1e-8;
  int max_stages = 60;
};

struct LmiSolution {
  LmiStatus status = LmiStatus::kFailed;
  LmiVariables variables;
  Eigen::Matrix3d W = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 2, 3> K = Eigen::Matrix<double, 2, 3>::Zero();
  double alpha_u = 0;
  double tau = 0;
  double max_eig = 0;           ///< λ_max of (19) at the solution (or at the best point found).
  double objective_value = 0;   ///< t (max-margin), α_u (min-alpha), barrier value (analytic center).
  double newton_decrement = 0;  ///< of the last barrier solve (scale-free optimality measure).
  int iterations = 0;           ///< Ipopt iterations, all stages.
  int stages = 0;               ///< barrier problems solved.
  bool warm_started = false;
  double solve_time_s = 0;
  std::string detail;  ///< why it is not feasible, when it is not.
};

/// Solves LMI (19) for the chosen objective. `warm_start` (a neighbour's solution) is used
/// when it is strictly feasible here; otherwise a phase I finds a strictly feasible point.
/// Never throws for numerical trouble: the status says what happened.
LmiSolution SolveLmi(const LmiProblem& problem, const LmiOptions& options, BarrierSolver& solver,
                     const LmiVariables* warm_start = nullptr);

/// The heading rotation P(θ) = blkdiag(R(θ), 1), R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]], of
/// docs/design.md §4 (online/table_interpolation.h's RotateTableValues is its dependency-free,
/// element-wise form for the generated headers).
Eigen::Matrix3d HeadingRotation(double angle_rad);

/// The rotation P = blkdiag(R(θ), 1) of docs/design.md §4: with Q₁ = diag(q, q, q_φ),
/// W̄(φ+θ) = P W̄(φ) Pᵀ and S̄(φ+θ) = S̄(φ) Pᵀ solve the LMI at φ+θ.
LmiVariables RotateLmiVariables(const LmiVariables& v, double angle_rad);

}  // namespace almmpc
