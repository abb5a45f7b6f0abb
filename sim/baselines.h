// almmpc — peer controllers for the same closed loop as the MPC: pure pursuit, Stanley and a
// discrete LQR on (3)–(4). Each returns the MPC's StepResult, so SimulateWith runs them
// unchanged, and each transmits through the same dynamic quantiser and the same limits' box.
// Equations, default gains and their sources: docs/benchmark.md.
#pragma once

#include <array>

#include <memory>
#include <string>

#include "offline/scenario/path_reference.h"
#include "offline/scenario/scenario.h"
#include "online/controller.h"
#include "online/enum_names.h"
#include "online/schedule.h"

namespace almmpc {

/// Which controller closes the loop: the paper's MPC, or one of the peer baselines of
/// sim/baselines.h (docs/benchmark.md).
enum class ControllerKind { kMpc, kPurePursuit, kStanley, kLqr };

inline constexpr std::array<const char*, 4> kControllerNames{"mpc", "pure-pursuit", "stanley", "lqr"};
static_assert(NamesEveryValue(kControllerNames, ControllerKind::kLqr));
/// "mpc", "pure-pursuit", "stanley", "lqr".
inline const char* ControllerName(ControllerKind kind) { return EnumName(kind, kControllerNames); }
/// The kind of a name; throws InputError naming `option` and listing the names.
ControllerKind ParseControllerKind(const std::string& text, const std::string& option = "--controller");

/// Pure pursuit: lookahead l_d = clamp(k_v v_d, l_min, l_max). Defaults: Autoware Universe's
/// autoware_pure_pursuit (ld_velocity_ratio 2.4 s, min_lookahead_distance 4.35 m,
/// max_lookahead_distance 15 m).
struct PurePursuitGains {
  double lookahead_ratio_s = 2.4;
  double lookahead_min_m = 4.35;
  double lookahead_max_m = 15.0;
};

/// Stanley: δ = θ_e + atan2(k e_fa, v_soft + v). k = 0.5 is the PythonRobotics default
/// (stanley_controller, "control gain"); the softening speed v_soft of "Autonomous automobile
/// trajectory tracking for off-road driving" (ACC 2007) is set to 1 m/s here (a choice, see
/// docs/benchmark.md).
struct StanleyGains {
  double gain_per_s = 0.5;           ///< k (1/s: k e / v is dimensionless)
  double softening_speed_mps = 1.0;  ///< v_soft
};

/// The DARE solver of the LQR baseline (structure-preserving doubling, then a residual check).
struct LqrOptions {
  int max_iterations = 64;   ///< doubling steps (each squares the convergence factor)
  double tolerance = 1e-13;  ///< relative change of P at which the doubling stops
};

/// The LQR's weights relative to the scenario's (10): Q = diag(Q1) with its x, y entries times
/// `position_weight_scale`, R = `input_weight_scale` diag(Q2). Defaults 1: the MPC's own weights.
struct LqrWeights {
  double position_weight_scale = 1.0;
  double input_weight_scale = 1.0;

