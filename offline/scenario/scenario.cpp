#include "offline/scenario/scenario.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/scenario/input_error.h"
#include "offline/scenario/json_reader.h"
#include "online/controller.h"
#include "online/enum_names.h"

namespace almmpc {
namespace {

bool Any(double) { return true; }

// |δ_d| must stay below π/2 with room: cos² δ_d divides B_k(3,2).
constexpr double kMaxSteerRad = 1.5;
// Limits of the physical quantities: beyond them a value is a unit or exponent mistake (a
// sample time of 1e300 s), not a vehicle. The lower limits of l, Q and Δ_u keep the data of
// (4) and (19) finite: B_k divides by l, (19) holds Q₁⁻¹, Q₂⁻¹ and M_u²/Δ_u².
constexpr double kMaxSampleTimeS = 10;
constexpr double kMinWheelbaseM = 1e-3, kMaxWheelbaseM = 100;
constexpr double kMaxLengthM = 1e6;  // radius, amplitudes
constexpr double kMaxSpeedMps = 100;
constexpr double kMaxFrequencyRadps = 100;
constexpr double kMinWeight = 1e-6, kMaxWeight = 1e6;        // entries of Q₁, Q₂
constexpr double kMinQuantizer = 1e-6, kMaxQuantizer = 1e6;  // Δ_u, M_u
constexpr double kMaxAlmParameter = 1e6;
// λ₁ = γ̄‖Q_w‖(1 + offset): an offset below this puts λ₁ within a few thousand rounding units of
// the singular end γ̄‖Q_w‖ of λI − γ̄Q_w.
constexpr double kMinLambdaStartOffset = 1e-12;
constexpr double kMaxInitialError = 1e3;
// A limit below this is a unit mistake (a steering limit in degrees·1e-3), not an actuator.
constexpr double kMinLimit = 1e-3;
constexpr double kMaxSteerRateRadps = 100;
constexpr double kMaxLateralAccelMps2 = 100;
constexpr double kMaxVehicleWidthM = 10;
constexpr double kMinRunM = 1, kMaxRunM = 1000;
// The dynamic bicycle's data: from a 1 kg model car to a 100 t truck. Outside these the tyre
// modes are so stiff (C/(m v_x)) that RK4 needs an absurd number of sub-steps.
constexpr double kMinMassKg = 1, kMaxMassKg = 1e5;
constexpr double kMinYawInertiaKgm2 = 1e-3, kMaxYawInertiaKgm2 = 1e7;
constexpr double kMinStiffnessNpr = 1, kMaxStiffnessNpr = 1e7;
constexpr double kMaxSteerTimeConstantS = kMaxSteerTimeConstantSeconds, kMaxInputDelayS = kMaxInputDelaySeconds;
// join_distance_m beyond this is no cap at all on a vehicle's error.
constexpr double kMaxJoinDistanceM = 1000;

std::function<bool(double)> PositiveUpTo(double max) {
  return [max](double v) { return v > 0 && v <= max; };
}
std::string PositiveUpToText(double max) {
  char text[48];
  std::snprintf(text, sizeof text, "must be > 0 and <= %g", max);
  return text;
}
std::function<bool(double)> Between(double min, double max) {
  return [min, max](double v) { return v >= min && v <= max; };
}
std::string BetweenText(double min, double max) {
  char text[48];
  std::snprintf(text, sizeof text, "must be in [%g, %g]", min, max);
  return text;
}

// A speed axis lies in (0, kMaxSpeedMps]; a steering axis may hold any finite values (the
// caller bounds them).
Axis ReadAxis(JsonReader reader, bool speed) {
  reader.Expect({"min", "max", "points"});
  Axis axis;
  axis.min = reader.Number("min", speed ? PositiveUpTo(kMaxSpeedMps) : Any,
                           speed ? PositiveUpToText(kMaxSpeedMps) : "any finite value");
  axis.max = reader.Number(
      "max", [&](double v) { return v >= axis.min && (!speed || v <= kMaxSpeedMps); },
      speed ? "must be >= min and <= 100" : "must be >= min");
  axis.points = static_cast<int>(reader.Integer("points", 2, kMaxGridPoints));
  if (axis.max == axis.min) reader.Fail("max", "must be > min for an axis of several points");
  reader.RejectUnknownKeys();
  return axis;
}

// `reference` of kind `path`: the CSV file relative to the scenario file's directory. A bad
// file is reported under reference.file, with the CSV's own "<file>:<line>: <rule>".
std::shared_ptr<const PathReference> ReadPathReference(JsonReader& ref, const std::string& source, double wheelbase_m) {
  const std::string file = ref.String("file");
  if (file.empty()) ref.Fail("file", "must name a CSV file");
  const bool closed = ref.Boolean("closed");
  const PathFit fit = ref.Enum("fit", {"spline", "bounded-curvature"}, "spline") == "spline"
                          ? PathFit::kSpline
                          : PathFit::kBoundedCurvature;
  const std::optional<double> speed =
      ref.OptionalNumber("speed_mps", PositiveUpTo(kMaxSpeedMps),
                         PositiveUpToText(kMaxSpeedMps) + " (v_d = 0 makes the error model uncontrollable)");
  const std::optional<double> accel = ref.OptionalNumber("max_lateral_accel_mps2", PositiveUpTo(kMaxLateralAccelMps2),
                                                         PositiveUpToText(kMaxLateralAccelMps2));
  const std::filesystem::path relative(file);
  const std::string resolved =
      relative.is_absolute() ? file : (std::filesystem::path(source).parent_path() / relative).string();
  try {
    return std::make_shared<const PathReference>(
        PathReference::FromCsv(resolved, closed, speed, accel, wheelbase_m, fit));
  } catch (const InputError& e) {
    ref.Fail("file", e.what());
  }
}

}  // namespace

namespace {

constexpr std::array<const char*, 3> kHeadingChoiceNames{"auto", "reduced", "gridded"};
static_assert(NamesEveryValue(kHeadingChoiceNames, HeadingChoice::kGridded));
constexpr std::array<const char*, 2> kMultiplierNames{"identity", "scalar"};
static_assert(NamesEveryValue(kMultiplierNames, Multiplier::kScalar));
constexpr std::array<const char*, 3> kLmiObjectiveNames{"analytic-center", "max-margin", "min-alpha"};
static_assert(NamesEveryValue(kLmiObjectiveNames, LmiObjective::kMinAlpha));
constexpr std::array<const char*, 3> kPlantKindNames{"linear", "kinematic", "dynamic"};
static_assert(NamesEveryValue(kPlantKindNames, PlantKind::kDynamic));
constexpr std::array<const char*, 4> kSlipCompensationNames{"none", "feedforward", "observer", "feedforward+observer"};
static_assert(NamesEveryValue(kSlipCompensationNames, SlipCompensation::kFeedforwardObserver));
constexpr std::array<const char*, 2> kReferenceInputNames{"sample", "interval"};
static_assert(NamesEveryValue(kReferenceInputNames, ReferenceInput::kInterval));
constexpr std::array<const char*, 2> kReferenceIndexNames{"time", "arc"};
static_assert(NamesEveryValue(kReferenceIndexNames, ReferenceIndex::kArc));

// The enumerator `text` names; throws InputError `what: "text" is not one of "a", "b", …`.
template <typename Enum, std::size_t N>
Enum ParseNamed(const std::string& text, const std::array<const char*, N>& names, const std::string& what) {
  Enum value{};
  if (EnumFromName(text, names, &value)) return value;
  std::string list;
  for (std::size_t i = 0; i < N; ++i) list += std::string(i > 0 ? ", " : "") + "\"" + names[i] + "\"";
  throw InputError(what + ": \"" + text + "\" is not one of " + list);
}

}  // namespace

HeadingChoice ParseHeadingChoice(const std::string& text) {
  return ParseNamed<HeadingChoice>(text, kHeadingChoiceNames, "heading");
}

std::string ToString(Multiplier multiplier) { return EnumName(multiplier, kMultiplierNames); }
std::string ToString(LmiObjective objective) { return EnumName(objective, kLmiObjectiveNames); }
std::string ToString(PlantKind plant) { return EnumName(plant, kPlantKindNames); }

PlantKind ParsePlantKind(const std::string& text, const std::string& what) {
  return ParseNamed<PlantKind>(text, kPlantKindNames, what);
}
std::string ToString(SlipCompensation compensation) { return EnumName(compensation, kSlipCompensationNames); }
SlipCompensation ParseSlipCompensation(const std::string& text) {
  return ParseNamed<SlipCompensation>(text, kSlipCompensationNames, "slip_compensation");
}

std::string ToString(ReferenceInput input) { return EnumName(input, kReferenceInputNames); }
ReferenceInput ParseReferenceInput(const std::string& text) {
  return ParseNamed<ReferenceInput>(text, kReferenceInputNames, "reference_input");
}

std::string ToString(ReferenceIndex index) { return EnumName(index, kReferenceIndexNames); }
ReferenceIndex ParseReferenceIndex(const std::string& text, const std::string& what) {
  return ParseNamed<ReferenceIndex>(text, kReferenceIndexNames, what);
}

DropoutRule ParseDropoutRule(const std::string& text, const std::string& what) {
  return ParseNamed<DropoutRule>(text, kDropoutRuleNames, what);
}

Multiplier ParseMultiplier(const std::string& text) {
  return ParseNamed<Multiplier>(text, kMultiplierNames, "multiplier");
}
LmiObjective ParseLmiObjective(const std::string& text) {
  return ParseNamed<LmiObjective>(text, kLmiObjectiveNames, "objective");
}

namespace {

// vehicle: the wheelbase, and the dynamic bicycle's parameters (their defaults otherwise).
void ReadVehicle(JsonReader vehicle, Scenario* s) {
  vehicle.Expect({"wheelbase_m", "width_m", "mass_kg", "yaw_inertia_kgm2", "front_axle_m",
                  "cornering_stiffness_front_npr", "cornering_stiffness_rear_npr", "slip_compensation",
                  "observer_time_constant_s", "observer_model", "input_delay_s", "steer_time_constant_s",
                  "input_delay_range_s"});
  s->vehicle.wheelbase_m = vehicle.Number("wheelbase_m", Between(kMinWheelbaseM, kMaxWheelbaseM),
                                          BetweenText(kMinWheelbaseM, kMaxWheelbaseM));
  s->vehicle_width_m =
      vehicle.OptionalNumber("width_m", PositiveUpTo(kMaxVehicleWidthM), PositiveUpToText(kMaxVehicleWidthM));
  VehicleDynamics& d = s->dynamics;
  d.mass_kg =
      vehicle.Number("mass_kg", Between(kMinMassKg, kMaxMassKg), BetweenText(kMinMassKg, kMaxMassKg), d.mass_kg);
  d.yaw_inertia_kgm2 = vehicle.Number("yaw_inertia_kgm2", Between(kMinYawInertiaKgm2, kMaxYawInertiaKgm2),
                                      BetweenText(kMinYawInertiaKgm2, kMaxYawInertiaKgm2), d.yaw_inertia_kgm2);
  const double l = s->vehicle.wheelbase_m;
  d.front_axle_m = vehicle.Number(
      "front_axle_m", [l](double v) { return v > 0 && v < l; },
      "must be > 0 and < vehicle.wheelbase_m (l_r = l - l_f > 0)", d.FrontAxle(l));
  d.cornering_stiffness_front_npr =
      vehicle.Number("cornering_stiffness_front_npr", Between(kMinStiffnessNpr, kMaxStiffnessNpr),
                     BetweenText(kMinStiffnessNpr, kMaxStiffnessNpr), d.cornering_stiffness_front_npr);
  d.cornering_stiffness_rear_npr =
      vehicle.Number("cornering_stiffness_rear_npr", Between(kMinStiffnessNpr, kMaxStiffnessNpr),
                     BetweenText(kMinStiffnessNpr, kMaxStiffnessNpr), d.cornering_stiffness_rear_npr);
  s->slip_compensation = ParseSlipCompensation(
      vehicle.Enum("slip_compensation", {kSlipCompensationNames.begin(), kSlipCompensationNames.end()}, "none"));
  constexpr double kMaxObserverS = ObserverSettings<double>::kMaxTimeConstantS;
  s->observer_time_constant_s = vehicle.Number("observer_time_constant_s", PositiveUpTo(kMaxObserverS),
                                               PositiveUpToText(kMaxObserverS), s->observer_time_constant_s);
  s->observer_lateral_accel =
      vehicle.Enum("observer_model", {"constant", "lateral-acceleration"}, "constant") == "lateral-acceleration";
  s->actuator.input_delay_s =
      vehicle.Number("input_delay_s", Between(0, kMaxInputDelayS), BetweenText(0, kMaxInputDelayS), 0.0);
  s->actuator.steer_time_constant_s = vehicle.Number("steer_time_constant_s", Between(0, kMaxSteerTimeConstantS),
                                                     BetweenText(0, kMaxSteerTimeConstantS), 0.0);
  if (vehicle.Has("input_delay_range_s")) {
    const auto range =
        vehicle.Numbers("input_delay_range_s", 2, Between(0, kMaxInputDelayS), BetweenText(0, kMaxInputDelayS));
    if (!(range[0] <= range[1]))
      vehicle.Fail("input_delay_range_s", "must be [low, high] with low <= high ([d, d]: the told delay alone)");
    if (!(range[0] <= s->actuator.input_delay_s && s->actuator.input_delay_s <= range[1]))
      vehicle.Fail("input_delay_range_s", "must hold vehicle.input_delay_s (the delay the controller starts from)");
    s->input_delay_range_s = std::array<double, 2>{range[0], range[1]};
  }
  vehicle.RejectUnknownKeys();
}

// The keys a reference of `kind` may have.
std::vector<std::string> ReferenceKeys(const std::string& kind) {
  if (kind == "circle") return {"kind", "radius_m", "speed_mps", "center_m", "phase_rad"};
  if (kind == "path") return {"kind", "file", "closed", "fit", "speed_mps", "max_lateral_accel_mps2"};
  if (kind == "double-lane-change") return {"kind", "speed_mps", "vehicle_width_m", "run_in_m", "run_out_m"};
  return {"kind", "amplitude_m", "frequency_radps"};
}

// reference: a circle, a figure-eight, a path of waypoints or a double lane change.
void ReadReference(JsonReader ref, const std::string& source, Scenario* s) {
  const std::string kind = ref.Enum("kind", {"circle", "figure-eight", "path", "double-lane-change"});
  ref.Expect(ReferenceKeys(kind));
  if (kind == "circle") {
    s->reference.kind = ReferenceKind::kCircle;
    s->reference.radius_m = ref.Number("radius_m", PositiveUpTo(kMaxLengthM), PositiveUpToText(kMaxLengthM));
    s->reference.speed_mps =
        ref.Number("speed_mps", PositiveUpTo(kMaxSpeedMps),
                   PositiveUpToText(kMaxSpeedMps) + " (v_d = 0 makes the error model uncontrollable)");
    const auto center = ref.Numbers("center_m", 2, Any, "finite");
    s->reference.center_x_m = center[0];
    s->reference.center_y_m = center[1];
    s->reference.phase_rad = ref.Number("phase_rad", Any, "finite", 0.0);
    if (std::atan(s->vehicle.wheelbase_m / s->reference.radius_m) > kMaxSteerRad) {
      ref.Fail("radius_m", "too small for the wheelbase: steering atan(l/r) exceeds 1.5 rad");
    }
  } else if (kind == "path") {
    s->path = ReadPathReference(ref, source, s->vehicle.wheelbase_m);
  } else if (kind == "double-lane-change") {
    const double speed = ref.Number("speed_mps", PositiveUpTo(kMaxSpeedMps),
                                    PositiveUpToText(kMaxSpeedMps) + " (v_d = 0 makes the error model uncontrollable)");
    // The gates are laid out for vehicle.width_m unless the reference names another width.
    const auto width_rule = PositiveUpTo(kMaxVehicleWidthM);
    const std::string width_text = PositiveUpToText(kMaxVehicleWidthM);
    const double width = s->vehicle_width_m ? ref.Number("vehicle_width_m", width_rule, width_text, *s->vehicle_width_m)
                                            : ref.Number("vehicle_width_m", width_rule, width_text);
    const double run_in = ref.Number("run_in_m", Between(kMinRunM, kMaxRunM), BetweenText(kMinRunM, kMaxRunM), 20.0);
    const double run_out = ref.Number("run_out_m", Between(kMinRunM, kMaxRunM), BetweenText(kMinRunM, kMaxRunM), 20.0);
    try {
      s->path = std::make_shared<const PathReference>(
          PathReference::DoubleLaneChange(speed, width, s->vehicle.wheelbase_m, run_in, run_out));
    } catch (const InputError& e) {
      ref.Fail("kind", e.what());
    }
  } else {
    s->reference.kind = ReferenceKind::kFigureEight;
    const auto amplitude = ref.Numbers("amplitude_m", 2, PositiveUpTo(kMaxLengthM), PositiveUpToText(kMaxLengthM));
    const auto frequency =
        ref.Numbers("frequency_radps", 2, PositiveUpTo(kMaxFrequencyRadps), PositiveUpToText(kMaxFrequencyRadps));
    s->reference.amplitude_x_m = amplitude[0];
    s->reference.amplitude_y_m = amplitude[1];
    s->reference.frequency_x_radps = frequency[0];
    s->reference.frequency_y_radps = frequency[1];
    int p = 0, q = 0;
    if (!FigureEightRatio(frequency[0], frequency[1], &p, &q)) {
      ref.Fail("frequency_radps", "the ratio " + std::to_string(frequency[0] / frequency[1]) +
                                      " is not p/q with integers p, q <= " + std::to_string(kMaxFigureEightTerm) +
                                      ": the figure-eight would have no period");
    }
    if (p % 2 == 1 && q % 2 == 1) {
      ref.Fail("frequency_radps", "the ratio " + std::to_string(p) + " : " + std::to_string(q) +
                                      " has both terms odd: the curve stops at a cusp (v_d = 0) and turns back");
    }
  }
  ref.RejectUnknownKeys();
}

// weights: the diagonals of Q1 and Q2.
void ReadWeights(JsonReader weights, Scenario* s) {
  weights.Expect({"Q1", "Q2"});
  const auto q1 =
      weights.Numbers("Q1", 3, Between(kMinWeight, kMaxWeight), "weights " + BetweenText(kMinWeight, kMaxWeight));
  const auto q2 =
      weights.Numbers("Q2", 2, Between(kMinWeight, kMaxWeight), "weights " + BetweenText(kMinWeight, kMaxWeight));
  for (int i = 0; i < 3; ++i) s->q1[i] = q1[i];
  for (int i = 0; i < 2; ++i) s->q2[i] = q2[i];
  weights.RejectUnknownKeys();
}

// quantizer: Δ_u and M_u (0 < Δ_u < M_u).
void ReadQuantizer(JsonReader quantizer, Scenario* s) {
  quantizer.Expect({"error_bound", "range", "uncertainty", "input_units"});
  s->error_bound =
      quantizer.Number("error_bound", Between(kMinQuantizer, kMaxQuantizer), BetweenText(kMinQuantizer, kMaxQuantizer));
  s->range = quantizer.Number(
      "range", [&](double v) { return v > s->error_bound && v <= kMaxQuantizer; },
      "must be > quantizer.error_bound (0 < Δ_u < M_u) and <= 1e+06");
  s->first_input_uncertainty = quantizer.Enum("uncertainty", {"sequence", "first"}, "sequence") == "first";
  if (quantizer.Has("input_units")) {
    const std::vector<double> units =
        quantizer.Numbers("input_units", 2, Between(1e-6, 1e6), "must be in [1e-06, 1e+06]");
    s->input_units = {units[0], units[1]};
  }
  quantizer.RejectUnknownKeys();
}

// dropout: γ̄ in the open interval (0, 1).
void ReadDropout(JsonReader dropout, Scenario* s) {
  dropout.Expect({"success_probability", "rule"});
  s->success_probability =
      dropout.Number("success_probability", GammaBarInRange<double>, "must be in the open interval (0, 1)");
  EnumFromName(dropout.Enum("rule", {kDropoutRuleNames.begin(), kDropoutRuleNames.end()}, "zero"), kDropoutRuleNames,
               &s->dropout_rule);
  dropout.RejectUnknownKeys();
}

// lmi (optional): objective, multiplier and margin of LMI (19).
void ReadLmi(JsonReader lmi, Scenario* s) {
  s->lmi.objective =
      ParseLmiObjective(lmi.Enum("objective", {"analytic-center", "max-margin", "min-alpha"}, "analytic-center"));
  s->lmi.multiplier = ParseMultiplier(lmi.Enum("multiplier", {"identity", "scalar"}, "identity"));
  s->lmi.margin = lmi.Number(
      "margin", [](double v) { return v >= 0 && v < 1; }, "must be in [0, 1)", s->lmi.margin);
  lmi.RejectUnknownKeys();
}

// alm (optional): Algorithm 1's parameters.
void ReadAlm(JsonReader alm, Scenario* s) {
  s->alm.max_iterations = static_cast<int>(alm.Integer("max_iterations", 1, 100000, s->alm.max_iterations));
  s->alm.sigma0 =
      alm.Number("sigma0", PositiveUpTo(kMaxAlmParameter), PositiveUpToText(kMaxAlmParameter), s->alm.sigma0);
  s->alm.rho = alm.Number("rho", PositiveUpTo(kMaxAlmParameter), PositiveUpToText(kMaxAlmParameter), s->alm.rho);
  s->alm.eta = alm.Number("eta", PositiveUpTo(kMaxAlmParameter), PositiveUpToText(kMaxAlmParameter), s->alm.eta);
  s->alm.lambda_start_offset =
      alm.Number("lambda_start_offset", Between(kMinLambdaStartOffset, kMaxAlmParameter),
                 BetweenText(kMinLambdaStartOffset, kMaxAlmParameter), s->alm.lambda_start_offset);
  const std::string safeguard =
      alm.Enum("safeguard", {kAlmSafeguardNames.begin(), kAlmSafeguardNames.end()}, AlmSafeguardName(s->alm.safeguard));
  EnumFromName(safeguard, kAlmSafeguardNames, &s->alm.safeguard);
  alm.RejectUnknownKeys();
}

// grid (optional): the φ grid, the heading form and the speed and steering axes.
void ReadGrid(JsonReader grid, Scenario* s) {
  grid.Expect({"phi_points", "heading", "axes", "speed_margin_mps", "steer_margin_rad", "speed_points", "steer_points",
               "speed_mps", "steer_rad"});
  s->grid.phi_points = static_cast<int>(grid.Integer("phi_points", 2, kMaxGridPoints, s->grid.phi_points));
  s->grid.heading = ParseHeadingChoice(grid.Enum("heading", {"auto", "reduced", "gridded"}, "auto"));
  s->grid.axes_from_reference = grid.Enum("axes", {"explicit", "from-reference"}, "explicit") == "from-reference";
  s->grid.speed_margin_mps =
      grid.Number("speed_margin_mps", Between(0, kMaxSpeedMps), BetweenText(0, kMaxSpeedMps), s->grid.speed_margin_mps);
  s->grid.steer_margin_rad =
      grid.Number("steer_margin_rad", Between(0, 1), BetweenText(0, 1), s->grid.steer_margin_rad);
  if (s->grid.axes_from_reference) {
    // v_d and δ_d axes over the reference's range widened by the margins; an axis whose range is
    // a single value (the circle's speed) is left out unless points are asked for.
    if (grid.Has("speed_mps") || grid.Has("steer_rad"))
      grid.Fail("axes",
                "\"from-reference\" derives speed_mps and steer_rad: give speed_points and steer_points instead");
    const ReferenceRange range = s->Range();
    const int speed_points = static_cast<int>(grid.Integer("speed_points", 0, kMaxGridPoints, 0));
    const int steer_points = static_cast<int>(grid.Integer("steer_points", 0, kMaxGridPoints, 0));
    if (speed_points == 1 || steer_points == 1)
      grid.Fail(speed_points == 1 ? "speed_points" : "steer_points", "must be 0 (no axis) or at least 2");
    if (speed_points >= 2) {
      s->grid.speed_mps = Axis{std::max(0.1, range.speed_min_mps - s->grid.speed_margin_mps),
                               std::min(kMaxSpeedMps, range.speed_max_mps + s->grid.speed_margin_mps), speed_points};
      if (!(s->grid.speed_mps->max > s->grid.speed_mps->min))
        grid.Fail("speed_margin_mps", "gives an empty speed axis");
    }
    if (steer_points >= 2) {
      s->grid.steer_rad = Axis{std::max(-kMaxSteerRad, range.steer_min_rad - s->grid.steer_margin_rad),
                               std::min(kMaxSteerRad, range.steer_max_rad + s->grid.steer_margin_rad), steer_points};
      if (!(s->grid.steer_rad->max > s->grid.steer_rad->min))
        grid.Fail("steer_margin_rad", "gives an empty steering axis");
    }
  }
  if (grid.Has("speed_mps")) s->grid.speed_mps = ReadAxis(grid.Object("speed_mps"), true);
  if (grid.Has("steer_rad")) {
    Axis steer = ReadAxis(grid.Object("steer_rad"), false);
    if (std::abs(steer.min) > kMaxSteerRad || std::abs(steer.max) > kMaxSteerRad) {
      grid.Fail("steer_rad", "|δ_d| must stay below 1.5 rad (cos² δ_d divides B_k(3,2))");
    }
    s->grid.steer_rad = steer;
  }
  grid.RejectUnknownKeys();
}

// limits (optional): steering, steering-rate and speed limits of the applied input.
void ReadLimits(JsonReader limits, Scenario* s) {
  if (limits.Has("steer_rad"))
    s->limits.steer_max_rad = limits.Number("steer_rad", Between(kMinLimit, kMaxSteerRad),
                                            BetweenText(kMinLimit, kMaxSteerRad) + " (|δ_e| <= steer_rad)");
  if (limits.Has("steer_rate_radps"))
    s->limits.steer_rate_max_radps = limits.Number("steer_rate_radps", Between(kMinLimit, kMaxSteerRateRadps),
                                                   BetweenText(kMinLimit, kMaxSteerRateRadps));
  if (limits.Has("speed_mps")) {
    const auto speed = limits.Numbers("speed_mps", 2, Between(0, kMaxSpeedMps), BetweenText(0, kMaxSpeedMps));
    if (!(speed[0] < speed[1])) limits.Fail("speed_mps", "must be [min, max] with min < max");
    s->limits.speed_min_mps = speed[0];
    s->limits.speed_max_mps = speed[1];
  }
  limits.RejectUnknownKeys();
}

// The reference leaves the controller kReferenceLimitMargin of the steering and rate limits: a
// path's samples (δ_d = atan(l κ), δ̇_d between samples at the path's speed), named by their
// nearest waypoint, or the circle's constant δ_d.
void CheckReferenceFitsLimits(const Scenario& s, const std::string& source) {
  const double keep = 1 - kReferenceLimitMargin, l = s.vehicle.wheelbase_m;
  const InputLimits<double>& limits = s.limits;
  const auto fail = [&](const std::string& where, const std::string& what, double needed, const char* key, double limit,
                        const char* unit) {
    std::ostringstream m;
    m.precision(3);
    m << source << ": " << where << ": the reference needs " << what << " " << needed << " " << unit << ", above "
      << 100 * keep << " % of limits." << key << " = " << limit << " " << unit
      << " (the controller keeps the rest to correct errors): a wider curve, a lower speed, or a larger limit";
    throw InputError(m.str());
  };
  if (!s.path) {
    if (s.reference.kind == ReferenceKind::kCircle && limits.HasSteer()) {
      const double steer = std::abs(std::atan(l / s.reference.radius_m));
      if (steer > keep * limits.steer_max_rad)
        fail("reference", "steering", steer, "steer_rad", limits.steer_max_rad, "rad");
    }
    return;
  }
  const auto& samples = s.path->samples();
  double previous_steer = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double steer = std::atan(l * samples[i].curvature_per_m);
    const auto where = [&] { return "reference: " + s.path->WaypointName(samples[i].waypoint); };
    if (limits.HasSteer() && std::abs(steer) > keep * limits.steer_max_rad)
      fail(where(), "steering", std::abs(steer), "steer_rad", limits.steer_max_rad, "rad");
    if (limits.HasSteerRate() && i > 0 && samples[i].t_s > samples[i - 1].t_s) {
      const double rate = std::abs(steer - previous_steer) / (samples[i].t_s - samples[i - 1].t_s);
      if (rate > keep * limits.steer_rate_max_radps)
        fail(where(), "a steering rate", rate, "steer_rate_radps", limits.steer_rate_max_radps, "rad/s");
    }
    previous_steer = steer;
  }
}

// simulation (optional): duration, initial error, seed, plant and quantiser of the closed loop.
void ReadSimulation(JsonReader sim, Scenario* s) {
  if (sim.Has("duration_s")) s->simulation.duration_s = sim.Number("duration_s", DurationInRange, kDurationRule, 0.0);
  s->simulation.stop_lateral_error_m =
      sim.Number("stop_lateral_error_m", PositiveUpTo(kMaxStopLateralErrorM), PositiveUpToText(kMaxStopLateralErrorM),
                 s->simulation.stop_lateral_error_m);
  if (sim.Has("initial_error")) {
    const auto e = sim.Numbers(
        "initial_error", 3, [](double v) { return std::abs(v) <= kMaxInitialError; }, "|x| must be <= 1000");
    for (int i = 0; i < 3; ++i) s->simulation.initial_error[i] = e[i];
  }
  s->simulation.seed = static_cast<std::uint64_t>(sim.Integer("seed", 0, INT64_MAX, 1));
  s->simulation.plant = ParsePlantKind(sim.Enum("plant", {"linear", "kinematic", "dynamic"}, "linear"));
  if (sim.Has("steer_time_constant_s"))
    s->simulation.steer_time_constant_s = sim.Number("steer_time_constant_s", Between(0, kMaxSteerTimeConstantS),
                                                     BetweenText(0, kMaxSteerTimeConstantS), 0.0);
  if (sim.Has("input_delay_s"))
    s->simulation.input_delay_s =
        sim.Number("input_delay_s", Between(0, kMaxInputDelayS), BetweenText(0, kMaxInputDelayS), 0.0);
  s->simulation.quantizer = sim.Enum("quantizer", {"synthetic", "uniform"}, "synthetic") == "synthetic"
                                ? QuantizerKind::kSynthetic
                                : QuantizerKind::kUniform;
  sim.RejectUnknownKeys();
}

}  // namespace

