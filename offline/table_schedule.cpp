#include "offline/table_schedule.h"

#include <cmath>

#include "offline/input_error.h"
#include "online/generated_schedule.h"

namespace almmpc {

TableSchedule::TableSchedule(Table table, std::optional<Interpolation> interpolation, bool allow_uncertified)
    : table_(std::move(table)) {
  if (table_.shard) throw InputError("table: is one shard of a grid; merge the shards first");
  interpolation_ =
      interpolation.value_or(table_.certification ? table_.certification->interpolation : Interpolation::kLinear);
  const bool certified =
      table_.certification && table_.certification->certified && table_.certification->interpolation == interpolation_;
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

OnlineLmiSchedule::OnlineLmiSchedule(const LmiParameters& params, const LmiOptions& options)
    : params_(params), options_(options) {}

ScheduleStatus OnlineLmiSchedule::Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) {
  last_error_.clear();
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
  } catch (const std::exception& e) {
    last_error_ = e.what();  // kept, not lost: the caller may report it
    return ScheduleStatus::kUnavailable;
  } catch (...) {
    last_error_ = "unknown exception";
    return ScheduleStatus::kUnavailable;
  }
}

}  // namespace almmpc
