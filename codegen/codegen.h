// almmpc — code generation: a certified table file → a dependency-free C++ header with the
// table as constexpr arrays and an interpolating lookup (no Eigen, no heap, no exceptions,
// no I/O; only <array>, <cmath>, <cstdint>).
#pragma once

#include <string>

#include "offline/tables/table.h"

namespace almmpc {

inline constexpr const char* kGeneratorVersion = "almmpc-codegen 2";

enum class GeneratedScalar { kDouble, kFloat };

struct CodegenOptions {
  std::string name;  ///< C++ identifier of the generated struct.
  Interpolation interpolation = Interpolation::kLinear;
  GeneratedScalar scalar = GeneratedScalar::kDouble;
  std::string table_hash;  ///< FNV-1a 64 of the table file's bytes (banner).
};

/// The header text. Throws InputError for an invalid name or a table that is a shard, has
/// infeasible points, or is not certified for the requested interpolation.
std::string GenerateTableHeader(const Table& table, const CodegenOptions& options);

}  // namespace almmpc
