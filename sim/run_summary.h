// almmpc — the closed loop's summary: the time-indexed error, the solver's figures, and what the run
// measured against the track, the limits and the gates (the keys of docs/tracking.md's summary).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/scenario/scenario.h"
#include "sim/reference_track.h"
#include "sim/simulator.h"
#include "sim/trace.h"

namespace almmpc {

/// The settled lateral error (summary lateral_error_m.settled_rms) is taken from the first sample
/// whose lateral error is within this band (m) to the end of the run.
inline constexpr double kSettledBandM = 0.1;

/// The steady lateral error (summary lateral_error_m.steady_rms) is taken over the samples after
/// this fraction of the run's samples, to the end: issue 21's second reading of "after the initial
/// transient", which, unlike the band, leaves out the tail of the join as well.
inline constexpr double kSteadyFromFraction = 0.1;

/// What the run measures against the track and the limits, besides the time-indexed error.
struct TrackTotals {
  double lateral_sq = 0, lateral_max = 0, heading_sq = 0, heading_max = 0;
  double steer_max = 0, steer_rate_max = 0;
  int command_violations = 0, solver_violations = 0, actuator_clamps = 0, projected = 0, clamped = 0;
  bool aborted = false;
  std::string abort_reason;
  double abort_time_s = 0;

  /// Adds a row's track errors, applied steering (and rate), and whether it was projected or its
  /// lookup clamped.
  void Add(const TraceRow& row);
};

/// The time-indexed part: RMS and final error, settling, iterations, step times, statuses,
/// dropouts, λ's figures (pinned steps), the controller, plant, quantiser and seed.
nlohmann::json Summarise(const std::vector<TraceRow>& trace, const std::array<double, 3>& final_error,
                         const SimulationOptions& o, double sample_time_s, double design_success_probability);

/// Adds what was measured against the track (lateral error, whole-run and settled, heading error,
/// completion and how the run ended), the limits (violations, clamps, projections) and the gates to `summary`; `position` is
/// the vehicle's on the track after the last step.
void AddTrackSummary(const Scenario& s, const SimulationOptions& o, const std::vector<TraceRow>& trace,
                     const TrackTotals& totals, const ReferenceTrack& track, const TrackPosition& position,
                     nlohmann::json* summary);

/// The share of the mpc's solved steps (status ok or iteration-limit) above which RunWarnings reports
/// the min-max's λ* = ∞ outcome.
inline constexpr double kLambdaAtInfinityWarnShare = 0.1;

/// The warnings a summary calls for, one line each (empty for none). Today one: the mpc's solver
/// answered λ* = ∞, whose exact minimiser of (30) is U* = 0 (no correction), on more than
/// kLambdaAtInfinityWarnShare of its solved steps. That happens when the quantiser's bound
/// f = Δ_u‖F‖₂/(√α_u M_u) of (26) outweighs the cost's gradient in every direction, as on the car
/// configurations at horizons of 5 and more (docs/tracking.md, "The robust plan at long horizons").
std::vector<std::string> RunWarnings(const nlohmann::json& summary);

}  // namespace almmpc
