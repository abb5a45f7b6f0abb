#include "offline/tables/table_schedule.h"

#include "offline/scenario/input_error.h"
#include "online/generated_schedule.h"

namespace almmpc {

TableSchedule::TableSchedule(Table table, std::optional<Interpolation> interpolation, bool allow_uncertified)
    : table_(std::move(table)) {
  if (table_.shard) throw InputError("table: is one shard of a grid; merge the shards first");
  interpolation_ = interpolation.value_or(table_.CertifiedInterpolation());
  const bool certified = table_.CertifiedFor(interpolation_);
  if (!certified && !allow_uncertified) {
    throw InputError("table: not certified for " + ToString(interpolation_) +
                     " interpolation (run almmpc certify, or grid --refine)");
  }
  if (certified) cell_max_eig_ = table_.certification->cell_max_eig;
  values_ = table_.InterpolationValues();
  feasible_ = table_.FeasibleFlags();
}

ScheduleStatus TableSchedule::Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) {
  const TableView<double> view = table_.View(values_, feasible_, &cell_max_eig_, interpolation_);
  return EntryFromLookup(LookupTable(view, op.heading_rad, op.speed_mps, op.steer_rad), entry);
}

}  // namespace almmpc