Scenario ParseScenario(const nlohmann::json& document, const std::string& source) {
  Scenario s;
  JsonReader top(document, source, "");
  // clang-format off
  top.Expect({"schema", "name", "vehicle", "sample_time_s", "discretization", "reference", "reference_input",
              "reference_index", "weights", "horizon", "preview", "prediction_step", "quantizer", "dropout", "lmi",
              "alm", "solver", "grid", "limits", "simulation"});
  // clang-format on
  const std::string schema = top.String("schema");
  if (schema != kScenarioSchema) top.Fail("schema", "\"" + schema + "\" is not \"" + kScenarioSchema + "\"");
  s.name = top.String("name", "");
  ReadVehicle(top.Object("vehicle"), &s);
  s.vehicle.sample_time_s =
      top.Number("sample_time_s", PositiveUpTo(kMaxSampleTimeS), PositiveUpToText(kMaxSampleTimeS));
  s.vehicle.discretization = top.Enum("discretization", {"euler", "zoh"}, "euler") == "euler"
                                 ? Discretization::kEuler
                                 : Discretization::kZeroOrderHold;
  if (!s.actuator.IsValid(s.vehicle.sample_time_s)) {
    char text[96];
    std::snprintf(text, sizeof text, "%g s is more than %d samples of sample_time_s (%g s)", s.actuator.input_delay_s,
                  kMaxDelaySamples, s.vehicle.sample_time_s);
    top.Fail("vehicle.input_delay_s", text);
  }
  if (s.input_delay_range_s &&
      !ActuatorModel<double>{(*s.input_delay_range_s)[1], 0.0}.IsValid(s.vehicle.sample_time_s)) {
    char text[112];
    std::snprintf(text, sizeof text, "its high end %g s is more than %d samples of sample_time_s (%g s)",
                  (*s.input_delay_range_s)[1], kMaxDelaySamples, s.vehicle.sample_time_s);
    top.Fail("vehicle.input_delay_range_s", text);
  }
  ReadReference(top.Object("reference"), source, &s);
  s.reference_input = ParseReferenceInput(
      top.Enum("reference_input", {kReferenceInputNames.begin(), kReferenceInputNames.end()}, "sample"));
  s.reference_index = ParseReferenceIndex(
      top.Enum("reference_index", {kReferenceIndexNames.begin(), kReferenceIndexNames.end()}, "time"),
      "reference_index");
  s.join_distance_m =
      top.OptionalNumber("join_distance_m", PositiveUpTo(kMaxJoinDistanceM), PositiveUpToText(kMaxJoinDistanceM))
          .value_or(0.0);
  ReadWeights(top.Object("weights"), &s);
  s.horizon = static_cast<int>(top.Integer("horizon", 1, kMaxHorizon));
  if (top.Has("preview")) s.preview = top.Boolean("preview");
  s.prediction_step = static_cast<int>(top.Integer("prediction_step", 1, kMaxPredictionStep, 1));
  if (s.prediction_step > 1 && !s.preview)
    top.Fail("prediction_step",
             std::to_string(s.prediction_step) +
                 " needs \"preview\": true (the held operating point predicts with the sample time)");
  ReadQuantizer(top.Object("quantizer"), &s);
  ReadDropout(top.Object("dropout"), &s);
  if (top.Has("lmi")) ReadLmi(top.Object("lmi"), &s);
  if (top.Has("alm")) ReadAlm(top.Object("alm"), &s);
  EnumFromName(top.Enum("solver", {kSolverNames.begin(), kSolverNames.end()}, SolverName(s.solver)), kSolverNames,
               &s.solver);
  if (top.Has("grid")) ReadGrid(top.Object("grid"), &s);
  if (top.Has("limits")) {
    ReadLimits(top.Object("limits"), &s);
    CheckReferenceFitsLimits(s, source);
  }
  if (top.Has("simulation")) ReadSimulation(top.Object("simulation"), &s);
  top.RejectUnknownKeys();
  return s;
}

