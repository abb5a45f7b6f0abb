// almmpc — the online controller with a horizon chosen at run time. Short horizons take the
// dense condensed path (horizon/horizon_dense.h), long ones the sparse KKT path (sparse_kkt.h);
// both run the same Algorithm 1 iteration and give the same U to rounding.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "horizon/horizon_dense.h"
#include "horizon/sparse_kkt.h"
#include "online/controller.h"

namespace almmpc {

/// Which linear algebra solves (36).
enum class HorizonPath : std::uint8_t {
  kAuto = 0,    ///< dense below HorizonController::kSparseFrom, sparse from it on.
  kDense = 1,   ///< condensed 2p×2p Cholesky, O(p³) per iteration.
  kSparse = 2,  ///< KKT system with LDL in an AMD ordering, O(p) per iteration.
};

inline constexpr std::array<const char*, 3> kHorizonPathNames{"auto", "dense", "sparse"};
static_assert(NamesEveryValue(kHorizonPathNames, HorizonPath::kSparse));
inline const char* HorizonPathName(HorizonPath path) { return EnumName(path, kHorizonPathNames, "unknown"); }

/// Whether a HorizonController was constructed ready to step.
enum class HorizonControllerStatus : std::uint8_t {
  kOk = 0,
  kHorizonOutOfRange = 1,  ///< the horizon is outside [1, kMaxHorizon]: nothing was allocated.
  kInvalidConfig = 2,  ///< IsValid() fails, or another solver, input limits, the observer or first_input_uncertainty.
};

inline constexpr std::array<const char*, 3> kHorizonControllerStatusNames{"ok", "horizon-out-of-range",
                                                                          "invalid-config"};
static_assert(NamesEveryValue(kHorizonControllerStatusNames, HorizonControllerStatus::kInvalidConfig));
inline const char* HorizonControllerStatusName(HorizonControllerStatus status) {
  return EnumName(status, kHorizonControllerStatusNames, "unknown");
}

/// The outcome of HorizonController::Step: the StepOutcome of every controller (its sequence of
/// run-time length is HorizonController::Sequence()).
using HorizonStepResult = StepOutcome<double>;

/// The controller of the paper with Algorithm 1 for a horizon p given at construction (1 ≤ p ≤
/// kMaxHorizon). Construction never throws: it allocates every buffer of the chosen path, and
/// status() says whether the controller can step (a horizon out of range allocates nothing and
/// is kHorizonOutOfRange). Step never throws, never allocates and never returns NaN (statuses
/// and fallbacks as Controller::Step; a controller that is not ok() steps kInvalidConfig with the
/// zero correction). Only the `alm` solver runs here: a configuration with another solver, or
/// with input limits, is kInvalidConfig (the exact, structured and nominal solvers and the
/// limits are in Controller<P>).
class HorizonController {
 public:
  static constexpr int kSparseFrom = 16;  ///< kAuto: the horizon from which the sparse path runs.
  static constexpr int kMaxHorizon = almmpc::kMaxHorizon;

  HorizonController(const ControllerConfig<double>& config, Schedule<double>& schedule, int horizon,
                    HorizonPath path = HorizonPath::kAuto);

  HorizonStepResult Step(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                         bool measurement_ok);

  int horizon() const { return horizon_; }
  HorizonPath path() const { return path_; }  ///< kDense or kSparse (kAuto resolved).
  bool config_valid() const { return config_valid_; }
  HorizonControllerStatus status() const { return status_; }
  bool ok() const { return status_ == HorizonControllerStatus::kOk; }
  /// U of the last step (2p; empty when not ok()): the solver's sequence after kOk, [u; 0] after
  /// a fallback.
  const Eigen::VectorXd& Sequence() const { return sequence_; }

 private:
  ControllerConfig<double> config_;
  Schedule<double>* schedule_;
  int horizon_;
  HorizonPath path_;
  bool config_valid_;
  HorizonControllerStatus status_;
  NormEstimator<double> norm_;
  std::unique_ptr<DenseHorizonAlm<double>> dense_;
  std::unique_ptr<SparseHorizonAlm> sparse_;
  HorizonModel<double> model_{};
  Eigen::VectorXd sequence_;
};

}  // namespace almmpc
