// almmpc — one entry point for the four solvers of the min-max problem (27).
#pragma once

#include "online/alm_solver.h"
#include "online/exact_solver.h"
#include "online/newton_solver.h"
#include "online/nominal_solver.h"
#include "online/structured_solver.h"

namespace almmpc {

/// Options of all solvers; each solver reads its own part.
template <typename Scalar>
struct MinMaxOptions {
  AlmOptions<Scalar> alm{};
  ExactOptions<Scalar> exact{};  ///< also used by the structured solver, and newton's fallback.
  NewtonOptions<Scalar> newton{};
  bool IsValid() const { return alm.IsValid() && exact.IsValid() && newton.IsValid(); }
};

/// Solves min_U max_{‖Y‖≤f‖U‖} E{J} (27) with the solver `kind`, over the input limits'
/// `constraints` when given; never throws, never allocates. `warm` (may be null): newton's warm
/// start, read and updated.
template <int P, typename Scalar>
SolverResult<P, Scalar> SolveMinMax(SolverKind kind, const Prediction<P, Scalar>& prediction,
                                    const StateVector<Scalar>& x, const MinMaxOptions<Scalar>& options = {},
                                    const InputConstraints<P, Scalar>* constraints = nullptr,
                                    NewtonWarmStart<Scalar>* warm = nullptr) {
  switch (kind) {
    case SolverKind::kAlm:
      return SolveAlm(prediction, x, options.alm, constraints);
    case SolverKind::kExact:
      return SolveExact(prediction, x, options.exact, constraints);
    case SolverKind::kStructured:
      return SolveStructured(prediction, x, options.exact, constraints);
    case SolverKind::kNominal:
      return SolveNominal(prediction, x, constraints);
    case SolverKind::kNewton:
      return SolveNewton(prediction, x, options.newton, constraints, warm, options.exact);
  }
  return SolverResult<P, Scalar>{};
}

}  // namespace almmpc
