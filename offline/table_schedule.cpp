#include "offline/table_schedule.h"

#include <cmath>

#include <Eigen/Cholesky>

#include "offline/input_error.h"

namespace almmpc {
namespace {

int ClampedCell(double value, const TableAxis<double>& axis) {
  if (axis.points <= 1) return 0;
  const double u = (value - axis.min) / (axis.max - axis.min) * (axis.points - 1);
  if (!(u > 0)) return 0;
  // Compare before converting: a huge u (a speed of 1e300) does not fit an int.
  if (u >= axis.points - 2) return axis.points - 2;
  return static_cast<int>(std::floor(u));
}

int CellsOf(const TableAxis<double>& axis) { return axis.points == 1 ? 1 : axis.points - 1; }

// W = W̄⁻¹ and K = S̄W̄⁻¹ from the interpolated decision values; false if W̄ is not SPD.
bool EntryFromValues(const double* x, const LmiParameters& params, ScheduleEntry<double>* entry) {
  Eigen::Matrix3d wbar;
  wbar << x[0], x[1], x[2], x[1], x[3], x[4], x[2], x[4], x[5];
  Eigen::Matrix<double, 2, 3> sbar;
  sbar << x[6], x[7], x[8], x[9], x[10], x[11];
  const double nu = x[12], m = x[13];
  Eigen::LLT<Eigen::Matrix3d> llt(wbar);
  if (llt.info() != Eigen::Success) return false;
  entry->W = llt.solve(Eigen::Matrix3d::Identity());
  entry->K = llt.solve(sbar.transpose()).transpose();
  entry->alpha_u = params.error_bound * params.error_bound * nu / (m * params.range * params.range);
  return entry->W.allFinite() && entry->K.allFinite() && entry->alpha_u > 0 && entry->alpha_u < 1;
}

}  // namespace

TableSchedule::TableSchedule(Table table, std::optional<Interpolation> interpolation, bool allow_uncertified)
    : table_(std::move(table)) {
  if (table_.shard) throw InputError("table: is one shard of a grid; merge the shards first");
  interpolation_ = interpolation.value_or(table_.certification ? table_.certification->interpolation
                                                               : Interpolation::kLinear);
  const bool certified = table_.certification && table_.certification->certified &&
                         table_.certification->interpolation == interpolation_;
  if (!certified && !allow_uncertified) {
    throw InputError("table: not certified for " + ToString(interpolation_) +
                     " interpolation (run almmpc certify, or grid --refine)");
  }
  if (certified) cell_max_eig_ = table_.certification->cell_max_eig;
  values_ = table_.InterpolationValues();
  feasible_ = table_.FeasibleFlags();
}

int TableSchedule::CellIndex(const OperatingPoint<double>& op) const {
  const double two_pi = 2 * M_PI;
  double u = op.heading_rad / two_pi;
  u = (u - std::floor(u)) * table_.phi_points;
  int c_phi = static_cast<int>(std::floor(u));
  if (c_phi >= table_.phi_points || c_phi < 0) c_phi = 0;
  const int c_v = ClampedCell(op.speed_mps, table_.speed), c_d = ClampedCell(op.steer_rad, table_.steer);
  return (c_v * CellsOf(table_.steer) + c_d) * table_.phi_points + c_phi;
}

ScheduleStatus TableSchedule::Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) {
  if (!std::isfinite(op.heading_rad) || !std::isfinite(op.speed_mps) || !std::isfinite(op.steer_rad)) {
    return ScheduleStatus::kUnavailable;
  }
  const InterpolatedValues<double> iv =
      InterpolateTable(values_.data(), feasible_.data(), table_.phi_points, table_.speed, table_.steer,
                       op.heading_rad, op.speed_mps, op.steer_rad, interpolation_);
  if (iv.uses_uncertified_point) return ScheduleStatus::kUnavailable;
  ScheduleEntry<double> candidate;
  if (!EntryFromValues(iv.values, table_.lmi, &candidate)) return ScheduleStatus::kUnavailable;
    // Without a certificate the entry claims none: 0 is never <= −margin.
  candidate.max_eig = cell_max_eig_.empty() ? 0.0 : cell_max_eig_[static_cast<std::size_t>(CellIndex(op))];
  *entry = candidate;
  return iv.clamped ? ScheduleStatus::kClamped : ScheduleStatus::kOk;
}

OnlineLmiSchedule::OnlineLmiSchedule(const LmiParameters& params, const LmiOptions& options)
    : params_(params), options_(options) {}

ScheduleStatus OnlineLmiSchedule::Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) {
  try {
    if (!std::isfinite(op.heading_rad) || !std::isfinite(op.speed_mps) || !std::isfinite(op.steer_rad)) {
      return ScheduleStatus::kUnavailable;
    }
    std::optional<LmiVariables> warm;
    if (previous_) warm = RotateLmiVariables(*previous_, op.heading_rad - previous_heading_rad_);
    last_ = SolveLmi(AssembleLmi(params_, op), options_, solver_, warm ? &*warm : nullptr);
    if (last_.status != LmiStatus::kFeasible) return ScheduleStatus::kUnavailable;
    previous_ = last_.variables;
    previous_heading_rad_ = op.heading_rad;
    entry->W = last_.W;
    entry->K = last_.K;
    entry->alpha_u = last_.alpha_u;
    entry->max_eig = last_.max_eig;
    return ScheduleStatus::kOk;
  } catch (...) {
    return ScheduleStatus::kUnavailable;
  }
}

}  // namespace almmpc
