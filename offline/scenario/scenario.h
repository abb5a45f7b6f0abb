// almmpc — scenario files (`almmpc.scenario/1`): the paper's Section 4 parameters, validated.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "offline/lmi/lmi_settings.h"
#include "offline/scenario/path_reference.h"
#include "online/actuator.h"
#include "online/alm_core.h"
#include "online/input_limits.h"
#include "online/model.h"
#include "online/observer.h"
#include "online/reference.h"

namespace almmpc {

template <typename Scalar>
struct ControllerConfig;               // online/controller.h
enum class SolverKind : std::uint8_t;  // online/solver_result.h

inline constexpr const char* kScenarioSchema = "almmpc.scenario/1";

/// The names of the LMI settings (offline/lmi/lmi_settings.h) as scenario files spell them.
std::string ToString(Multiplier multiplier);
std::string ToString(LmiObjective objective);
Multiplier ParseMultiplier(const std::string& text);      ///< throws InputError
LmiObjective ParseLmiObjective(const std::string& text);  ///< throws InputError

/// A closed interval sampled at `points` equally spaced values (points = 1 means {min}).
struct Axis {
  double min = 0;
  double max = 0;
  int points = 1;
  double Value(int i) const { return points == 1 ? min : min + (max - min) * i / (points - 1); }
};

/// How a table covers the heading φ_d (grid.heading): `auto` reduces to heading 0 when Q1
/// commutes with the heading rotation (exact by symmetry) and grids φ otherwise.
enum class HeadingChoice { kAuto, kReduced, kGridded };
HeadingChoice ParseHeadingChoice(const std::string& text);  ///< throws InputError

struct GridSettings {
  HeadingChoice heading = HeadingChoice::kAuto;
  int phi_points = 72;            ///< φ_d periodic on [0, 2π): φ_i = 2π i / phi_points.
  std::optional<Axis> speed_mps;  ///< v_d axis, when the reference's speed varies.
  std::optional<Axis> steer_rad;  ///< δ_d axis, when the reference's steering varies.
  /// `"axes": "from-reference"`: the axes above were derived from the reference's range
  /// (Scenario::ReferenceRange) widened by these margins; also the tolerance with which
  /// `simulate` accepts a table whose domain misses the reference.
  bool axes_from_reference = false;
  double speed_margin_mps = 0.5;
  double steer_margin_rad = 0.02;
};

/// The range of the reference's v_d and δ_d over a span of time.
struct ReferenceRange {
  double speed_min_mps = 0, speed_max_mps = 0;
  double steer_min_rad = 0, steer_max_rad = 0;
};

/// The closed loop's plant (docs/plants.md): `linear` steps the error model (4); `kinematic`
/// integrates the kinematic bicycle (1); `dynamic` a dynamic bicycle with linear tyres.
enum class PlantKind { kLinear, kKinematic, kDynamic };
enum class QuantizerKind { kSynthetic, kUniform };

/// "linear", "kinematic", "dynamic".
std::string ToString(PlantKind plant);
PlantKind ParsePlantKind(const std::string& text,
                         const std::string& what = "plant");  ///< throws InputError naming `what`

/// The physical data of the dynamic bicycle (scenario keys `vehicle.*`). Defaults: the sedan
/// of Rajamani, "Vehicle Dynamics and Control" (2nd ed., 2012), ch. 3 (m = 1573 kg,
/// I_z = 2873 kg m², l_f = 1.1 m, l_r = 1.58 m, C_α = 80 000 N/rad per tyre, i.e.
/// 160 000 N/rad per axle); l_f is kept as the fraction 1.1/2.68 of the given wheelbase.
/// Understeering: K_us = m (l_r C_r − l_f C_f)/(l C_f C_r) > 0 for C_f = C_r and l_f < l/2.
struct VehicleDynamics {
  static constexpr double kDefaultFrontAxleFraction = 1.1 / 2.68;  ///< l_f / l of the source
  double mass_kg = 1573.0;
  double yaw_inertia_kgm2 = 2873.0;
  /// l_f, CG to front axle; l_r = l − l_f. 0 means kDefaultFrontAxleFraction · l.
  double front_axle_m = 0;
  double cornering_stiffness_front_npr = 160000.0;  ///< C_f, whole axle (N/rad)
  double cornering_stiffness_rear_npr = 160000.0;   ///< C_r, whole axle (N/rad)

