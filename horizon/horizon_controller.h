// almmpc — the online controller with a horizon chosen at run time. Short horizons take the
// dense condensed path (horizon/horizon_dense.h), long ones the Riccati recursion (riccati.h);
// the sparse KKT path (sparse_kkt.h) is the independent check of both. All run the same
// Algorithm 1 iteration and give the same U to rounding.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "horizon/horizon_dense.h"
#include "horizon/horizon_limits.h"
#include "horizon/riccati.h"
#include "horizon/sparse_kkt.h"
#include "online/controller.h"

namespace almmpc {

/// Which linear algebra solves (36).
enum class HorizonPath : std::uint8_t {
  kAuto = 0,     ///< dense below HorizonController::kRiccatiFrom, Riccati from it on.
  kDense = 1,    ///< condensed 2p×2p Cholesky, O(p³) per iteration.
  kSparse = 2,   ///< KKT system with LDL in an AMD ordering, O(p) per iteration.
  kRiccati = 3,  ///< the Riccati recursion along the stages, O(p) per iteration with 3×3 blocks.
};

inline constexpr std::array<const char*, 4> kHorizonPathNames{"auto", "dense", "sparse", "riccati"};
static_assert(NamesEveryValue(kHorizonPathNames, HorizonPath::kRiccati));
inline const char* HorizonPathName(HorizonPath path) { return EnumName(path, kHorizonPathNames, "unknown"); }

/// Whether a HorizonController was constructed ready to step.
enum class HorizonControllerStatus : std::uint8_t {
  kOk = 0,
  kHorizonOutOfRange = 1,  ///< the horizon is outside [1, kMaxHorizon]: nothing was allocated.
  kInvalidConfig = 2,      ///< IsValid() fails, or another solver than alm and newton, or the observer.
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
/// zero correction). Two solvers run here: `alm` (Algorithm 1, either safeguard; `bracket` is the
/// one that an active limit cannot trap) and `newton`, the exact multiplier by the bracketed Newton
/// iteration on ψ of horizon/horizon_secant.h (RunSecantLoop: config.newton's bounds, warm-started from the last
/// step's λ*). A configuration with another solver, or with the slip observer, is kInvalidConfig
/// (the exact, structured and nominal solvers and the observer are in Controller<P>). With config.limits every stage carries the limits' rows (HorizonLimits, the QP
/// warm-started from the last solve's active set), as in Controller<P>, and the transmitted input
/// is kept in the first input's box. first_input_uncertainty takes f = g‖F_0‖₂ as Controller<P>.
class HorizonController {
 public:
  static constexpr int kRiccatiFrom = 8;  ///< kAuto: the horizon from which the Riccati path runs.
  static constexpr int kMaxHorizon = almmpc::kMaxHorizon;

  HorizonController(const ControllerConfig<double>& config, Schedule<double>& schedule, int horizon,
                    HorizonPath path = HorizonPath::kAuto);

  /// One step, as Controller::Step without `measured`: `previous_steer_rad` is the steering
  /// applied at the previous sample (NaN: unknown, no rate row on the first input); `preview`
  /// (p samples of the reference at k+1, …, k+p; null: none) runs the prediction along the path
  /// as Controller<P> does: stage i's A_i, B_i and limit rows at the sample k+i, W at k+p (the
  /// current entry's where the schedule has none there), α_u, K and the quantiser the current
  /// entry's; with config.prediction_step m > 1 the samples k+1, k+1+m, …, k+1+(p−1)m, as
  /// Controller<P>. A non-finite preview sample is kInvalidReference.
  HorizonStepResult Step(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                         bool measurement_ok, double previous_steer_rad = std::numeric_limits<double>::quiet_NaN(),
                         const ReferenceSample<double>* preview = nullptr);

  int horizon() const { return horizon_; }
  HorizonPath path() const { return path_; }  ///< kDense, kSparse or kRiccati (kAuto resolved).
  bool config_valid() const { return config_valid_; }
  HorizonControllerStatus status() const { return status_; }
  bool ok() const { return status_ == HorizonControllerStatus::kOk; }
  /// U of the last step (2p; empty when not ok()): the solver's sequence after kOk, [u; 0] after
  /// a fallback.
  const Eigen::VectorXd& Sequence() const { return sequence_; }
  /// The limits' rows and the last QP (empty without config.limits).
  const HorizonLimits* limits() const { return limits_.get(); }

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
  std::unique_ptr<RiccatiHorizonAlm> riccati_;
  std::unique_ptr<HorizonLimits> limits_;
  Eigen::VectorXd stage_speeds_, stage_steers_;  // the limits' centres, p each
  std::vector<StateMatrix<double>> stage_A_;     // the preview's stages, p each
  std::vector<InputMatrix<double>> stage_B_;
  // The step without the first-input box: the checks, the model, the solve or its fallback.
  void Solve(const ReferenceSample<double>& ref, const StateVector<double>& measured_error, bool measurement_ok,
             double previous_steer_rad, const ReferenceSample<double>* preview, HorizonStepResult* out);

  HorizonModel<double> model_{};
  Eigen::VectorXd sequence_;
  double warm_ratio_ = std::numeric_limits<double>::quiet_NaN();  // newton: the last λ*'s offset over λ_low
};

}  // namespace almmpc
