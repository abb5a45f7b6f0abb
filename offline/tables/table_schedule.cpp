#include "offline/tables/table_schedule.h"

#include "offline/scenario/input_error.h"
#include "online/generated_schedule.h"

namespace almmpc {
namespace {

template <typename Scalar>
std::vector<Scalar> Rounded(const std::vector<double>& values) {
  return std::vector<Scalar>(values.begin(), values.end());
}

}  // namespace

template <typename Scalar>
BasicTableSchedule<Scalar>::BasicTableSchedule(Table table, std::optional<Interpolation> interpolation,
                                               bool allow_uncertified)
    : table_(std::move(table)) {
  if (table_.shard) throw InputError("table: is one shard of a grid; merge the shards first");
  interpolation_ = interpolation.value_or(table_.CertifiedInterpolation());
  const bool certified = table_.CertifiedFor(interpolation_);
  if (!certified && !allow_uncertified) {
    throw InputError("table: not certified for " + ToString(interpolation_) +
                     " interpolation (run almmpc certify, or grid --refine)");
  }
  if (certified) cell_max_eig_ = Rounded<Scalar>(table_.certification->cell_max_eig);
  values_ = Rounded<Scalar>(table_.InterpolationValues());
  feasible_ = table_.FeasibleFlags();
  // The view of Table::View, its numbers in Scalar (the axes as codegen prints them).
  const std::vector<double> no_cells;
  const TableView<double> v = table_.View({}, feasible_, &no_cells, interpolation_);
  view_.values = values_.data();
  view_.feasible = feasible_.data();
  view_.cell_max_eig = cell_max_eig_.empty() ? nullptr : cell_max_eig_.data();
  view_.heading = v.heading;
  view_.phi_points = v.phi_points;
  view_.speed = {static_cast<Scalar>(v.speed.min), static_cast<Scalar>(v.speed.max), v.speed.points};
  view_.steer = {static_cast<Scalar>(v.steer.min), static_cast<Scalar>(v.steer.max), v.steer.points};
  view_.scheme = v.scheme;
  view_.error_bound = static_cast<Scalar>(v.error_bound);
  view_.range = static_cast<Scalar>(v.range);
}

template <typename Scalar>
ScheduleStatus BasicTableSchedule<Scalar>::Lookup(const OperatingPoint<Scalar>& op, ScheduleEntry<Scalar>* entry) {
  return EntryFromLookup(LookupTable(view_, op.heading_rad, op.speed_mps, op.steer_rad), entry);
}

template class BasicTableSchedule<double>;
template class BasicTableSchedule<float>;

}  // namespace almmpc