std::optional<std::array<double, 2>> IdentifiedDelayRange(const Scenario& s) {
  if (s.input_delay_range_s) {
    if ((*s.input_delay_range_s)[0] < (*s.input_delay_range_s)[1]) return s.input_delay_range_s;
    return std::nullopt;
  }
  const double d = s.actuator.input_delay_s;
  if (!(d > 0)) return std::nullopt;
  double high = kDefaultDelayRangeHigh * d;
  // Above the predictor's buffer: the most samples it holds, but never below the told delay.
  if (!ActuatorModel<double>{high, 0.0}.IsValid(s.vehicle.sample_time_s))
    high = std::max(d, static_cast<double>(kMaxDelaySamples) * s.vehicle.sample_time_s);
  return std::array<double, 2>{kDefaultDelayRangeLow * d, high};
}

Scenario LoadScenario(const std::string& path) {
  return ParseScenario(ParseJsonText(ReadInputFile(path, "scenario"), path), path);
}

std::optional<double> Scenario::BodyWidth_m() const {
  if (vehicle_width_m) return vehicle_width_m;
  if (path && path->vehicle_width_m() > 0) return path->vehicle_width_m();
  return std::nullopt;
}

ReferenceSample<double> Scenario::Sample(double t_s) const {
  return path ? path->Sample(t_s, vehicle.wheelbase_m) : reference.Sample(t_s, vehicle.wheelbase_m);
}

