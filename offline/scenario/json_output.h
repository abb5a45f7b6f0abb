// almmpc — JSON output helpers (matrices as arrays of rows) and atomic file writes.
#pragma once

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace almmpc {

/// A matrix as an array of rows. nlohmann-json prints doubles in the shortest form that
/// round-trips exactly.
template <typename Derived>
nlohmann::json MatrixToJson(const Eigen::MatrixBase<Derived>& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(static_cast<double>(m(i, j)));
    rows.push_back(row);
  }
  return rows;
}

/// Writes `contents` to `path` atomically: a temporary file in the same directory, fsync,
/// then rename. On any failure the previous file (or none) is left, and InputError is thrown.
void WriteFileAtomically(const std::string& path, const std::string& contents);

}  // namespace almmpc
