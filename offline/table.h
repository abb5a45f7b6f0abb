// almmpc — controller tables (`almmpc.table/1`): LMI (19) solved on a grid of operating points.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/lmi_problem.h"
#include "offline/lmi_solver.h"
#include "offline/scenario.h"
#include "online/table_interpolation.h"

namespace almmpc {

inline constexpr const char* kTableSchema = "almmpc.table/1";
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

struct TableCertification {
  bool certified = false;
  int subdivisions = 0;
  Interpolation interpolation = Interpolation::kLinear;
  double worst_max_eig = 0;
  OperatingPoint<double> worst_at;
  long checked_points = 0;
  /// Worst λ_max over the sub-points of each φ-cell × v-cell × δ-cell (cell index order as
  /// points, with cells of the clamped axes counting points − 1, or 1 for a constant axis).
  std::vector<double> cell_max_eig;
};

struct Table {
  std::string scenario_name;
  nlohmann::json parameters;  ///< LmiParametersJson of the scenario it was solved for.
  std::string scenario_hash;  ///< Fnv1a64Hex(parameters.dump()).
  LmiParameters lmi;          ///< the same parameters, parsed.
  double margin = 0;
  LmiObjective objective = LmiObjective::kAnalyticCenter;
  int phi_points = 0;
  TableAxis<double> speed;
  TableAxis<double> steer;
  std::vector<TablePoint> points;  ///< all points (a full table) or one shard's, by index.
  std::optional<std::pair<int, int>> shard;  ///< (index, count) of a shard file.
  std::optional<TableCertification> certification;

  int NumPoints() const { return phi_points * speed.points * steer.points; }
  int NumChunks() const;
  /// Certification cells: φ-cells × v-cells × δ-cells (a constant axis counts one cell).
  long NumCells() const;
  /// Values for InterpolateTable (point-major, kTableValues per point) and feasibility flags.
  std::vector<double> InterpolationValues() const;
  std::vector<std::uint8_t> FeasibleFlags() const;
  OperatingPoint<double> GridPoint(int index) const;
};

/// An empty table (no points yet) for a scenario, with its grid axes. The circle's speed and
/// steering are constant axes (one point); gridded axes come from the scenario's `grid`.
Table MakeTableSkeleton(const Scenario& scenario, int phi_points);

nlohmann::json TableToJson(const Table& table);
std::string SerializeTable(const Table& table);  ///< deterministic bytes (sorted keys, shortest round-trip numbers)
/// Parses and validates a table; throws InputError naming the file and the offending point.
Table ParseTable(const nlohmann::json& document, const std::string& source);
Table LoadTable(const std::string& path);
void SaveTable(const Table& table, const std::string& path);  ///< atomic

/// Throws InputError unless the table was solved for this scenario's LMI parameters.
void CheckTableMatchesScenario(const Table& table, const Scenario& scenario, const std::string& source);

std::string ToString(Interpolation interpolation);
Interpolation ParseInterpolation(const std::string& text);

}  // namespace almmpc