ReferenceSample<double> Scenario::ControlSample(double t_s) const {
  const ReferenceSample<double> now = Sample(t_s);
  if (reference_input == ReferenceInput::kSample) return now;
  // An open path's last sample: the reference stops at the end point, which no constant input
  // reaches from the path's speed; that sample keeps its own input.
  if (const std::optional<double> end = EndTime_s(); end && t_s + vehicle.sample_time_s > *end) return now;
  return IntervalInput(now, Sample(t_s + vehicle.sample_time_s), vehicle.wheelbase_m);
}

ReferenceRange Scenario::Range(double span_s) const {
  ReferenceRange r;
  bool first = true;
  auto add = [&](double speed, double steer) {
    if (first) {
      r.speed_min_mps = r.speed_max_mps = speed;
      r.steer_min_rad = r.steer_max_rad = steer;
      first = false;
      return;
    }
    r.speed_min_mps = std::min(r.speed_min_mps, speed);
    r.speed_max_mps = std::max(r.speed_max_mps, speed);
    r.steer_min_rad = std::min(r.steer_min_rad, steer);
    r.steer_max_rad = std::max(r.steer_max_rad, steer);
  };
  if (path) {
    for (const PathReference::PathSample& p : path->samples()) {
      if (span_s > 0 && !path->closed() && p.t_s > span_s) break;
      add(p.speed_mps, std::atan(vehicle.wheelbase_m * p.curvature_per_m));
      if (reference_input == ReferenceInput::kInterval) {  // the operating points the controller sees
        const ReferenceSample<double> c = ControlSample(p.t_s);
        add(c.speed_mps, c.steer_rad);
      }
    }
    return r;
  }
  if (reference.kind == ReferenceKind::kCircle) {
    const ReferenceSample<double> c = ControlSample(0.0);
    add(c.speed_mps, c.steer_rad);
    return r;
  }
  const double period = reference.PeriodS();
  const double span = span_s > 0 ? std::min(span_s, period) : period;
  const int n = std::max(2, static_cast<int>(std::ceil(4 * span / vehicle.sample_time_s)));
  for (int i = 0; i <= n; ++i) {
    const ReferenceSample<double> c = ControlSample(span * i / n);
    add(c.speed_mps, c.steer_rad);
  }
  return r;
}