  /// l_f for wheelbase l (the default fraction when front_axle_m is 0).
  double FrontAxle(double wheelbase_m) const {
    return front_axle_m > 0 ? front_axle_m : kDefaultFrontAxleFraction * wheelbase_m;
  }
};

/// How the controller treats the tyres' slip (`vehicle.slip_compensation`, docs/tracking.md "Slip"
/// and "Slip observer"): `none`, the paper's kinematic model; `feedforward`, the slip of the
/// single-track data above (online/slip.h); `observer`, an offset-free estimate from the measured
/// error (online/observer.h), for a car whose tyre data are not known; `feedforward+observer`, both
/// (the observer estimates what the feedforward leaves).
enum class SlipCompensation { kNone, kFeedforward, kObserver, kFeedforwardObserver };
/// "none", "feedforward", "observer", "feedforward+observer".
std::string ToString(SlipCompensation compensation);
SlipCompensation ParseSlipCompensation(const std::string& text);  ///< throws InputError
inline bool UsesFeedforward(SlipCompensation c) {
  return c == SlipCompensation::kFeedforward || c == SlipCompensation::kFeedforwardObserver;
}
inline bool UsesObserver(SlipCompensation c) {
  return c == SlipCompensation::kObserver || c == SlipCompensation::kFeedforwardObserver;
}

/// The reference input u_d = (v_d, δ_d) the vehicle applies beside the correction (`reference_input`,
/// docs/tracking.md "Reference input"): `sample`, the paper's (4), the reference's values at t;
/// `interval`, the constant input that carries the kinematic bicycle along the reference over
/// [t, t + T] (IntervalInput, online/reference.h).
enum class ReferenceInput { kSample, kInterval };
/// "sample", "interval".
std::string ToString(ReferenceInput input);
ReferenceInput ParseReferenceInput(const std::string& text);  ///< throws InputError
/// Where the closed loop takes the reference sample the controller steps on (`reference_index`,
/// docs/tracking.md "Reference index"): `time`, the paper's, the reference at the time t; `arc`,
/// the reference at the vehicle's foot on the track (the time the reference passes its closest
/// point, PathClock of online/path_table.h), so that a vehicle behind its schedule or off the
/// path is not pulled towards a point that runs away. Needs a physical plant.
enum class ReferenceIndex { kTime, kArc };
/// "time", "arc".
std::string ToString(ReferenceIndex index);
ReferenceIndex ParseReferenceIndex(const std::string& text, const std::string& what);  ///< throws InputError
/// The dropout rule `text` names ("zero", "predict", "plan"); throws InputError naming `what`.
DropoutRule ParseDropoutRule(const std::string& text, const std::string& what);

/// The most points on one grid axis (grid.phi_points, the gridded speed and steering axes,
/// grid --phi-points).
inline constexpr int kMaxGridPoints = 100000;

/// The longest closed-loop simulation, s: the scenario's `simulation.duration_s`,
/// `simulate --duration` and Simulate() all refuse a duration outside (0, kMaxDurationS].
inline constexpr double kMaxDurationS = 1e6;
/// The rule as the messages state it (kMaxDurationS written as in the documents).
inline constexpr const char* kDurationRule = "must be in (0, 1e6]";
inline bool DurationInRange(double seconds) { return seconds > 0 && seconds <= kMaxDurationS; }

/// A reference must leave the controller this fraction of each steering limit to correct errors
/// with: |δ_d| ≤ (1 − kReferenceLimitMargin) limits.steer_rad and |δ̇_d| ≤ (1 − margin)
/// limits.steer_rate_radps (ParseScenario refuses a reference that needs more).
inline constexpr double kReferenceLimitMargin = 0.1;

/// The largest `simulation.stop_lateral_error_m`, m.
inline constexpr double kMaxStopLateralErrorM = 1000.0;

struct SimulationSettings {
  /// The run's length; unset: an open path's end (Scenario::EndTime_s), else 15 s.
  std::optional<double> duration_s;
  /// Stop condition: the run ends, failed, when the lateral error to the track exceeds this.
  double stop_lateral_error_m = 5.0;
  std::array<double, 3> initial_error{-0.1, -0.2, 0.2};
  std::uint64_t seed = 1;
  PlantKind plant = PlantKind::kLinear;
  QuantizerKind quantizer = QuantizerKind::kSynthetic;
  /// τ of the steering lag δ̇ = (δ_cmd − δ)/τ of the physical plants; 0 = none. Unset: the
  /// vehicle's (`vehicle.steer_time_constant_s`, what the controller knows); set, a mismatch test.
  std::optional<double> steer_time_constant_s;
  /// Pure delay of both commands in the physical plants, rounded to whole RK4 sub-steps. Unset:
  /// the vehicle's `vehicle.input_delay_s`.
  std::optional<double> input_delay_s;
};

/// One scenario: vehicle, reference, weights, quantizer, dropout, solver settings.
struct Scenario {
  std::string name;
  VehicleParams<double> vehicle;
  VehicleDynamics dynamics;  ///< the `dynamic` plant's data, and the slip feedforward's.
  SlipCompensation slip_compensation = SlipCompensation::kNone;  ///< `vehicle.slip_compensation`
  /// `vehicle.width_m` (optional): the body's width, for the gates and the corridor report.
  std::optional<double> vehicle_width_m;
  /// `vehicle.observer_time_constant_s`: τ_o of the slip observer (online/observer.h).
  double observer_time_constant_s = ObserverSettings<double>{}.time_constant_s;
  /// `vehicle.observer_model`: `constant` (false, the default: d constant) or `lateral-acceleration`
  /// (true: d = θ a_y, θ estimated; online/observer.h).
  bool observer_lateral_accel = false;
  ReferenceInput reference_input = ReferenceInput::kSample;  ///< `reference_input`
  ReferenceIndex reference_index = ReferenceIndex::kTime;    ///< `reference_index`
  /// `join_distance_m` (optional): the MPC steps on its position error capped at this length
  /// (JoinError, online/model.h); 0: none (the paper's).
  double join_distance_m = 0;
  /// `vehicle.input_delay_s` and `vehicle.steer_time_constant_s`: the actuator the controller
  /// compensates (online/actuator.h) and the physical plants have, unless `simulation.*` overrides.
  ActuatorModel<double> actuator;
  /// `vehicle.input_delay_range_s` (optional): [low, high], the range the car's input delay is
  /// known to lie in; the controller identifies the delay online within it
  /// (online/actuator_identifier.h), starting from `vehicle.input_delay_s`. [d, d]: the told delay
  /// alone, not identified. Absent: the default range (IdentifiedDelayRange).
  std::optional<std::array<double, 2>> input_delay_range_s;
  /// The analytic reference (kinds `circle`, `figure-eight`); unused when `path` is set.
  Reference<double> reference;
  /// The path reference (kinds `path`, `double-lane-change`); null for the analytic kinds.
  std::shared_ptr<const PathReference> path;
  std::array<double, 3> q1{2, 2, 2};     ///< diagonal of Q₁ (state weight).
  std::array<double, 2> q2{0.05, 0.05};  ///< diagonal of Q₂ (input weight).
  int horizon = 2;                       ///< p.
  /// `preview` (default false, the paper's held operating point (17)): the prediction runs along
  /// the path, each stage at the reference's own sample (Controller::Step's preview).
  bool preview = false;
  /// `prediction_step` (default 1; needs `preview`): the preview's stages after the first last
  /// this many samples T (ControllerConfig::prediction_step), so the horizon sees T + (p−1)mT ahead.
  int prediction_step = 1;
  double error_bound = 1.0;  ///< Δ_u.
  double range = 10.0;       ///< M_u.
  /// quantizer.input_units [s_v, s_δ] (default [1, 1], the paper): u = D u′ with D = diag(s_v, s_δ).
  /// The quantiser (15) acts on u′, LMI (19) is posed in u′ (B D, D Q2 D), and the controllers solve
  /// for U′ (ControllerConfig::input_units); [1, 1] is bit-identical to the paper.
  std::array<double, 2> input_units{1.0, 1.0};
  /// `quantizer.uncertainty`: "sequence" (false, default, the paper's (26)) or "first" (true): the
  /// min-max guards against the first input's quantisation only (PredictionWeights::first_input_only).
  bool first_input_uncertainty = false;
  double success_probability = 0.9;               ///< γ̄ = E{γ(k)}.
  DropoutRule dropout_rule = DropoutRule::kZero;  ///< `dropout.rule`: what a lost measurement does.
  LmiSettings lmi;
  AlmOptions<double> alm;  ///< Algorithm 1's parameters (the `alm` block), as the controller takes them.
  /// The MPC's min-max solver (`solver`, a name of kSolverNames; default alm, the paper's); the
  /// command line's --solver overrides it.
  SolverKind solver = SolverKind::kAlm;
  GridSettings grid;
  SimulationSettings simulation;
  /// The `limits` block: |δ_e| ≤ steer_rad, |δ̇_e| ≤ steer_rate_radps, speed_mps = [v_min, v_max];
  /// each optional, none by default (input_limits.h).
  InputLimits<double> limits;

