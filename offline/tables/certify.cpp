#include "offline/tables/certify.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "offline/lmi/cell_proof.h"
#include "offline/scenario/input_error.h"

namespace almmpc {
namespace {

int Cells(const TableAxis<double>& axis) { return axis.points == 1 ? 1 : axis.points - 1; }

double NodeValue(const TableAxis<double>& axis, double cell_position) {
  return axis.points == 1 ? axis.min : axis.min + (axis.max - axis.min) * cell_position / (axis.points - 1);
}

// Runs fn(cell) for every cell in [0, num_cells) on min(threads, num_cells) threads, cell c on
// thread c mod threads; returns when every cell is done.
template <typename Fn>
void ForEachCell(int num_cells, int threads, const Fn& fn) {
  const int n = std::max(1, std::min(threads, num_cells));
  std::vector<std::thread> pool;
  for (int t = 0; t < n; ++t) {
    pool.emplace_back([&, t] {
      for (int cell = t; cell < num_cells; cell += n) fn(cell);
    });
  }
  for (auto& th : pool) th.join();
}

}  // namespace

LmiVariables InterpolateVariables(const Table& table, const std::vector<double>& values,
                                  const std::vector<std::uint8_t>& feasible, const OperatingPoint<double>& op,
                                  Interpolation interpolation, bool* uses_uncertified, bool* clamped) {
  const InterpolatedValues<double> iv = InterpolateTableView(table.View(values, feasible, nullptr, interpolation),
                                                             op.heading_rad, op.speed_mps, op.steer_rad);
  if (uses_uncertified) *uses_uncertified = iv.uses_uncertified_point;
  if (clamped) *clamped = iv.clamped;
  return UnpackLmiVariables(Eigen::Map<const Eigen::VectorXd>(iv.values, kTableValues), Multiplier::kScalar);
}

namespace {

// One cell of a reduced table, proven by bisection (cell_proof.h).
struct CellOutcome {
  double bound = -std::numeric_limits<double>::infinity();  // max over proven boxes
  bool refuted = false;
  bool undecided = false;
  OperatingPoint<double> at;  // centre of the worst box, or the counterexample
  double counterexample_max_eig = 0;
  long boxes = 0;
  int depth = 0;
};

CellOutcome ProveCell(const LmiExpansion& expansion, const Table& table, const CellData& cell,
                      const CertifyOptions& options) {
  CellOutcome out;
  const bool split_v = cell.v1 > cell.v0, split_d = cell.d1 > cell.d0;
  struct Box {
    double f0, f1, g0, g1;
    int depth;
  };
  std::vector<Box> stack{{0, split_v ? 1.0 : 0.0, 0, split_d ? 1.0 : 0.0, 0}};
  while (!stack.empty()) {
    const Box b = stack.back();
    stack.pop_back();
    ++out.boxes;
    out.depth = std::max(out.depth, b.depth);
    const BoxBound bb = BoundBox(expansion, table.lmi, cell, b.f0, b.f1, b.g0, b.g1);
    if (!(bb.center_max_eig <= -table.margin)) {  // the centre itself breaks the LMI (NaN too)
      out.refuted = true;
      out.at = bb.center;
      out.counterexample_max_eig =
          std::isfinite(bb.center_max_eig) ? bb.center_max_eig : std::numeric_limits<double>::max();
      return out;
    }
    if (bb.bounded && bb.bound <= -table.margin) {
      if (bb.bound > out.bound) out.bound = bb.bound, out.at = bb.center;
      continue;
    }
    const bool can_split =
        (split_v || split_d) && b.depth < options.max_depth && out.boxes < options.max_boxes_per_cell;
    if (!can_split) {
      out.undecided = true;
      out.at = bb.center;
      out.bound = std::max(out.bound, bb.bounded ? bb.bound : std::numeric_limits<double>::max());
      continue;
    }
    const double fm = 0.5 * (b.f0 + b.f1), gm = 0.5 * (b.g0 + b.g1);
    for (int i = 0; i < (split_v ? 2 : 1); ++i) {
      for (int j = 0; j < (split_d ? 2 : 1); ++j) {
        stack.push_back({split_v ? (i ? fm : b.f0) : b.f0, split_v ? (i ? b.f1 : fm) : b.f1,
                         split_d ? (j ? gm : b.g0) : b.g0, split_d ? (j ? b.g1 : gm) : b.g1, b.depth + 1});
      }
    }
  }
  return out;
}

// One cell of a reduced table: refuted at an infeasible node, or one whose α_u bounds or m > 0
// fail (they are affine in x, so on a bilinear cell they hold iff they hold at the nodes);
// otherwise proven by bisection.
CellOutcome ProveReducedCell(const LmiExpansion& expansion, const Table& table, const std::vector<double>& values,
                             const std::vector<std::uint8_t>& feasible, int cell, const CertifyOptions& options) {
  const int cells_d = Cells(table.steer);
  const int c_d = cell % cells_d, c_v = cell / cells_d;
  CellData data;
  data.v0 = NodeValue(table.speed, c_v), data.v1 = NodeValue(table.speed, table.speed.points == 1 ? c_v : c_v + 1);
  data.d0 = NodeValue(table.steer, c_d), data.d1 = NodeValue(table.steer, table.steer.points == 1 ? c_d : c_d + 1);
  for (int corner = 0; corner < 4; ++corner) {
    const int i_v = std::min(c_v + (corner & 1), table.speed.points - 1);
    const int i_d = std::min(c_d + (corner >> 1), table.steer.points - 1);
    const int point = TablePointIndex(0, i_v, i_d, 1, table.steer.points);
    std::array<double, kTableValues>& x = data.node[static_cast<std::size_t>(corner)];
    for (int k = 0; k < kTableValues; ++k)
      x[static_cast<std::size_t>(k)] = values[static_cast<std::size_t>(point) * kTableValues + k];
    const LmiVariables v =
        UnpackLmiVariables(Eigen::Map<const Eigen::VectorXd>(x.data(), kTableValues), Multiplier::kScalar);
    const OperatingPoint<double> op = table.GridPoint(point);
    if (!feasible[static_cast<std::size_t>(point)] || !(ScalarBoundSlack(table.lmi, v) > 0)) {
      CellOutcome out;
      out.refuted = true;
      out.at = op;
      out.counterexample_max_eig = std::max(LmiMaxEigenvalue(table.lmi, op, v), std::nextafter(-table.margin, 0.0));
      return out;
    }
  }
  return ProveCell(expansion, table, data, options);
}

// The table's certificate from its cells' outcomes.
TableCertification SummariseProof(const Table& table, const std::vector<CellOutcome>& outcome) {
  TableCertification cert;
  cert.method = CertificationMethod::kProven;
  cert.interpolation = Interpolation::kLinear;
  cert.worst_max_eig = -std::numeric_limits<double>::infinity();
  for (std::size_t cell = 0; cell < outcome.size(); ++cell) {
    const CellOutcome& o = outcome[cell];
    const double entry = o.refuted ? o.counterexample_max_eig : o.bound;
    cert.cell_max_eig.push_back(entry);
    cert.subdivisions += o.boxes;
    cert.checked_points += o.boxes;
    cert.max_depth = std::max(cert.max_depth, o.depth);
    if (o.undecided && !o.refuted) ++cert.undecided_cells;
    if (o.refuted && !cert.counterexample)
      cert.counterexample = o.at, cert.counterexample_max_eig = o.counterexample_max_eig;
    if (entry > cert.worst_max_eig)
      cert.worst_max_eig = entry, cert.worst_at = o.at, cert.worst_cell = static_cast<int>(cell);
  }
  cert.certified = cert.worst_max_eig <= -table.margin;
  return cert;
}

TableCertification ProveTable(const Table& table, const CertifyOptions& options) {
  const LmiExpansion expansion = LmiExpansion::Build(table.lmi);
  const std::vector<double> values = table.InterpolationValues();
  const std::vector<std::uint8_t> feasible = table.FeasibleFlags();
  const int num_cells = Cells(table.speed) * Cells(table.steer);
  std::vector<CellOutcome> outcome(static_cast<std::size_t>(num_cells));
  ForEachCell(num_cells, options.threads, [&](int cell) {
    outcome[static_cast<std::size_t>(cell)] = ProveReducedCell(expansion, table, values, feasible, cell, options);
  });
  return SummariseProof(table, outcome);
}

// Sub-point fractions along one axis of a cell: j/K, j = 0..K (a constant axis has one).
std::vector<double> Fractions(int k, bool constant_axis) {
  if (constant_axis) return {0.0};
  std::vector<double> f;
  for (int j = 0; j <= k; ++j) f.push_back(static_cast<double>(j) / k);
  return f;
}

// The worst λ_max over one cell's sub-points, where it is, and how many were checked.
struct SampledCell {
  double worst = -std::numeric_limits<double>::infinity();
  OperatingPoint<double> worst_at;
  long checked = 0;
};

// The sampled certification of one table: every cell checked on a K-per-axis sub-grid.
class CellSampler {
 public:
  CellSampler(const Table& table, const CertifyOptions& options)
      : table_(table),
        options_(options),
        values_(table.InterpolationValues()),
        feasible_(table.FeasibleFlags()),
        fv_(Fractions(options.subdivisions, table.speed.points == 1)),
        fd_(Fractions(options.subdivisions, table.steer.points == 1)),
        fphi_(Fractions(options.subdivisions, false)) {}

