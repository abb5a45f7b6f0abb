// almmpc — adapter that makes a generated table (almmpc codegen) a Schedule: no glue code.
#pragma once

#include "online/schedule.h"

namespace almmpc {

/// `GeneratedTable` is a struct emitted by `almmpc codegen` (its Scalar, Result and static
/// Lookup). Lookup never allocates or throws.
template <typename GeneratedTable>
class GeneratedSchedule final : public Schedule<typename GeneratedTable::Scalar> {
 public:
  using Scalar = typename GeneratedTable::Scalar;
  ScheduleStatus Lookup(const OperatingPoint<Scalar>& op, ScheduleEntry<Scalar>* entry) override {
    const typename GeneratedTable::Result r = GeneratedTable::Lookup(op.heading_rad, op.speed_mps, op.steer_rad);
    if (!r.valid) return ScheduleStatus::kUnavailable;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) entry->W(i, j) = r.W[i * 3 + j];
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j) entry->K(i, j) = r.K[i * 3 + j];
    entry->alpha_u = r.alpha_u;
    entry->max_eig = r.max_eig;
    return r.clamped ? ScheduleStatus::kClamped : ScheduleStatus::kOk;
  }
};

}  // namespace almmpc