std::optional<double> Scenario::EndTime_s() const {
  if (path && !path->closed()) return path->duration_s();
  return std::nullopt;
}

std::optional<double> Scenario::LapTime_s() const {
  if (path) return path->closed() ? std::optional<double>(path->duration_s()) : std::nullopt;
  const double period = reference.PeriodS();
  return period > 0 ? std::optional<double>(period) : std::nullopt;
}

double Scenario::DefaultDuration_s() const {
  if (simulation.duration_s) return *simulation.duration_s;
  // With the arc index the reference's clock is the vehicle's own: an open path's run ends when
  // the vehicle's foot reaches the end, which a vehicle behind its schedule does later; twice the
  // path's time bounds it.
  const double lead = reference_index == ReferenceIndex::kArc ? 2.0 : 1.0;
  if (const auto end = EndTime_s()) return std::min(std::max(lead * *end, vehicle.sample_time_s), kMaxDurationS);
  return 15.0;
}

OperatingPoint<double> Scenario::DefaultOperatingPoint(double heading_rad) const {
  if (path) {
    const PathReference::PathSample* best = nullptr;
    double best_diff = 0;
    for (const auto& sample : path->samples()) {
      const double diff = std::abs(WrapAngle(sample.heading_rad - heading_rad));
      if (!best || diff < best_diff) best = &sample, best_diff = diff;
    }
    return {heading_rad, best->speed_mps, std::atan(vehicle.wheelbase_m * best->curvature_per_m)};
  }
  if (reference.kind == ReferenceKind::kCircle) {
    const auto sample = reference.Sample(0.0, vehicle.wheelbase_m);
    return {heading_rad, sample.speed_mps, sample.steer_rad};
  }
  // Scan one period, then refine the best sample by bisection on the wrapped heading difference.
  const double span = reference.PeriodS();
  constexpr int kScan = 20000;
  auto diff = [&](double t) { return WrapAngle(reference.Sample(t, vehicle.wheelbase_m).heading_rad - heading_rad); };
  double best_t = 0, best = std::abs(diff(0));
  for (int i = 1; i < kScan; ++i) {
    const double t = span * i / kScan;
    const double d = std::abs(diff(t));
    if (d < best) best = d, best_t = t;
  }
  double lo = std::max(0.0, best_t - span / kScan), hi = best_t + span / kScan;
  if (diff(lo) * diff(hi) < 0) {
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (diff(lo) * diff(mid) <= 0 ? hi : lo) = mid;
    }
    best_t = 0.5 * (lo + hi);
  }
  const auto sample = reference.Sample(best_t, vehicle.wheelbase_m);
  return {heading_rad, sample.speed_mps, sample.steer_rad};
}