  SampledCell Sample(int cell) const {
    const int cells_phi = table_.phi_points, cells_d = Cells(table_.steer);
    const int c_phi = cell % cells_phi;
    const int rest = cell / cells_phi;
    const int c_d = rest % cells_d, c_v = rest / cells_d;
    SampledCell out;
    for (double a : fv_) {
      for (double b : fd_) {
        for (double c : fphi_) {
          OperatingPoint<double> op;
          op.heading_rad = 2 * M_PI * (c_phi + c) / table_.phi_points;
          op.speed_mps = NodeValue(table_.speed, c_v + a);
          op.steer_rad = NodeValue(table_.steer, c_d + b);
          const double e = SubPointMaxEig(op);
          ++out.checked;
          if (e > out.worst) out.worst = e, out.worst_at = op;
        }
      }
    }
    return out;
  }

 private:
  // λ_max of the interpolated LMI at op; +∞ where the sub-point leans on an uncertified node,
  // breaks 0 < α_u < 1, or is not finite.
  double SubPointMaxEig(const OperatingPoint<double>& op) const {
    bool uncertified = false;
    const LmiVariables v = InterpolateVariables(table_, values_, feasible_, op, options_.interpolation, &uncertified);
    const double e = LmiMaxEigenvalue(table_.lmi, op, v);
    if (uncertified || !(ScalarBoundSlack(table_.lmi, v) > 0) || !std::isfinite(e))
      return std::numeric_limits<double>::infinity();
    return e;
  }