  /// The body's width: `vehicle.width_m`, else the width a double lane change was laid out for
  /// (`reference.vehicle_width_m`); none otherwise.
  std::optional<double> BodyWidth_m() const;

  /// The reference at time t: `path->Sample(t, l)` when a path is set, otherwise
  /// `reference.Sample(t, l)`.
  ReferenceSample<double> Sample(double t_s) const;
  /// The reference as the controller and the vehicle's reference input take it at t: Sample(t),
  /// or with `reference_input` interval IntervalInput(Sample(t), Sample(t + T), l) (Sample(t) where
  /// t + T passes an open path's end).
  ReferenceSample<double> ControlSample(double t_s) const;
  /// When the reference ends: an open path's duration (it stops at its end point there);
  /// none for closed paths and the analytic references, which go on for ever.
  std::optional<double> EndTime_s() const;
  /// The time of one lap of a closed reference (the circle's and figure-eight's period, a closed
  /// path's duration); unset for an open path and for a figure-eight without a period.
  std::optional<double> LapTime_s() const;
  /// The run's default length: `simulation.duration_s`, else an open path's end, else 15 s
  /// (each at most kMaxDurationS).
  double DefaultDuration_s() const;
  /// The range of v_d and δ_d the reference takes: over the whole path (path kinds), one period
  /// of the figure-eight's slower component, the circle's constants; `span_s` > 0 limits it to
  /// [0, span_s] (sampled every T/4 for the analytic kinds, every path sample for paths). With
  /// `reference_input` interval, of the operating points ControlSample gives as well.
  ReferenceRange Range(double span_s = 0) const;

