// almmpc — code generation: a certified table file → a dependency-free C++ header with the
// table as constexpr arrays and an interpolating lookup (no Eigen, no heap, no exceptions,
// no I/O; only <array>, <cmath>, <cstdint>).
#pragma once

#include <string>

#include "offline/scenario/scenario.h"
#include "offline/tables/table.h"

namespace almmpc {

inline constexpr const char* kGeneratorVersion = "almmpc-codegen 2";

enum class GeneratedScalar { kDouble, kFloat };

/// The longest horizon `codegen --config` emits: the generated controller is the fixed-size
/// Controller<P>, whose stack and compile time grow as P²; the simulator checks 1, 2, 5, 10, 20.
inline constexpr int kMaxGeneratedHorizon = 20;

struct CodegenOptions {
  std::string name;  ///< C++ identifier of the generated struct.
  Interpolation interpolation = Interpolation::kLinear;
  GeneratedScalar scalar = GeneratedScalar::kDouble;
  std::string table_hash;  ///< FNV-1a 64 of the table file's bytes (banner).
};

/// The header text. Throws InputError for an invalid name or a table that is a shard, has
/// infeasible points, or is not certified for the requested interpolation.
std::string GenerateTableHeader(const Table& table, const CodegenOptions& options);

/// The firmware's controller header (`codegen --config`): the whole ControllerConfig of the
/// scenario (ControllerConfigFromScenario, every field of ZipConfigFields), its actuator model and
/// dropout rule, and a struct `<name>Controller` whose default constructor builds the generated
/// table's schedule, the controller and the actuator predictor; a static_assert checks that the
/// table header `<name>.hpp` was solved for the same LMI parameters (kScenarioHash). Throws
/// InputError when the table was solved for another scenario (naming the parameters that differ)
/// or the horizon is not 1 or 2 (the fixed-size, allocation-free controller).
std::string GenerateControllerHeader(const Scenario& scenario, const Table& table, const CodegenOptions& options,
                                     const std::string& scenario_source);

/// The route header (`codegen --path`): the scenario's path as a fixed-size constexpr table of
/// online/path_table.h's PathPoint (its arc-length samples), with that header copied verbatim,
/// and a struct `<name>Path` that samples it by time (AtTime, ControlSample's input) and by arc
/// length (AtArc) and projects a position on it (Project: the lateral error). No heap, no Eigen.
/// Throws InputError when the scenario's reference is not a path.
std::string GeneratePathHeader(const Scenario& scenario, const CodegenOptions& options,
                               const std::string& scenario_source);

}  // namespace almmpc