  const Table& table_;
  const CertifyOptions& options_;
  const std::vector<double> values_;
  const std::vector<std::uint8_t> feasible_;
  const std::vector<double> fv_, fd_, fphi_;
};

TableCertification SampleTable(const Table& table, const CertifyOptions& options) {
  const int num_cells = table.phi_points * Cells(table.speed) * Cells(table.steer);
  const CellSampler sampler(table, options);
  std::vector<SampledCell> cells(static_cast<std::size_t>(num_cells));
  ForEachCell(num_cells, options.threads,
              [&](int cell) { cells[static_cast<std::size_t>(cell)] = sampler.Sample(cell); });
  TableCertification cert;
  cert.subdivisions = options.subdivisions;
  cert.interpolation = options.interpolation;
  cert.worst_max_eig = -std::numeric_limits<double>::infinity();
  for (const SampledCell& c : cells) {
    cert.cell_max_eig.push_back(c.worst);
    cert.checked_points += c.checked;
    if (c.worst > cert.worst_max_eig) cert.worst_max_eig = c.worst, cert.worst_at = c.worst_at;
  }
  cert.certified = cert.worst_max_eig <= -table.margin;
  // JSON has no infinity: an uncertifiable cell is recorded as a large positive number.
  for (double& e : cert.cell_max_eig)
    if (!std::isfinite(e)) e = std::numeric_limits<double>::max();
  if (!std::isfinite(cert.worst_max_eig)) cert.worst_max_eig = std::numeric_limits<double>::max();
  return cert;
}

}  // namespace

CertificationMethod ChooseCertificationMethod(const Table& table, const CertifyOptions& options) {
  if (options.method) return *options.method;
  return table.heading == HeadingForm::kReduced && options.interpolation == Interpolation::kLinear
             ? CertificationMethod::kProven
             : CertificationMethod::kSampled;
}

TableCertification CertifyTable(const Table& table, const CertifyOptions& options) {
  if (table.shard) throw InputError("certify: the table is one shard; merge the shards first");
  if (ChooseCertificationMethod(table, options) == CertificationMethod::kProven) {
    if (table.heading != HeadingForm::kReduced) {
      throw InputError("method: \"proven\" needs a reduced table (this one is gridded in heading: use \"sampled\")");
    }
    if (options.interpolation != Interpolation::kLinear) {
      throw InputError("method: \"proven\" needs linear interpolation (cubic is certified by sampling)");
    }
    if (options.max_depth < 0 || options.max_depth > kMaxProofDepth) {
      throw InputError("max-depth: " + std::to_string(options.max_depth) + " is out of range [0, " +
                       std::to_string(kMaxProofDepth) + "]");
    }
    return ProveTable(table, options);
  }
  if (options.subdivisions < 1 || options.subdivisions > kMaxSubdivisions) {
    throw InputError("subdivisions: " + std::to_string(options.subdivisions) + " is out of range [1, " +
                     std::to_string(kMaxSubdivisions) + "]");
  }
  return SampleTable(table, options);
}

}  // namespace almmpc