  /// diag(Q) and diag(R) of the LQR for the scenario's Q1 and Q2, scaled as above.
  std::array<double, 3> Q(const std::array<double, 3>& q1) const {
    return {position_weight_scale * q1[0], position_weight_scale * q1[1], q1[2]};
  }
  std::array<double, 2> R(const std::array<double, 2>& q2) const {
    return {input_weight_scale * q2[0], input_weight_scale * q2[1]};
  }
};

struct BaselineGains {
  PurePursuitGains pure_pursuit;
  StanleyGains stanley;
  LqrOptions lqr;
  LqrWeights lqr_weights;
};

/// Sets one gain from "name=value" (simulate --gain): names pure-pursuit.lookahead_ratio_s,
/// pure-pursuit.lookahead_min_m, pure-pursuit.lookahead_max_m, stanley.gain_per_s,
/// stanley.softening_speed_mps, lqr.position_weight_scale, lqr.input_weight_scale. The value must
/// be finite and > 0. Throws InputError naming the assignment and the rule.
void SetBaselineGain(const std::string& assignment, BaselineGains* gains);
/// Throws InputError unless pure pursuit's lookahead_min_m <= lookahead_max_m.
void CheckBaselineGains(const BaselineGains& gains);

/// The solution of the discrete algebraic Riccati equation
///   P = Q + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA,   K = −(R + BᵀPB)⁻¹ BᵀPA   (u = K x).
struct DareSolution {
  StateMatrix<double> P = StateMatrix<double>::Zero();
  GainMatrix<double> K = GainMatrix<double>::Zero();
  int iterations = 0;
  /// ‖Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA − P‖_F / max(1, ‖P‖_F).
  double relative_residual = 0;
  bool converged = false;
};

/// Solves the DARE by the structure-preserving doubling algorithm
///   A₀ = A, G₀ = B R⁻¹ Bᵀ, H₀ = Q;  S = (I + G_k H_k)⁻¹:
///   A_{k+1} = A_k S A_k,  G_{k+1} = G_k + A_k S G_k A_kᵀ,  H_{k+1} = H_k + A_kᵀ H_k S A_k,
/// H_k → P quadratically when (A, B) is stabilisable and (A, Q^{1/2}) detectable.
DareSolution SolveDare(const StateMatrix<double>& a, const InputMatrix<double>& b, const StateMatrix<double>& q,
                       const Eigen::Matrix2d& r, const LqrOptions& options = {});

/// Pure pursuit's steering for a target at distance d (> 0) seen at angle α from the heading:
/// δ = atan(2 l sin α / d), the steering of the arc through the rear axle and the target.
double PurePursuitSteer(double wheelbase_m, double alpha_rad, double distance_m);

/// Stanley's steering: δ = θ_e + atan2(k e_fa, v_soft + v), θ_e = path heading − vehicle heading
/// at the point closest to the front axle, e_fa > 0 when the front axle is to the RIGHT of the
/// path (so a vehicle left of the path, e_fa < 0, steers right, δ < 0).
double StanleySteer(double heading_error_rad, double cross_track_m, double speed_mps, const StanleyGains& gains);

/// One of the baseline controllers in the closed loop. The vehicle pose is the reference pose
/// plus the measured error x (the MPC's information). Per step:
///  - measurement_ok: the law gives the absolute command (v_e, δ_e); the correction
///    u = (v_e − v_d, δ_e − δ_d) is quantised by QuantizeInput(u, α_u, Δ_u, M_u) with α_u of the
///    schedule's lookup at the operating point (the MPC's channel), then kept in FirstInputBox
///    with the previous steering (KeepWithinLimits; `projected` reports it). Status kOk.
///  - measurement dropout: HOLDS the last command: δ_e = the previously applied steering,
///    v_e = the last transmitted speed; u and u_quantized are that command minus (v_d, δ_d),
///    α_u is reported 0 (nothing new is transmitted, no quantisation error is added), status
///    kMeasurementDropout. The simulator does not cut this input (SimulateWith's hold mode).
///  - an unusable schedule entry: α_u is unknown, the command is transmitted unquantised
///    (status kScheduleUnavailable); a non-finite x holds the last command (kNonFiniteError).
///  - an LQR whose DARE did not converge (SolveDare's `converged`): the zero correction, status
///    kSolverFallback, fallback kZeroCorrection, solver status kSingular.
/// `solver` stats: iterations = DARE doubling steps (LQR), 0 otherwise; U = [u; 0].
class BaselineController {
 public:
  /// `law`: kPurePursuit, kStanley or kLqr; throws InputError for kMpc.
  BaselineController(ControllerKind law, const Scenario& scenario, Schedule<double>& schedule, double track_span_s,
                     const BaselineGains& gains = {});
  StepResult<2, double> Step(const ReferenceSample<double>& ref, const StateVector<double>& measured_error,
                             bool measurement_ok, double previous_steer_rad);
  /// The last LQR solution (zero before the first LQR step).
  const DareSolution& last_dare() const { return dare_; }

 private:
  InputVector<double> Command(const ReferenceSample<double>& ref, const StateVector<double>& x, int* iterations);

  ControllerKind law_;
  const Scenario* scenario_;
  Schedule<double>* schedule_;
  ControllerConfig<double> config_;
  BaselineGains gains_;
  std::shared_ptr<const PathReference> path_;
  double rear_hint_m_ = 0;
  double front_hint_m_ = 0;
  bool have_command_ = false;
  double held_speed_mps_ = 0;
  DareSolution dare_;
  OperatingPoint<double> dare_op_{};
  bool have_dare_ = false;
};

}  // namespace almmpc
