#include "offline/certify.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "offline/input_error.h"

namespace almmpc {
namespace {

int Cells(const TableAxis<double>& axis) { return axis.points == 1 ? 1 : axis.points - 1; }

double NodeValue(const TableAxis<double>& axis, double cell_position) {
  return axis.points == 1 ? axis.min : axis.min + (axis.max - axis.min) * cell_position / (axis.points - 1);
}

}  // namespace

LmiVariables InterpolateVariables(const Table& table, const std::vector<double>& values,
                                  const std::vector<std::uint8_t>& feasible, const OperatingPoint<double>& op,
                                  Interpolation interpolation, bool* uses_uncertified, bool* clamped) {
  const InterpolatedValues<double> iv =
      InterpolateTable(values.data(), feasible.data(), table.phi_points, table.speed, table.steer, op.heading_rad,
                       op.speed_mps, op.steer_rad, interpolation);
  if (uses_uncertified) *uses_uncertified = iv.uses_uncertified_point;
  if (clamped) *clamped = iv.clamped;
  Eigen::VectorXd x(kTableValues);
  for (int k = 0; k < kTableValues; ++k) x[k] = iv.values[k];
  return UnpackLmiVariables(x, Multiplier::kScalar);
}

TableCertification CertifyTable(const Table& table, const CertifyOptions& options) {
  if (table.shard) throw InputError("certify: the table is one shard; merge the shards first");
  if (options.subdivisions < 1 || options.subdivisions > 1000) {
    throw InputError("subdivisions: " + std::to_string(options.subdivisions) + " is out of range [1, 1000]");
  }
  const std::vector<double> values = table.InterpolationValues();
  const std::vector<std::uint8_t> feasible = table.FeasibleFlags();
  const int k = options.subdivisions;
  const int cells_phi = table.phi_points, cells_v = Cells(table.speed), cells_d = Cells(table.steer);
  const int num_cells = cells_phi * cells_v * cells_d;
  // Sub-point fractions along one axis of a cell: j/K, j = 0..K (a constant axis has one).
  auto fractions = [&](const TableAxis<double>& axis) {
    std::vector<double> f;
    if (axis.points == 1) return std::vector<double>{0.0};
    for (int j = 0; j <= k; ++j) f.push_back(static_cast<double>(j) / k);
    return f;
  };
  const std::vector<double> fv = fractions(table.speed), fd = fractions(table.steer);
  std::vector<double> fphi;
  for (int j = 0; j <= k; ++j) fphi.push_back(static_cast<double>(j) / k);

  TableCertification cert;
  cert.subdivisions = k;
  cert.interpolation = options.interpolation;
  cert.cell_max_eig.assign(static_cast<std::size_t>(num_cells), -std::numeric_limits<double>::infinity());
  std::vector<OperatingPoint<double>> cell_worst_at(static_cast<std::size_t>(num_cells));
  std::vector<long> cell_checked(static_cast<std::size_t>(num_cells), 0);

  auto check_cell = [&](int cell) {
    const int c_phi = cell % cells_phi;
    const int rest = cell / cells_phi;
    const int c_d = rest % cells_d, c_v = rest / cells_d;
    double worst = -std::numeric_limits<double>::infinity();
    OperatingPoint<double> worst_at;
    long checked = 0;
    for (double a : fv) {
      for (double b : fd) {
        for (double c : fphi) {
          OperatingPoint<double> op;
          op.heading_rad = 2 * M_PI * (c_phi + c) / table.phi_points;
          op.speed_mps = NodeValue(table.speed, c_v + a);
          op.steer_rad = NodeValue(table.steer, c_d + b);
          bool uncertified = false;
          const LmiVariables v = InterpolateVariables(table, values, feasible, op, options.interpolation, &uncertified);
          double e = LmiMaxEigenvalue(table.lmi, op, v);
          // A sub-point that leans on an uncertified node, or breaks 0 < α_u < 1, fails.
          if (uncertified || !(ScalarBoundSlack(table.lmi, v) > 0) || !std::isfinite(e)) {
            e = std::numeric_limits<double>::infinity();
          }
          ++checked;
          if (e > worst) worst = e, worst_at = op;
        }
      }
    }
    cert.cell_max_eig[static_cast<std::size_t>(cell)] = worst;
    cell_worst_at[static_cast<std::size_t>(cell)] = worst_at;
    cell_checked[static_cast<std::size_t>(cell)] = checked;
  };
  const int threads = std::max(1, std::min(options.threads, num_cells));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int cell = t; cell < num_cells; cell += threads) check_cell(cell);
    });
  }
  for (auto& th : pool) th.join();

  cert.worst_max_eig = -std::numeric_limits<double>::infinity();
  for (int cell = 0; cell < num_cells; ++cell) {
    cert.checked_points += cell_checked[static_cast<std::size_t>(cell)];
    if (cert.cell_max_eig[static_cast<std::size_t>(cell)] > cert.worst_max_eig) {
      cert.worst_max_eig = cert.cell_max_eig[static_cast<std::size_t>(cell)];
      cert.worst_at = cell_worst_at[static_cast<std::size_t>(cell)];
    }
  }
  cert.certified = cert.worst_max_eig <= -table.margin;
  // JSON has no infinity: an uncertifiable cell is recorded as a large positive number.
  for (double& e : cert.cell_max_eig)
    if (!std::isfinite(e)) e = std::numeric_limits<double>::max();
  if (!std::isfinite(cert.worst_max_eig)) cert.worst_max_eig = std::numeric_limits<double>::max();
  return cert;
}

}  // namespace almmpc
