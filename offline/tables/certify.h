// almmpc — certification of a table between its grid points.
//
// A grid point being feasible says nothing about the points between. Two methods:
// - proven (reduced tables, linear interpolation): a rigorous upper bound on λ_max of the
//   interpolated LMI (19) over every cell, with adaptive bisection until each cell is proven
//   or a counterexample (an operating point with λ_max > −margin) is found (cell_proof.h);
//   exact in heading by the symmetry of the reduced form;
// - sampled: LMI (19) evaluated at sub-points of every cell, with the decision variables
//   interpolated as the lookup interpolates them; it proves the LMI on the finite set of
//   sub-points checked, not on the continuum between them (docs/lmi.md).
// Both require λ_max ≤ −margin and 0 < α_u < 1.
#pragma once

#include <optional>

#include "offline/tables/table.h"

namespace almmpc {

/// Proven: the most bisection levels per cell axis (--max-depth).
inline constexpr int kMaxProofDepth = 30;

struct CertifyOptions {
  /// Default: proven for a reduced table with linear interpolation, sampled otherwise.
  std::optional<CertificationMethod> method;
  int subdivisions = 4;                ///< sampled: sub-points at fractions j/K, j = 0..K, along every axis of a cell.
  int max_depth = 12;                  ///< proven: bisection levels per cell axis before a cell is left undecided
  long max_boxes_per_cell = 1L << 16;  ///< proven: work limit per cell
  Interpolation interpolation = Interpolation::kLinear;
  int threads = 1;  ///< certification uses no Ipopt, so it runs in threads.
};

/// The interpolated decision variables at an operating point (as the lookup computes them).
LmiVariables InterpolateVariables(const Table& table, const std::vector<double>& values,
                                  const std::vector<std::uint8_t>& feasible, const OperatingPoint<double>& op,
                                  Interpolation interpolation, bool* uses_uncertified = nullptr,
                                  bool* clamped = nullptr);

/// The method CertifyTable uses for this table and these options.
CertificationMethod ChooseCertificationMethod(const Table& table, const CertifyOptions& options);

/// Checks every cell; throws InputError for a shard (incomplete) table, or for `proven` asked
/// of a table it does not apply to (gridded, or cubic interpolation).
TableCertification CertifyTable(const Table& table, const CertifyOptions& options);

}  // namespace almmpc
