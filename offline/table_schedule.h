// almmpc — the schedules that the offline side provides: a table file, and LMI (19) solved
// at every step (the paper's way).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "offline/barrier_solver.h"
#include "offline/lmi_solver.h"
#include "offline/table.h"
#include "online/schedule.h"

namespace almmpc {

/// Reads W, α_u and K from a certified table through LookupTable (online/table_interpolation.h),
/// the same code the generated headers contain. Lookup never allocates or throws.
class TableSchedule final : public Schedule<double> {
 public:
  /// Throws InputError if the table is a shard or is not certified for `interpolation`
  /// (pass allow_uncertified to use it anyway, e.g. to study a coarse table).
  explicit TableSchedule(Table table, std::optional<Interpolation> interpolation = std::nullopt,
                         bool allow_uncertified = false);
  ScheduleStatus Lookup(const OperatingPoint<double>& op, ScheduleEntry<double>* entry) override;
  const Table& table() const { return table_; }
  Interpolation interpolation() const { return interpolation_; }

 private:
  Table table_;
  Interpolation interpolation_;
  std::vector<double> values_;
  std::vector<std::uint8_t> feasible_;
  std::vector<double> cell_max_eig_;  ///< certified per-cell margin (empty if uncertified)
};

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
