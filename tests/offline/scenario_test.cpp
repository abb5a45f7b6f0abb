// Scenario files: the examples load with the paper's parameters; invalid ones are refused
// with a message naming the key and the rule.
#include "offline/scenario/scenario.h"

#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "offline/scenario/input_error.h"
#include "sim/plant.h"
#include "test_paths.h"

namespace almmpc {
namespace {

nlohmann::json Example1Json() {
  std::ifstream in(test::Example1());
  return nlohmann::json::parse(in);
}

std::string ErrorOf(const nlohmann::json& doc) {
  try {
    ParseScenario(doc, "s.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("the example scenarios carry the paper's Section 4 parameters", "[scenario]") {
  const Scenario e1 = LoadScenario(test::Example1());
  CHECK(e1.reference.kind == ReferenceKind::kCircle);
  CHECK(e1.reference.radius_m == 0.8);
  CHECK(e1.reference.speed_mps == 0.4);
  CHECK(e1.vehicle.sample_time_s == 0.1);
  CHECK(e1.vehicle.wheelbase_m == 0.2);
  CHECK(e1.q1 == std::array<double, 3>{2, 2, 2});
  CHECK(e1.q2 == std::array<double, 2>{0.05, 0.05});
  CHECK(e1.horizon == 2);
  CHECK_FALSE(e1.preview);                  // the paper's held operating point
  CHECK_FALSE(e1.first_input_uncertainty);  // the paper's (26)
  CHECK(e1.error_bound == 1);
  CHECK(e1.range == 10);
  CHECK(e1.input_units == std::array<double, 2>{1, 1});  // the paper's units
  CHECK(e1.success_probability == 0.9);
  CHECK(e1.alm.max_iterations == 100);
  CHECK(e1.alm.eta == 0.01);
  // The circle's angular speed v/r = 0.5 rad/s, as the paper states.
  CHECK(e1.reference.Sample(0, 0.2).heading_rate_radps == Approx(0.5));
  const Scenario e2 = LoadScenario(test::Example2());
  CHECK(e2.reference.kind == ReferenceKind::kFigureEight);
  CHECK(e2.lmi.multiplier == Multiplier::kScalar);
  CHECK(e2.grid.speed_mps.has_value());
  CHECK(e2.grid.steer_rad.has_value());
}

TEST_CASE("invalid scenarios are refused naming the key", "[scenario][validation]") {
  struct Case {
    std::string pointer;
    nlohmann::json value;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {"/dropout/success_probability", 1.0, "dropout.success_probability"},
      {"/dropout/success_probability", 0.0, "open interval (0, 1)"},
      {"/sample_time_s", 0.0, "sample_time_s"},
      {"/reference_index", "distance", "reference_index: \"distance\" is not one of \"time\", \"arc\""},
      {"/join_distance_m", 0.0, "join_distance_m"},
      {"/join_distance_m", 2000.0, "join_distance_m"},
      {"/sample_time_s", -0.1, "must be > 0"},
      {"/vehicle/wheelbase_m", -0.2, "vehicle.wheelbase_m"},
      {"/weights/Q1/1", 0.0, "weights.Q1[1]"},
      {"/weights/Q2", nlohmann::json::array({1.0}), "weights.Q2"},
      {"/quantizer/range", 0.5, "quantizer.range"},
      {"/horizon", 0, "horizon"},
      {"/horizon", 1000000, "horizon"},
      {"/horizon", 2.5, "expected an integer"},
      {"/preview", "yes", "preview"},
      {"/quantizer/uncertainty", "all", "quantizer.uncertainty: \"all\" is not one of \"sequence\", \"first\""},
      {"/quantizer/input_units", nlohmann::json::array({1.0}), "quantizer.input_units"},
      {"/quantizer/input_units", nlohmann::json::array({1.0, 0.0}), "quantizer.input_units[1]"},
      {"/quantizer/input_units", nlohmann::json::array({-1.0, 1.0}), "must be in [1e-06, 1e+06]"},
      {"/quantizer/input_units", "weights", "quantizer.input_units"},
      {"/reference/speed_mps", 0.0, "reference.speed_mps"},
      {"/reference/kind", "spiral", "reference.kind"},
      {"/grid/phi_points", 1, "grid.phi_points"},
      {"/grid/phi_points", 0, "grid.phi_points"},
      {"/schema", "almmpc.scenario/9", "schema"},
      {"/lmi/objective", "feasp", "lmi.objective"},
      {"/alm/sigma0", "one", "alm.sigma0"},
      {"/simulation/plant", "bicycle", "simulation.plant: \"bicycle\" is not one of"},
      {"/simulation/steer_time_constant_s", -0.1, "simulation.steer_time_constant_s: -0.1 violates the rule"},
      {"/simulation/steer_time_constant_s", 6.0, "must be in [0, 5]"},
      {"/simulation/input_delay_s", 2.5, "simulation.input_delay_s: 2.5 violates the rule: must be in [0, 2]"},
      {"/vehicle/mass_kg", 0.0, "vehicle.mass_kg"},
      {"/vehicle/yaw_inertia_kgm2", -1.0, "vehicle.yaw_inertia_kgm2"},
      {"/vehicle/front_axle_m", 0.2,
       "vehicle.front_axle_m: 0.2 violates the rule: must be > 0 and < vehicle.wheelbase_m"},
      {"/vehicle/front_axle_m", 0.0, "vehicle.front_axle_m"},
      {"/vehicle/cornering_stiffness_front_npr", 1e9, "vehicle.cornering_stiffness_front_npr"},
      {"/vehicle/cornering_stiffness_rear_npr", "stiff", "vehicle.cornering_stiffness_rear_npr: expected a number"},
      {"/vehicle/slip_compensation", "estimator",
       "vehicle.slip_compensation: \"estimator\" is not one of \"none\", \"feedforward\", \"observer\", "
       "\"feedforward+observer\""},
      {"/vehicle/observer_time_constant_s", 0.0,
       "vehicle.observer_time_constant_s: 0.0 violates the rule: must be > 0 and <= 60"},
      {"/vehicle/observer_time_constant_s", 61.0, "vehicle.observer_time_constant_s"},
      {"/vehicle/observer_model", "gradient",
       "vehicle.observer_model: \"gradient\" is not one of \"constant\", \"lateral-acceleration\""},
  };
  for (const Case& c : cases) {
    nlohmann::json doc = Example1Json();
    doc[nlohmann::json::json_pointer(c.pointer)] = c.value;
    const std::string message = ErrorOf(doc);
    INFO(c.pointer << " -> " << message);
    CHECK(message.find(c.fragment) != std::string::npos);
    CHECK(message.find("s.json") == 0);
    CHECK(message.find('\n') == std::string::npos);
  }
}

TEST_CASE("a figure-eight needs a frequency ratio p : q with a period and no cusp", "[scenario][validation]") {
  std::ifstream in(test::Example2());
  const nlohmann::json example2 = nlohmann::json::parse(in);
  CHECK(ErrorOf(example2).empty());  // 1 : 2
  for (const auto& [w, fragment] :
       {std::pair{nlohmann::json::array({0.1, 0.1 * std::sqrt(2.0)}), "is not p/q with integers p, q <= 16"},
        std::pair{nlohmann::json::array({0.1, 1.7}), "is not p/q"},  // 1 : 17
        std::pair{nlohmann::json::array({0.3, 0.1}), "3 : 1 has both terms odd"},
        std::pair{nlohmann::json::array({0.2, 0.2}), "1 : 1 has both terms odd"}}) {
    nlohmann::json doc = example2;
    doc["reference"]["frequency_radps"] = w;
    const std::string message = ErrorOf(doc);
    INFO(w.dump() << " -> " << message);
    CHECK(message.find("s.json: reference.frequency_radps: ") == 0);
    CHECK(message.find(fragment) != std::string::npos);
  }
  nlohmann::json doc = example2;
  doc["reference"]["frequency_radps"] = {0.3, 0.2};  // 3 : 2
  CHECK(ErrorOf(doc).empty());
}

TEST_CASE("a run's length: the scenario's duration, else an open path's end, else 15 s", "[scenario]") {
  std::ifstream in(test::SourcePath("configs/car-double-lane-change.json"));
  nlohmann::json doc = nlohmann::json::parse(in);
  const Scenario given = ParseScenario(doc, "dlc.json");
  REQUIRE(given.simulation.duration_s.has_value());
  CHECK(given.DefaultDuration_s() == *given.simulation.duration_s);
  doc["simulation"].erase("duration_s");
  const Scenario open = ParseScenario(doc, "dlc.json");
  REQUIRE(open.EndTime_s().has_value());
  CHECK(open.DefaultDuration_s() == *open.EndTime_s());
  CHECK(open.LapTime_s() == std::nullopt);
  nlohmann::json circle = Example1Json();
  circle["simulation"].erase("duration_s");
  const Scenario e1 = ParseScenario(circle, "e1.json");
  CHECK(e1.DefaultDuration_s() == 15.0);
  REQUIRE(e1.LapTime_s().has_value());
  CHECK(*e1.LapTime_s() == Approx(2 * kPi * 0.8 / 0.4));  // the circle's lap: 2πr/v
  CHECK(e1.simulation.stop_lateral_error_m == 5.0);
  circle["simulation"]["stop_lateral_error_m"] = 0.0;
  CHECK(ErrorOf(circle).find("simulation.stop_lateral_error_m") != std::string::npos);
}

TEST_CASE("a reference that needs more than 90 % of a steering limit is refused, naming the waypoint",
          "[scenario][validation]") {
  // car-circle: δ_d = atan(2.7/50) = 0.0539 rad: a 0.06 rad limit leaves it 0.054 (90 %) and passes,
  // 0.059 rad leaves 0.0531 and is refused.
  std::ifstream circle_in(test::SourcePath("configs/car-circle.json"));
  const nlohmann::json circle = nlohmann::json::parse(circle_in);
  nlohmann::json doc = circle;
  doc["limits"]["steer_rad"] = 0.06;
  CHECK(ErrorOf(doc).empty());
  doc["limits"]["steer_rad"] = 0.059;
  CHECK(ErrorOf(doc).find("s.json: reference: the reference needs steering 0.0539 rad, above 90 % of "
                          "limits.steer_rad = 0.059 rad") == 0);
  // car-loop's CSV at a rate limit it cannot meet: the message names the file and line.
  const std::string loop_path = test::SourcePath("configs/car-loop.json");
  std::ifstream loop_in(loop_path);
  doc = nlohmann::json::parse(loop_in);
  doc["limits"]["steer_rate_radps"] = 0.01;
  std::string message;
  try {
    ParseScenario(doc, loop_path);
  } catch (const InputError& e) {
    message = e.what();
  }
  INFO(message);
  CHECK(message.find("reference: ") != std::string::npos);
  CHECK(message.find("car-loop.csv:") != std::string::npos);
  CHECK(message.find("a steering rate") != std::string::npos);
  CHECK(message.find("above 90 % of limits.steer_rate_radps = 0.01 rad/s") != std::string::npos);
  // The shipped car configurations fit their limits.
  for (const char* name : {"car-circle", "car-loop", "car-double-lane-change"})
    CHECK_NOTHROW(LoadScenario(test::SourcePath(std::string("configs/") + name + ".json")));
}

TEST_CASE("unknown keys are refused with a did-you-mean", "[scenario][validation]") {
  nlohmann::json doc = Example1Json();
  doc["horizn"] = 2;
  CHECK(ErrorOf(doc).find("did you mean \"horizon\"") != std::string::npos);
  doc = Example1Json();
  doc["dropout"].erase("success_probability");
  CHECK(ErrorOf(doc).find("dropout.success_probability: missing required key") != std::string::npos);
  // A misspelled required key: the message names the missing key and the misspelling.
  doc = Example1Json();
  doc["sample_tme_s"] = doc["sample_time_s"];
  doc.erase("sample_time_s");
  CHECK(ErrorOf(doc) ==
        "s.json: sample_time_s: missing required key (the file has the unknown key \"sample_tme_s\": a misspelling?)");
  // An optional key the file does not have is still a known name for the did-you-mean.
  std::ifstream car(test::SourcePath("configs/car-circle.json"));
  doc = nlohmann::json::parse(car);
  doc["limits"]["steer_rate_rad_s"] = doc["limits"]["steer_rate_radps"];
  doc["limits"].erase("steer_rate_radps");
  CHECK(ErrorOf(doc) == "s.json: limits.steer_rate_rad_s: unknown key (did you mean \"steer_rate_radps\"?)");
  doc = Example1Json();
  doc["simulation"]["stop_lateral_error"] = 1.0;
  CHECK(ErrorOf(doc).find("did you mean \"stop_lateral_error_m\"") != std::string::npos);
}

namespace {

// The scenario `doc` with `key` of the object at `pointer` renamed to `renamed`.
nlohmann::json Renamed(nlohmann::json doc, const nlohmann::json::json_pointer& pointer, const std::string& key,
                       const std::string& renamed) {
  nlohmann::json& object = doc[pointer];
  object[renamed] = object[key];
  object.erase(key);
  return doc;
}

std::string ErrorOf(const nlohmann::json& doc, const std::string& source) {
  try {
    ParseScenario(doc, source);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("top-level unknown keys and missing keys name the closest known key", "[scenario][validation]") {
  nlohmann::json doc = Renamed(Example1Json(), ""_json_pointer, "horizon", "horizn");
  CHECK(ErrorOf(doc) ==
        "s.json: horizon: missing required key (the file has the unknown key \"horizn\": a misspelling?)");
  doc = Example1Json();
  doc["simulaton"] = {{"seed", 3}};
  CHECK(ErrorOf(doc) == "s.json: simulaton: unknown key (did you mean \"simulation\"?)");
  // A name with a suffix looks like the key it extends.
  doc = Renamed(Example1Json(), ""_json_pointer, "horizon", "horizon_steps");
  CHECK(ErrorOf(doc) ==
        "s.json: horizon: missing required key (the file has the unknown key \"horizon_steps\": a misspelling?)");
  // A missing key beside an unknown key unlike it: both are named.
  doc = Renamed(Example1Json(), ""_json_pointer, "horizon", "steps");
  CHECK(ErrorOf(doc) == "s.json: horizon: missing required key (the file has the unknown key \"steps\")");
  doc = Renamed(Example1Json(), "/weights"_json_pointer, "Q1", "state");
  CHECK(ErrorOf(doc) == "s.json: weights.Q1: missing required key (the file has the unknown key \"state\")");
  // A key of a branch the file did not take is still known (grid.speed_points with explicit axes).
  doc = Example1Json();
  doc["grid"]["speed_point"] = 3;
  CHECK(ErrorOf(doc) == "s.json: grid.speed_point: unknown key (did you mean \"speed_points\"?)");
  // An unknown key like no known one still names the closest.
  doc = Example1Json();
  doc["vehicle"]["colour"] = "red";
  CHECK(ErrorOf(doc).find("s.json: vehicle.colour: unknown key (the closest known key is \"") == 0);
}

TEST_CASE("every key of the shipped scenarios, misspelled, is named in the message", "[scenario][validation]") {
  // For each key of each object of each shipped scenario: with one letter appended the parse
  // fails, naming the key (a required one as missing beside its misspelling, an optional one as the
  // did-you-mean of the misspelling); and an unknown key unlike any names the closest known key.
  for (const char* name :
       {"example1-circle", "example2-figure-eight", "car-circle", "car-loop", "car-double-lane-change"}) {
    const std::string path = test::SourcePath(std::string("configs/") + name + ".json");
    std::ifstream in(path);
    const nlohmann::json original = nlohmann::json::parse(in);
    REQUIRE(ErrorOf(original, path).empty());
    std::vector<nlohmann::json::json_pointer> objects{""_json_pointer};
    for (const auto& [key, value] : original.items())
      if (value.is_object()) objects.push_back(nlohmann::json::json_pointer("/" + key));
    for (const auto& pointer : objects) {
      const std::string prefix = pointer.empty() ? "" : pointer.to_string().substr(1) + ".";
      for (const auto& [key, value] : original[pointer].items()) {
        const std::string message = ErrorOf(Renamed(original, pointer, key, key + "q"), path);
        INFO(name << ": " << prefix << key << ": " << message);
        const bool as_missing = message == path + ": " + prefix + key +
                                               ": missing required key (the file has the unknown key \"" + key +
                                               "q\": a misspelling?)";
        const bool as_unknown =
            message == path + ": " + prefix + key + "q: unknown key (did you mean \"" + key + "\"?)";
        CHECK((as_missing || as_unknown));
      }
      nlohmann::json odd = original;
      odd[pointer]["zzzzzzzz"] = 1;
      const std::string message = ErrorOf(odd, path);
      INFO(message);
      CHECK(message.find(path + ": " + prefix + "zzzzzzzz: unknown key (the closest known key is \"") == 0);
    }
  }
}

TEST_CASE("reference.fit: bounded-curvature narrows the shipped loop's steering range", "[scenario][path]") {
  const std::string path = test::SourcePath("configs/car-loop.json");
  std::ifstream in(path);
  nlohmann::json doc = nlohmann::json::parse(in);
  const ReferenceRange spline = ParseScenario(doc, path).Range();
  doc["reference"]["fit"] = "bounded-curvature";
  const ReferenceRange bounded = ParseScenario(doc, path).Range();
  INFO("δ_d in [" << spline.steer_min_rad << ", " << spline.steer_max_rad << "] (spline), [" << bounded.steer_min_rad
                  << ", " << bounded.steer_max_rad << "] (bounded)");
  CHECK(bounded.steer_min_rad >= spline.steer_min_rad);
  CHECK(bounded.steer_max_rad <= spline.steer_max_rad);
  CHECK(bounded.steer_max_rad - bounded.steer_min_rad < spline.steer_max_rad - spline.steer_min_rad);
  doc["reference"]["fit"] = "smooth";
  CHECK(ErrorOf(doc, path) == path + ": reference.fit: \"smooth\" is not one of \"spline\", \"bounded-curvature\"");
}

TEST_CASE("vehicle.width_m: optional, positive, at most 10 m, the gates' body", "[scenario][validation]") {
  nlohmann::json doc = Example1Json();
  CHECK_FALSE(ParseScenario(doc, "s.json").BodyWidth_m().has_value());
  doc["vehicle"]["width_m"] = 0.15;
  CHECK(ParseScenario(doc, "s.json").BodyWidth_m() == 0.15);
  for (const double bad : {0.0, -1.0, 10.5}) {
    doc["vehicle"]["width_m"] = bad;
    CHECK(ErrorOf(doc).find("s.json: vehicle.width_m: ") == 0);
    CHECK(ErrorOf(doc).find("violates the rule: must be > 0 and <= 10") != std::string::npos);
  }
  // The double lane change: laid out for vehicle.width_m when the reference names no width;
  // a reference width lays the gates out for it, the body stays the vehicle's.
  std::ifstream in(test::SourcePath("configs/car-double-lane-change.json"));
  doc = nlohmann::json::parse(in);
  doc["reference"].erase("vehicle_width_m");
  CHECK(ErrorOf(doc) == "s.json: reference.vehicle_width_m: missing required key");
  doc["vehicle"]["width_m"] = 2.0;
  const Scenario wide = ParseScenario(doc, "s.json");
  CHECK(wide.BodyWidth_m() == 2.0);
  CHECK(wide.path->vehicle_width_m() == 2.0);
  CHECK(wide.path->gates()[0].width_m == Approx(1.1 * 2.0 + 0.25));
  doc["reference"]["vehicle_width_m"] = 1.8;
  const Scenario narrow_gates = ParseScenario(doc, "s.json");
  CHECK(narrow_gates.BodyWidth_m() == 2.0);
  CHECK(narrow_gates.path->gates()[0].width_m == Approx(1.1 * 1.8 + 0.25));
}

}  // namespace almmpc

namespace almmpc {

TEST_CASE("plant keys: dynamic plant, lag, delay and the dynamic bicycle's data, with defaults", "[scenario][plant]") {
  const Scenario e1 = LoadScenario(test::Example1());
  CHECK(e1.simulation.plant == PlantKind::kLinear);
  CHECK(!e1.simulation.steer_time_constant_s);
  CHECK(!e1.simulation.input_delay_s);
  CHECK(e1.dynamics.mass_kg == 1573);
  CHECK(e1.dynamics.yaw_inertia_kgm2 == 2873);
  CHECK(e1.dynamics.front_axle_m == Approx(0.2 * 1.1 / 2.68));  // the default fraction of l
  CHECK(e1.dynamics.cornering_stiffness_front_npr == 160000);
  CHECK(e1.dynamics.cornering_stiffness_rear_npr == 160000);

  nlohmann::json doc = Example1Json();
  doc["simulation"]["plant"] = "dynamic";
  doc["simulation"]["steer_time_constant_s"] = 0.15;
  doc["simulation"]["input_delay_s"] = 0.05;
  doc["vehicle"] = {{"wheelbase_m", 2.7},
                    {"mass_kg", 1500},
                    {"yaw_inertia_kgm2", 2400},
                    {"front_axle_m", 1.2},
                    {"cornering_stiffness_front_npr", 90000},
                    {"cornering_stiffness_rear_npr", 95000}};
  doc["reference"]["radius_m"] = 30;
  const Scenario s = ParseScenario(doc, "s.json");
  CHECK(s.simulation.plant == PlantKind::kDynamic);
  CHECK(s.simulation.steer_time_constant_s == 0.15);
  CHECK(s.simulation.input_delay_s == 0.05);
  CHECK(s.dynamics.mass_kg == 1500);
  CHECK(s.dynamics.yaw_inertia_kgm2 == 2400);
  CHECK(s.dynamics.front_axle_m == 1.2);
  CHECK(s.dynamics.cornering_stiffness_front_npr == 90000);
  CHECK(s.dynamics.cornering_stiffness_rear_npr == 95000);
  CHECK(ToString(ParsePlantKind("dynamic")) == "dynamic");
  CHECK_THROWS_AS(ParsePlantKind("bicycle"), InputError);
}

}  // namespace almmpc

#include "sim/simulator.h"

namespace almmpc {

TEST_CASE(
    "vehicle.input_delay_s and steer_time_constant_s: the controller's actuator, the plant's unless simulation "
    "overrides",
    "[scenario][actuator]") {
  nlohmann::json doc = Example1Json();
  CHECK(!ParseScenario(doc, "s.json").actuator.Any());
  doc["vehicle"]["input_delay_s"] = 0.2;
  doc["vehicle"]["steer_time_constant_s"] = 0.3;
  const Scenario known = ParseScenario(doc, "s.json");
  CHECK(known.actuator.input_delay_s == 0.2);
  CHECK(known.actuator.steer_time_constant_s == 0.3);
  CHECK(PlantParams::FromScenario(known).input_delay_s == 0.2);
  CHECK(PlantParams::FromScenario(known).steer_time_constant_s == 0.3);
  doc["simulation"]["input_delay_s"] = 0.3;
  doc["simulation"]["steer_time_constant_s"] = 0.0;
  const Scenario mismatched = ParseScenario(doc, "s.json");
  CHECK(mismatched.actuator.input_delay_s == 0.2);
  CHECK(PlantParams::FromScenario(mismatched).input_delay_s == 0.3);
  CHECK(PlantParams::FromScenario(mismatched).steer_time_constant_s == 0.0);
  // More samples of delay than the predictor's fixed buffer holds (T = 0.005 s: 2 s is 400).
  nlohmann::json fast = Example1Json();
  fast["sample_time_s"] = 0.005;
  fast["vehicle"]["input_delay_s"] = 2.0;
  CHECK_THROWS_WITH(ParseScenario(fast, "s.json"),
                    Catch::Contains("vehicle.input_delay_s: 2 s is more than 254 samples of sample_time_s"));
  nlohmann::json negative = Example1Json();
  negative["vehicle"]["steer_time_constant_s"] = -0.1;
  CHECK_THROWS_WITH(ParseScenario(negative, "s.json"), Catch::Contains("vehicle.steer_time_constant_s"));
}

TEST_CASE("vehicle.input_delay_range_s: a range that holds the told delay, refused otherwise with the key named",
          "[scenario][actuator][identifier]") {
  nlohmann::json doc = Example1Json();
  CHECK(!ParseScenario(doc, "s.json").input_delay_range_s);
  doc["vehicle"]["input_delay_s"] = 0.2;
  doc["vehicle"]["input_delay_range_s"] = {0.1, 0.3};
  const Scenario s = ParseScenario(doc, "s.json");
  REQUIRE(s.input_delay_range_s);
  CHECK((*s.input_delay_range_s)[0] == 0.1);
  CHECK((*s.input_delay_range_s)[1] == 0.3);
  const std::pair<nlohmann::json, const char*> bad[] = {
      {nlohmann::json::array({0.3, 0.1}), "low <= high"},
      {nlohmann::json::array({0.1, 0.1}), "must hold vehicle.input_delay_s"},
      {nlohmann::json::array({0.25, 0.4}), "must hold vehicle.input_delay_s"},
      {nlohmann::json::array({0.0, 0.15}), "must hold vehicle.input_delay_s"},
      {nlohmann::json::array({-0.1, 0.3}), "vehicle.input_delay_range_s"},
      {nlohmann::json::array({0.1}), "vehicle.input_delay_range_s"},
      {nlohmann::json("0.1,0.3"), "vehicle.input_delay_range_s"}};
  for (const auto& [range, reason] : bad) {
    INFO(range.dump());
    nlohmann::json d = doc;
    d["vehicle"]["input_delay_range_s"] = range;
    CHECK_THROWS_WITH(ParseScenario(d, "s.json"),
                      Catch::Contains("vehicle.input_delay_range_s") && Catch::Contains(reason));
  }
  // A high end beyond the predictor's buffer (T = 0.005 s: 1.5 s is 300 samples).
  nlohmann::json fast = doc;
  fast["sample_time_s"] = 0.005;
  fast["vehicle"]["input_delay_range_s"] = {0.1, 1.5};
  CHECK_THROWS_WITH(ParseScenario(fast, "s.json"),
                    Catch::Contains("vehicle.input_delay_range_s: its high end 1.5 s is more than 254 samples"));
}

TEST_CASE("the delay range identified: the stated one, none for [d, d], by default [0.5 d, 1.5 d] when d > 0",
          "[scenario][actuator][identifier]") {
  nlohmann::json doc = Example1Json();
  // The paper's: no delay, no range, nothing identified.
  CHECK(!IdentifiedDelayRange(ParseScenario(doc, "s.json")));
  doc["vehicle"]["input_delay_s"] = 0.2;
  const Scenario by_default = ParseScenario(doc, "s.json");
  CHECK(!by_default.input_delay_range_s);
  const auto range = IdentifiedDelayRange(by_default);
  REQUIRE(range);
  CHECK((*range)[0] == Approx(0.1));
  CHECK((*range)[1] == Approx(0.3));
  // Stated: as stated; [d, d]: the told delay alone.
  doc["vehicle"]["input_delay_range_s"] = {0.15, 0.4};
  const auto stated = IdentifiedDelayRange(ParseScenario(doc, "s.json"));
  REQUIRE(stated);
  CHECK((*stated)[0] == 0.15);
  CHECK((*stated)[1] == 0.4);
  doc["vehicle"]["input_delay_range_s"] = {0.2, 0.2};
  const Scenario told = ParseScenario(doc, "s.json");
  REQUIRE(told.input_delay_range_s);
  CHECK(!IdentifiedDelayRange(told));
  // A stated range with d = 0 identifies in it; a default top beyond the predictor's buffer is
  // capped at kMaxDelaySamples samples and still holds the told delay (T = 0.005 s: 1.2 s is 240
  // samples, 1.8 s would be 360).
  nlohmann::json zero = Example1Json();
  zero["vehicle"]["input_delay_range_s"] = {0.0, 0.2};
  REQUIRE(IdentifiedDelayRange(ParseScenario(zero, "s.json")));
  nlohmann::json fast = Example1Json();
  fast["sample_time_s"] = 0.005;
  fast["vehicle"]["input_delay_s"] = 1.2;
  const Scenario capped = ParseScenario(fast, "s.json");
  const auto top = IdentifiedDelayRange(capped);
  REQUIRE(top);
  CHECK((*top)[0] == Approx(0.6));
  CHECK((*top)[1] >= 1.2);
  CHECK((*top)[1] < 1.8);
  CHECK(ActuatorModel<double>{(*top)[1], 0.0}.IsValid(capped.vehicle.sample_time_s));
}

TEST_CASE("vehicle.slip_compensation and observer_time_constant_s: every name parses, the default is none",
          "[scenario][observer]") {
  nlohmann::json doc = Example1Json();
  const Scenario plain = ParseScenario(doc, "s.json");
  CHECK(plain.slip_compensation == SlipCompensation::kNone);
  CHECK(plain.observer_time_constant_s == ObserverSettings<double>{}.time_constant_s);
  CHECK_FALSE(plain.observer_lateral_accel);  // vehicle.observer_model: constant by default
  CHECK_FALSE(ControllerConfigFromScenario(plain, SolverKind::kNewton).observer.lateral_accel);
  {
    nlohmann::json model = doc;
    model["vehicle"]["slip_compensation"] = "observer";
    model["vehicle"]["observer_model"] = "lateral-acceleration";
    const Scenario s = ParseScenario(model, "s.json");
    CHECK(s.observer_lateral_accel);
    CHECK(ControllerConfigFromScenario(s, SolverKind::kNewton).observer.lateral_accel);
    model["vehicle"]["observer_model"] = "constant";
    CHECK_FALSE(ParseScenario(model, "s.json").observer_lateral_accel);
  }
  const std::pair<const char*, SlipCompensation> names[] = {
      {"none", SlipCompensation::kNone},
      {"feedforward", SlipCompensation::kFeedforward},
      {"observer", SlipCompensation::kObserver},
      {"feedforward+observer", SlipCompensation::kFeedforwardObserver}};
  for (const auto& [name, value] : names) {
    INFO(name);
    doc["vehicle"]["slip_compensation"] = name;
    doc["vehicle"]["observer_time_constant_s"] = 0.25;
    const Scenario s = ParseScenario(doc, "s.json");
    CHECK(s.slip_compensation == value);
    CHECK(ToString(s.slip_compensation) == name);
    CHECK(s.observer_time_constant_s == 0.25);
    CHECK(UsesFeedforward(value) == (std::string(name).find("feedforward") != std::string::npos));
    CHECK(UsesObserver(value) == (std::string(name).find("observer") != std::string::npos));
  }
}

TEST_CASE("the alm block is the controller's AlmOptions, lambda_start_offset included", "[scenario][alm]") {
  const Scenario e1 = LoadScenario(test::Example1());
  CHECK(e1.alm.lambda_start_offset == AlmOptions<double>{}.lambda_start_offset);  // absent: the default
  nlohmann::json doc = Example1Json();
  doc["alm"] = {{"max_iterations", 37}, {"sigma0", 0.5}, {"rho", 1.5}, {"eta", 0.002}, {"lambda_start_offset", 1e-3}};
  const Scenario s = ParseScenario(doc, "s.json");
  CHECK(s.alm.max_iterations == 37);
  CHECK(s.alm.sigma0 == 0.5);
  CHECK(s.alm.rho == 1.5);
  CHECK(s.alm.eta == 0.002);
  CHECK(s.alm.lambda_start_offset == 1e-3);
  // The controller gets exactly these, field for field.
  const AlmOptions<double> given = ControllerConfigFromScenario(s, SolverKind::kAlm).alm;
  CHECK(given.max_iterations == 37);
  CHECK(given.sigma0 == 0.5);
  CHECK(given.rho == 1.5);
  CHECK(given.eta == 0.002);
  CHECK(given.lambda_start_offset == 1e-3);
  for (const auto& [value, fragment] : std::vector<std::pair<nlohmann::json, std::string>>{
           {0.0, "s.json: alm.lambda_start_offset: 0.0 violates the rule: must be in [1e-12, 1e+06]"},
           {1e-13, "s.json: alm.lambda_start_offset: 1e-13 violates the rule: must be in [1e-12, 1e+06]"},
           {2e6, "s.json: alm.lambda_start_offset: 2000000.0 violates the rule: must be in [1e-12, 1e+06]"},
           {"small", "s.json: alm.lambda_start_offset: expected a number, got \"small\""}}) {
    doc["alm"]["lambda_start_offset"] = value;
    CHECK(ErrorOf(doc) == fragment);
  }
}

TEST_CASE("prediction_step: optional, 1 by default, an integer in [1, 100] that needs preview",
          "[scenario][validation]") {
  nlohmann::json doc = Example1Json();
  const Scenario plain = ParseScenario(doc, "s.json");
  CHECK(plain.prediction_step == 1);
  CHECK(ControllerConfigFromScenario(plain, plain.solver).prediction_step == 1);
  doc["preview"] = true;
  doc["prediction_step"] = 4;
  const Scenario stepped = ParseScenario(doc, "s.json");
  CHECK(stepped.prediction_step == 4);
  CHECK(ControllerConfigFromScenario(stepped, stepped.solver).prediction_step == 4);
  for (const nlohmann::json& bad : {nlohmann::json(0), nlohmann::json(101), nlohmann::json(2.5)}) {
    doc["prediction_step"] = bad;
    CHECK(ErrorOf(doc).find("s.json: prediction_step: ") == 0);
  }
  doc["prediction_step"] = 2;
  doc["preview"] = false;
  CHECK(ErrorOf(doc) ==
        "s.json: prediction_step: 2 needs \"preview\": true (the held operating point predicts with the "
        "sample time)");
}

}  // namespace almmpc
