#include "offline/lmi/online_lmi_schedule.h"

#include <cmath>
#include <exception>
#include <string>
#include <utility>

namespace almmpc {

OnlineLmiSchedule::OnlineLmiSchedule(const LmiParameters& params, const LmiOptions& options)
    : params_(params), options_(options) {}

ScheduleStatus OnlineLmiSchedule::Fail(std::string why) {
  ++failed_;
  last_error_ = std::move(why);
  if (first_error_.empty()) first_error_ = last_error_;
  return ScheduleStatus::kUnavailable;
}

ScheduleStatus OnlineLmiSchedule::Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) {
  last_error_.clear();
  ++lookups_;
  try {
    if (!std::isfinite(op.heading_rad) || !std::isfinite(op.speed_mps) || !std::isfinite(op.steer_rad)) {
      return Fail("the operating point is not finite");
    }
    std::optional<LmiVariables> warm;
    if (previous_) warm = RotateLmiVariables(*previous_, op.heading_rad - previous_heading_rad_);
    last_ = SolveLmi(AssembleLmi(params_, op), options_, solver_, warm ? &*warm : nullptr);
    if (last_.status != LmiStatus::kFeasible) {
      return Fail("LMI (19) is " + ToString(last_.status) + " at (phi " + std::to_string(op.heading_rad) + ", v " +
                  std::to_string(op.speed_mps) + ", delta " + std::to_string(op.steer_rad) + ")" +
                  (last_.detail.empty() ? "" : ": " + last_.detail));
    }
    previous_ = last_.variables;
    previous_heading_rad_ = op.heading_rad;
    entry->W = last_.W;
    entry->K = last_.K;
    entry->alpha_u = last_.alpha_u;
    entry->max_eig = last_.max_eig;
    return ScheduleStatus::kOk;
  } catch (const std::exception& e) {
    return Fail(std::string("the LMI solver threw: ") + e.what());
  } catch (...) {
    return Fail("the LMI solver threw an exception that is not a std::exception");
  }
}

}  // namespace almmpc
