// almmpc — the schedule read from a table file (almmpc grid). LMI (19) solved at every step
// is OnlineLmiSchedule (offline/lmi/online_lmi_schedule.h).
#pragma once

#include <optional>
#include <vector>

// bench/almmpc_bench.cpp still reaches OnlineLmiSchedule through this header; drop this include
// once it includes offline/lmi/online_lmi_schedule.h itself.
#include "offline/lmi/online_lmi_schedule.h"
#include "offline/tables/table.h"
#include "online/schedule.h"

namespace almmpc {

/// Reads W, α_u and K from a certified table through LookupTable (online/table_interpolation.h),
/// the same code the generated headers contain. Lookup never allocates or throws. In float, the
/// table's numbers are rounded to float as `almmpc codegen --scalar float` prints them, so the
/// lookup is the float firmware's (what `simulate --scalar float` runs).
template <typename Scalar>
class BasicTableSchedule final : public Schedule<Scalar> {
 public:
  /// Throws InputError if the table is a shard or is not certified for `interpolation`
  /// (pass allow_uncertified to use it anyway, e.g. to study a coarse table).
  explicit BasicTableSchedule(Table table, std::optional<Interpolation> interpolation = std::nullopt,
                              bool allow_uncertified = false);
  // The view points into the vectors: not copied or moved.
  BasicTableSchedule(const BasicTableSchedule&) = delete;
  BasicTableSchedule& operator=(const BasicTableSchedule&) = delete;
  ScheduleStatus Lookup(const OperatingPoint<Scalar>& op, ScheduleEntry<Scalar>* entry) override;
  const Table& table() const { return table_; }
  Interpolation interpolation() const { return interpolation_; }

 private:
  Table table_;
  Interpolation interpolation_;
  std::vector<Scalar> values_;
  std::vector<std::uint8_t> feasible_;
  std::vector<Scalar> cell_max_eig_;  ///< certified per-cell margin (empty if uncertified)
  TableView<Scalar> view_;
};

using TableSchedule = BasicTableSchedule<double>;
extern template class BasicTableSchedule<double>;
extern template class BasicTableSchedule<float>;

}  // namespace almmpc
