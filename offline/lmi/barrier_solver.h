// almmpc — log-det barrier problems over affine matrix functions, minimised with Ipopt.
//
// Every LMI objective of almmpc reduces to a sequence of smooth, strictly convex problems
//   minimise  cᵀz − μ Σₖ log det Gₖ(z)   over the open domain {z : Gₖ(z) ≻ 0 ∀k},
// with Gₖ affine (an LMI block or a scalar bound). Ipopt solves each one through its TNLP
// interface with the exact gradient and Hessian; points outside the domain are reported to
// Ipopt as evaluation errors, which makes it cut back its step.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "offline/lmi/lmi_problem.h"

namespace almmpc {

struct BarrierProblem {
  Eigen::VectorXd linear;           ///< c (size n; zero for an analytic center).
  double mu = 1.0;                  ///< barrier weight μ > 0.
  std::vector<AffineMatrix> cones;  ///< Gₖ(z), each must be ≻ 0.
  /// Ipopt is stopped once the scaled Newton decrement at its iterate is at most this.
  double stop_decrement = 1e-9;
  int NumVariables() const { return static_cast<int>(linear.size()); }
};

struct BarrierResult {
  bool converged = false;  ///< Ipopt succeeded and the Newton decrement is small.
  Eigen::VectorXd z;       ///< the last iterate (always strictly inside the domain).
  double objective = 0;
  double newton_decrement = 0;  ///< √(gᵀH⁻¹g) at z: the scale-free optimality certificate.
  int iterations = 0;           ///< Ipopt iterations.
  std::string ipopt_status;
};

/// Value, gradient and Hessian of the barrier objective at z; false outside the domain.
bool EvaluateBarrier(const BarrierProblem& problem, const Eigen::VectorXd& z, double* value, Eigen::VectorXd* gradient,
                     Eigen::MatrixXd* hessian);

/// Owns one Ipopt application (options parsed once) and reuses it for every solve.
/// Not thread-safe (Ipopt with MUMPS is not): use one solver per process.
class BarrierSolver {
 public:
  BarrierSolver();
  ~BarrierSolver();
  BarrierSolver(const BarrierSolver&) = delete;
  BarrierSolver& operator=(const BarrierSolver&) = delete;

  /// Minimises the barrier problem from the strictly feasible start z0.
  BarrierResult Minimize(const BarrierProblem& problem, const Eigen::VectorXd& z0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace almmpc
