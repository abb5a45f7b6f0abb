// almmpc — closed-loop simulation: reference, plant (linear error model (4), or a physical
// plant: the kinematic bicycle (1) or a dynamic bicycle, sim/plant.h), measurement dropouts
// γ(k), quantiser, any schedule and any solver.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/scenario.h"
#include "online/controller.h"
#include "online/schedule.h"
#include "online/solver_result.h"
#include "sim/baselines.h"
#include "sim/plant.h"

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
/// The solver of a name in kSolverNames (online/solver_result.h); throws InputError for --solver.
SolverKind ParseSolverKind(const std::string& text);

struct SimulationOptions {
  ControllerKind controller = ControllerKind::kMpc;
  SolverKind solver = SolverKind::kAlm;  ///< the MPC's solver (ignored by the baselines)
  /// The scenario's alm.safeguard, as reported in the summary (the controller reads the scenario's).
  AlmSafeguard alm_safeguard = AlmSafeguard::kNone;
  PlantKind plant = PlantKind::kLinear;
  PlantParams plant_params;  ///< lag, delay, sub-steps, dynamic data (kinematic and dynamic plants)
  QuantizerKind quantizer = QuantizerKind::kSynthetic;
  std::uint64_t seed = 1;
  double duration_s = 15.0;
  std::array<double, 3> initial_error{-0.1, -0.2, 0.2};
  /// Settling: the error stays within these from some time on.
  double settle_position_m = 0.01;
  double settle_heading_rad = 0.02;
  /// Stop condition (as path trackers have): the run ends, aborted, when the lateral error to the
  /// track exceeds this (the scenario's simulation.stop_lateral_error_m) or the state is no
  /// longer finite.
  double stop_lateral_error_m = 5.0;
  bool time_steps = true;  ///< measure each Step's wall time (off for bit-reproducibility tests)
  /// The channel's P(γ(k) = 1) when it differs from the design's γ̄ (the scenario's, which the
  /// table and the controller use); in [0, 1], 1: no dropouts. Unset: the scenario's γ̄.
  std::optional<double> channel_success_probability;
  BaselineGains baseline_gains;  ///< the baselines' gains (defaults and sources: docs/benchmark.md)
  /// The controller is built with the scenario's limits (true), or without them (false: it runs
  /// unconstrained while the actuator keeps the box; what the violation counters then see).
  bool controller_knows_limits = true;

  static SimulationOptions FromScenario(const Scenario& scenario);
};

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
};

struct SimulationResult {
  std::vector<TraceRow> trace;
  nlohmann::json summary;
};

/// The controller configuration of a scenario (vehicle, weights, γ̄, quantiser, ALM settings).
ControllerConfig<double> ControllerConfigFromScenario(const Scenario& scenario, SolverKind solver);

/// The summary's `end`: "completed" (a lap of a closed track, an open path's end), "aborted" (a
/// stop condition), "behind" (the duration covered the track but the vehicle did not reach its
/// end or a lap) or "duration" (the run was shorter than the track); `failed` is aborted or behind.
/// Runs the closed loop for the scenario's horizon: 1 and 2 on Controller<P> (every solver, input
/// limits); any other horizon in [1, kMaxHorizon] on HorizonController (the alm solver only,
/// no input limits). Throws InputError for another solver or limits at such a horizon, and for
/// a duration outside (0, kMaxDurationS]. Deterministic for a given seed.
SimulationResult Simulate(const Scenario& scenario, Schedule<double>& schedule, const SimulationOptions& options);

/// One step of the kinematic model (1), forward Euler, written in error coordinates: the
/// vehicle and the reference both advance by one Euler step from the operating point, so
/// that x⁺ − (A x + B u) is of second order in (x, u) (the linearisation of (3)–(4)). It
/// documents where A_k, B_k come from; the closed loop's physical plants are in sim/plant.h.
std::array<double, 3> KinematicErrorStep(const std::array<double, 3>& x, const std::array<double, 2>& u,
                                         const OperatingPoint<double>& op, const VehicleParams<double>& vehicle);

/// How far the vehicle's body crosses the cone lines of `gate` over the trace (0 when it stays
/// inside): the body is the rectangle of width `width_m` over the wheelbase, from the rear axle
/// (the trace's pose) to the front axle; its four corners are checked at every sample where they
/// lie within the gate's x range. Overhangs beyond the axles are not modelled.
double GateIntrusion(const Gate& gate, const std::vector<TraceRow>& trace, double wheelbase_m, double width_m);

/// Writes the trace as CSV (header line, one row per step).
std::string TraceCsv(const std::vector<TraceRow>& trace);

/// The uniform [0, 1) variate of the dropout sequence: splitmix64, portable across compilers.
double DropoutUniform(std::uint64_t seed, std::uint64_t k);

}  // namespace almmpc
