// almmpc — certification of a table between its grid points.
//
// A grid point being feasible says nothing about the points between. The certifier evaluates
// LMI (19) at sub-points of every cell with the decision variables interpolated exactly as
// the online lookup and the generated code interpolate them, and requires
// λ_max ≤ −margin and 0 < α_u < 1 everywhere it looks. It proves the LMI on the finite set
// of sub-points checked, not on the continuum between them (docs/lmi.md).
#pragma once

#include "offline/table.h"

namespace almmpc {

struct CertifyOptions {
  int subdivisions = 4;  ///< K: sub-points at fractions j/K, j = 0..K, along every axis of a cell.
  Interpolation interpolation = Interpolation::kLinear;
  int threads = 1;       ///< certification uses no Ipopt, so it runs in threads.
};

/// The interpolated decision variables at an operating point (as the lookup computes them).
LmiVariables InterpolateVariables(const Table& table, const std::vector<double>& values,
                                  const std::vector<std::uint8_t>& feasible, const OperatingPoint<double>& op,
                                  Interpolation interpolation, bool* uses_uncertified = nullptr,
                                  bool* clamped = nullptr);

/// Checks every cell; throws InputError for a shard (incomplete) table.
TableCertification CertifyTable(const Table& table, const CertifyOptions& options);

}  // namespace almmpc
