// almmpc — the closed loop's trace: one row per control step, and its CSV form (sim/simulator.h
// fills it; sim/run_summary.h and sim/gates.h read it).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace almmpc {

/// TraceRow::zeroed bits.
inline constexpr int kZeroedSpeed = 1;
inline constexpr int kZeroedSteer = 2;

/// One control step of the trace.
struct TraceRow {
  double t_s = 0;
  std::array<double, 3> reference{};  ///< x_d, y_d, φ_d
  std::array<double, 3> vehicle{};    ///< x_e, y_e, φ_e
  std::array<double, 3> error{};      ///< x = e − d (heading wrapped)
  std::array<double, 2> u{};          ///< controller's correction
  double reference_speed_mps = 0;     ///< v_d
  double reference_steer_rad = 0;     ///< δ_d
  double speed_mps = 0;               ///< v_e actually applied
  double steer_rad = 0;               ///< δ_e actually applied
  int gamma = 1;                      ///< γ(k)
  double mu = 0;
  double lambda = 0;
  double lambda_lower = 0;          ///< λ_low = γ̄‖Q_w‖ of the step (not written to the trace)
  bool lambda_at_infinity = false;  ///< the solver's outcome was λ* = ∞ (U* = 0; not written)
  /// Bits kZeroedSpeed, kZeroedSteer: that component of the correction u was nonzero and the
  /// quantiser's q_u(u) rounded it to zero (not written). One μ of (15) serves both components, so
  /// a steering correction below about 8 % of the speed correction is not transmitted.
  int zeroed = 0;
  int iterations = 0;
  double cost = 0;  ///< J of (18) for the controller's sequence (γ = 1, Û = 0)
  std::string status;
  double step_time_s = 0;
  std::array<double, 9> W{};  ///< schedule's W (row-major)
  double alpha_u = 0;
  double track_s_m = 0;                ///< arc length of the closest track point (reference_track.h)
  double lateral_error_m = 0;          ///< signed distance to the track, > 0 left
  double track_heading_error_rad = 0;  ///< vehicle heading − track heading at the closest point
  int schedule_status = 0;             ///< ScheduleStatus of the lookup (1: clamped)
  int limits_active = 0;               ///< LimitFlag bits of the step
  int projected = 0;                   ///< the transmitted input was moved into the limits' box
  double track_progress_m = 0;         ///< arc length travelled along the track (over laps)
  double steer_rate_radps = 0;         ///< (δ_e − δ_e of the previous sample)/T of the applied steering
  /// Δδ of the slip feedforward and observer (StepOutcome::steer_feedforward_rad): δ_e = δ_d + Δδ + u.
  double steer_feedforward_rad = 0;
  /// The heading offset the error was taken against (StepOutcome::heading_offset_rad).
  double heading_offset_rad = 0;
};

struct SimulationResult {
  std::vector<TraceRow> trace;
  nlohmann::json summary;
};

/// Writes the trace as CSV (header line, one row per step).
std::string TraceCsv(const std::vector<TraceRow>& trace);

}  // namespace almmpc
