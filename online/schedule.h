// almmpc — the gain schedule the online controller reads at every step: W, α_u and K of
// Theorem 1 for the current operating point (φ_d, v_d, δ_d).
#pragma once

#include <array>
#include <cstdint>

#include "online/enum_names.h"
#include "online/model.h"

namespace almmpc {

/// What a schedule knows at one operating point (the solution of LMI (19) there, or its
/// interpolation).
template <typename Scalar>
struct ScheduleEntry {
  StateMatrix<Scalar> W = StateMatrix<Scalar>::Identity();  ///< terminal weight W = W̄⁻¹ (3×3).
  Scalar alpha_u{0};                                        ///< quantizer parameter, 0 < α_u < 1.
  GainMatrix<Scalar> K = GainMatrix<Scalar>::Zero();        ///< certified gain K = S̄ W̄⁻¹ (2×3).
  Scalar max_eig{0};  ///< certificate: largest eigenvalue of LMI (19) at the entry (< 0).
};

enum class ScheduleStatus : std::uint8_t {
  kOk = 0,           ///< inside the table (or solved online): the entry is certified.
  kClamped = 1,      ///< outside the table's speed/steer range: the entry of the nearest edge.
  kUnavailable = 2,  ///< no certified entry (solve failed, infeasible): do not use the entry.
};

/// The name of a schedule status, as `almmpc step` prints it.
inline constexpr std::array<const char*, 3> kScheduleStatusNames{"ok", "clamped", "unavailable"};
static_assert(NamesEveryValue(kScheduleStatusNames, ScheduleStatus::kUnavailable));
inline const char* ScheduleStatusName(ScheduleStatus status) { return EnumName(status, kScheduleStatusNames); }

/// The schedule interface. Implementations: a table file (offline/), generated code
/// (generated/, through an adapter) and LMI (19) solved at every step (offline/).
/// `Lookup` never throws; it may keep state (warm starts), hence non-const.
template <typename Scalar>
class Schedule {
 public:
  virtual ~Schedule() = default;
  virtual ScheduleStatus Lookup(const OperatingPoint<Scalar>& op, ScheduleEntry<Scalar>* entry) = 0;
};

}  // namespace almmpc
