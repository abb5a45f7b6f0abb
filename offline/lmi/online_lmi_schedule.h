// almmpc — LMI (19) solved at every step (the paper's way), as a schedule: the reference the
// table is compared against.
#pragma once

#include <optional>
#include <string>

#include "offline/lmi/barrier_solver.h"
#include "offline/lmi/lmi_solver.h"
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
  /// Why the last lookup gave kUnavailable: the solver's exception, or the status and detail
  /// of a solve that was not feasible (empty when the last lookup was ok).
  const std::string& last_error() const { return last_error_; }
  /// Lookups so far, and those that gave kUnavailable (a non-finite operating point, a solve that
  /// was not feasible, or an exception inside the solver).
  int lookups() const { return lookups_; }
  int failed_lookups() const { return failed_; }
  /// last_error() of the first failed lookup (empty when none failed).
  const std::string& first_error() const { return first_error_; }

 private:
  LmiParameters params_;
  LmiOptions options_;
  BarrierSolver solver_;
  LmiSolution last_;
  std::optional<LmiVariables> previous_;
  double previous_heading_rad_ = 0;
  std::string last_error_;
  std::string first_error_;
  int lookups_ = 0;
  int failed_ = 0;

  ScheduleStatus Fail(std::string why);
};

}  // namespace almmpc
