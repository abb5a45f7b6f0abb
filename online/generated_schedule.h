// almmpc — adapter that makes a generated table (almmpc codegen) a Schedule: no glue code.
#pragma once

#include "online/schedule.h"

namespace almmpc {

/// Copies a lookup result (TableLookupResult or a generated table's Result, which is the same
/// type) into a schedule entry; the status says whether it may be used.
template <typename Result, typename Scalar>
ScheduleStatus EntryFromLookup(const Result& r, ScheduleEntry<Scalar>* entry) {
  if (!r.valid) return ScheduleStatus::kUnavailable;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) entry->W(i, j) = r.W[i * 3 + j];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) entry->K(i, j) = r.K[i * 3 + j];
  entry->alpha_u = r.alpha_u;
  entry->max_eig = r.max_eig;
  return r.clamped ? ScheduleStatus::kClamped : ScheduleStatus::kOk;
}

/// `GeneratedTable` is a struct emitted by `almmpc codegen` (its Scalar, Result and static
/// Lookup). Lookup never allocates or throws.
template <typename GeneratedTable>
class GeneratedSchedule final : public Schedule<typename GeneratedTable::Scalar> {
 public:
  using Scalar = typename GeneratedTable::Scalar;
  ScheduleStatus Lookup(const OperatingPoint<Scalar>& op, ScheduleEntry<Scalar>* entry) override {
    return EntryFromLookup(GeneratedTable::Lookup(op.heading_rad, op.speed_mps, op.steer_rad), entry);
  }
};

}  // namespace almmpc