nlohmann::json LmiParametersJson(const Scenario& s) {
  nlohmann::json j;
  j["sample_time_s"] = s.vehicle.sample_time_s;
  j["wheelbase_m"] = s.vehicle.wheelbase_m;
  // Only when it is not the paper's: the hash of every Euler table stays what it was.
  if (s.vehicle.discretization == Discretization::kZeroOrderHold) j["discretization"] = "zoh";
  j["Q1"] = s.q1;
  j["Q2"] = s.q2;
  j["error_bound"] = s.error_bound;
  j["range"] = s.range;
  // Only when it is not the paper's, as the discretisation: every existing hash stays what it was.
  if (s.input_units != std::array<double, 2>{1.0, 1.0}) j["input_units"] = s.input_units;
  j["success_probability"] = s.success_probability;
  j["multiplier"] = ToString(s.lmi.multiplier);
  j["objective"] = ToString(s.lmi.objective);
  j["margin"] = s.lmi.margin;
  return j;
}

std::string Fnv1a64Hex(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(h));
  return buffer;
}

ControllerConfig<double> ControllerConfigFromScenario(const Scenario& s, SolverKind solver) {
  ControllerConfig<double> c;
  c.vehicle = s.vehicle;
  c.q1_diag = StateVector<double>(s.q1[0], s.q1[1], s.q1[2]);
  c.q2_diag = InputVector<double>(s.q2[0], s.q2[1]);
  c.gamma_bar = s.success_probability;
  c.quantizer_error_bound = s.error_bound;
  c.quantizer_range = s.range;
  c.input_units = InputVector<double>(s.input_units[0], s.input_units[1]);
  c.join_distance_m = s.join_distance_m;
  c.solver = solver;
  c.alm = s.alm;
  c.limits = s.limits;
  c.first_input_uncertainty = s.first_input_uncertainty;
  c.prediction_step = s.prediction_step;
  if (UsesFeedforward(s.slip_compensation)) {
    const VehicleDynamics& d = s.dynamics;
    const double l = s.vehicle.wheelbase_m;
    c.slip = SlipModel<double>::FromVehicle(d.mass_kg, d.yaw_inertia_kgm2, d.FrontAxle(l), l,
                                            d.cornering_stiffness_front_npr, d.cornering_stiffness_rear_npr);
  }
  c.observer.enabled = UsesObserver(s.slip_compensation);
  c.observer.time_constant_s = s.observer_time_constant_s;
  c.observer.lateral_accel = s.observer_lateral_accel;
  return c;
}

}  // namespace almmpc
