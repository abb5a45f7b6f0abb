// almmpc — LMI (19) solved at every step (the paper's way), as a schedule: the reference the
// table is compared against.
#pragma once

#include <optional>
#include <string>

#include "offline/barrier_solver.h"
#include "offline/lmi_solver.h"
#include "online/schedule.h"

namespace almmpc {

/// Solves LMI (19) at the current operating point at every lookup, warm-started from the
/// previous solution rotated by the heading change. Not real-time: this is the reference the
/// table is compared against. Lookup never throws (a failed solve is kUnavailable).
class OnlineLmiSchedule final : public Schedule<double> {
 public:
  OnlineLmiSchedule(const LmiParameters& params, const LmiOptions& options);
  ScheduleStatus Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) override;
  /// The last solve's statistics (iterations, time, status).
  const LmiSolution& last_solution() const { return last_; }
  /// Why the last lookup threw inside the solver (empty when it did not).
  const std::string& last_error() const { return last_error_; }

 private:
  LmiParameters params_;
  LmiOptions options_;
  BarrierSolver solver_;
  LmiSolution last_;
  std::optional<LmiVariables> previous_;
  double previous_heading_rad_ = 0;
  std::string last_error_;
};

}  // namespace almmpc
