#include "offline/online_lmi_schedule.h"

#include <cmath>
#include <exception>

namespace almmpc {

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
