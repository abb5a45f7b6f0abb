// almmpc — controller tables (`almmpc.table/2`, reading `/1` too): LMI (19) solved on a grid of
// operating points, in reduced form (heading 0 only, rotated at lookup) or gridded in heading.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/lmi/lmi_problem.h"
#include "offline/lmi/lmi_solver.h"
#include "offline/scenario/scenario.h"
#include "online/table_interpolation.h"

namespace almmpc {

/// Sampled: the most sub-points per cell and axis (--subdivisions; a table file's
/// certification.subdivisions).
inline constexpr int kMaxSubdivisions = 1000;

inline constexpr const char* kTableSchema = "almmpc.table/2";
/// The schema before the reduced form: always gridded in heading. Still read.
inline constexpr const char* kTableSchemaV1 = "almmpc.table/1";
/// Grid points are solved in fixed chunks of consecutive φ at one (v_d, δ_d); the first point
/// of a chunk is solved cold and the others warm-start from their predecessor. A point's
/// solution therefore depends only on its own chunk, never on how the grid is split.
inline constexpr int kTableChunkSize = 8;

struct TablePoint {
  int index = 0;
  OperatingPoint<double> op;
  LmiStatus status = LmiStatus::kFailed;
  LmiVariables variables;
  double max_eig = 0;
  int iterations = 0;
};

/// How the between-grid-point check was done: at sub-points (nothing proven between them), or
/// proven over every cell by a rigorous bound with adaptive subdivision (docs/lmi.md).
enum class CertificationMethod { kSampled, kProven };
std::string ToString(CertificationMethod method);

struct TableCertification {
  bool certified = false;
  CertificationMethod method = CertificationMethod::kSampled;
  /// sampled: sub-points per cell axis; proven: sub-cells bounded in all (cells included).
  long subdivisions = 0;
  Interpolation interpolation = Interpolation::kLinear;
  double worst_max_eig = 0;
  OperatingPoint<double> worst_at;
  long checked_points = 0;
  /// Worst λ_max over the sub-points of each φ-cell × v-cell × δ-cell (cell index order as
  /// points, with cells of the clamped axes counting points − 1, or 1 for a constant axis).
  /// sampled: the worst λ_max over the sub-points of each cell; proven: the proven upper bound
  /// on λ_max over the cell (or, for a cell not proven, the λ_max of its counterexample or the
  /// best bound reached). Cell index order as points.
  std::vector<double> cell_max_eig;
  // proven only:
  int max_depth = 0;         ///< deepest bisection level used
  long undecided_cells = 0;  ///< cells neither proven nor refuted at the depth limit
  int worst_cell = 0;        ///< index of the cell with the largest entry in cell_max_eig
  /// An operating point where the interpolated LMI (19) has λ_max > −margin (refuted).
  std::optional<OperatingPoint<double>> counterexample;
  double counterexample_max_eig = 0;
};

struct Table {
  std::string scenario_name;
  nlohmann::json parameters;  ///< LmiParametersJson of the scenario it was solved for.
  std::string scenario_hash;  ///< Fnv1a64Hex(parameters.dump()).
  LmiParameters lmi;          ///< the same parameters, parsed.
  double margin = 0;
  LmiObjective objective = LmiObjective::kAnalyticCenter;
  /// kReduced: one heading (0) per (v_d, δ_d), phi_points = 1, rotated at lookup; exact in
  /// heading when Q1 commutes with the heading rotation (checked: symmetry_residual).
  HeadingForm heading = HeadingForm::kGridded;
  std::string heading_reason;    ///< why the table has this form
  double symmetry_residual = 0;  ///< measured relative residual of the heading equivariance of (19)
  int phi_points = 0;
  TableAxis<double> speed;
  TableAxis<double> steer;
  std::vector<TablePoint> points;            ///< all points (a full table) or one shard's, by index.
  std::optional<std::pair<int, int>> shard;  ///< (index, count) of a shard file.
  std::optional<TableCertification> certification;

  int NumPoints() const { return phi_points * speed.points * steer.points; }
  /// The interpolation the certificate is for; linear when the table has no certificate.
  Interpolation CertifiedInterpolation() const {
    return certification ? certification->interpolation : Interpolation::kLinear;
  }
  /// True when the table is certified between its grid points for `scheme` (the one rule that
  /// TableSchedule and almmpc lookup apply).
  bool CertifiedFor(Interpolation scheme) const {
    return certification && certification->certified && certification->interpolation == scheme;
  }
  int NumChunks() const;
  /// Certification cells: φ-cells × v-cells × δ-cells (a constant axis counts one cell).
  long NumCells() const;
  /// Values for InterpolateTable (point-major, kTableValues per point) and feasibility flags.
  std::vector<double> InterpolationValues() const;
  std::vector<std::uint8_t> FeasibleFlags() const;
  OperatingPoint<double> GridPoint(int index) const;
  /// The lookup's view of this table over `values`/`feasible` (InterpolationValues(),
  /// FeasibleFlags()) and, when given, the certificate's cell bounds.
  TableView<double> View(const std::vector<double>& values, const std::vector<std::uint8_t>& feasible,
                         const std::vector<double>* cell_max_eig, Interpolation scheme) const;
};

/// Largest relative residual of the heading equivariance of LMI (19) for these parameters:
/// ‖M(φ, rotated x) − T M(0, x) Tᵀ‖ / ‖M(0, x)‖ over a few headings φ and a generic x, with
/// T = blkdiag(P, P, P, I₂, P, I₂). Zero up to rounding exactly when Q1 commutes with P.
double HeadingSymmetryResidual(const LmiParameters& params, const OperatingPoint<double>& op);
/// Above this residual the reduced form is refused.
inline constexpr double kSymmetryTolerance = 1e-12;

/// An empty table (no points yet) for a scenario, with its grid axes. The circle's speed and
/// steering are constant axes (one point); gridded axes come from the scenario's `grid`.
/// `heading`: kAuto is reduced when the symmetry holds and gridded (with the reason) otherwise;
/// kReduced throws InputError when it does not hold. phi_points is ignored for reduced.
Table MakeTableSkeleton(const Scenario& scenario, int phi_points, HeadingChoice heading = HeadingChoice::kGridded);

nlohmann::json TableToJson(const Table& table);
std::string SerializeTable(const Table& table);  ///< deterministic bytes (sorted keys, shortest round-trip numbers)
/// Parses and validates a table; throws InputError naming the file and the offending point.
Table ParseTable(const nlohmann::json& document, const std::string& source);
Table LoadTable(const std::string& path);
void SaveTable(const Table& table, const std::string& path);  ///< atomic

/// Throws InputError unless the table was solved for this scenario's LMI parameters.
void CheckTableMatchesScenario(const Table& table, const Scenario& scenario, const std::string& source);

std::string ToString(Interpolation interpolation);
std::string ToString(HeadingForm heading);
Interpolation ParseInterpolation(const std::string& text);

}  // namespace almmpc