  /// The reference's operating point at heading φ: for a circle its constant speed and
  /// steering; for the figure-eight the first time in [0, 2π/w₁) the heading equals φ
  /// (mod 2π) is searched, otherwise the speed/steer at the nearest heading; for a path the
  /// speed and steering of the sample whose heading is closest to φ modulo 2π (the first
  /// such sample along s).
  OperatingPoint<double> DefaultOperatingPoint(double heading_rad) const;
};

/// Parses and validates a scenario. `source` names the file in error messages.
Scenario ParseScenario(const nlohmann::json& document, const std::string& source);

/// The default range of the input delay the controller identifies when the scenario states none:
/// [0.5 d, 1.5 d] of the told d (a car's delay is known to tens of per cent at best; docs/tracking.md,
/// "Identifying the delay").
inline constexpr double kDefaultDelayRangeLow = 0.5, kDefaultDelayRangeHigh = 1.5;
/// The range the controller identifies the input delay in, or none (it predicts with the told
/// delay alone): the stated `vehicle.input_delay_range_s` when its low < high; none when it is
/// [d, d], or when none is stated and d = 0; else the default [0.5 d, 1.5 d], its top capped at
/// the predictor's kMaxDelaySamples samples (the told delay itself when that cannot be held).
std::optional<std::array<double, 2>> IdentifiedDelayRange(const Scenario& s);
/// Reads, parses and validates a scenario file; throws InputError (one line) on any problem.
Scenario LoadScenario(const std::string& path);

/// The scenario parameters that determine LMI (19) (T, l, Q₁, Q₂, Δ_u, M_u, γ̄, multiplier,
/// objective, margin), as canonical JSON; tables record it and its hash.
nlohmann::json LmiParametersJson(const Scenario& scenario);
/// FNV-1a 64-bit hash of a string, as 16 hex digits.
std::string Fnv1a64Hex(const std::string& text);

/// The controller configuration of a scenario: vehicle, weights, γ̄, quantiser, the solver's
/// settings, limits, slip feedforward (from the vehicle's dynamics) and observer. The one place
/// that maps a scenario to a controller: the simulator, the baselines' shared parts and the
/// firmware configuration that `almmpc codegen --config` emits all read it.
ControllerConfig<double> ControllerConfigFromScenario(const Scenario& scenario, SolverKind solver);

}  // namespace almmpc
