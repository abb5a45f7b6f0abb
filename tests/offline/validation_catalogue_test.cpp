// Validation catalogue: malformed scenarios, damaged tables and bad options, each run through
// the almmpc program. Every case must exit 2 with exactly one line on stderr that names the key
// path (or option, or file) and the rule, print nothing on stdout, and leave the output
// directory exactly as it was (same files, bytes and mtimes; no stray *.tmp.* file).
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace almmpc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const fs::path& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

std::string ReplaceAll(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

// What a case starts from: Example 1 and a certified 48-point table of it. A mutation edits the
// JSON, or sets raw bytes (for files that are not valid JSON).
struct Inputs {
  json scenario;
  json table;
  std::string scenario_text;  // used instead of `scenario` when not empty
  std::string table_text;
  std::map<std::string, std::string> files;  // further input files (path CSVs), by name
};

struct Case {
  const char* name;
  const char* args;  // {scenario}, {table}: the input files; {in}, {out}: their directories
  std::function<void(Inputs&)> mutate;
  std::vector<std::string> expected;  // fragments of the one-line message
};

// A number the JSON dump prints exactly as written, replaced in the text by a literal that
// JSON or double cannot hold.
constexpr double kMarker = 0.123456789;
constexpr const char* kMarkerText = "0.123456789";

json::json_pointer Ptr(const char* pointer) { return json::json_pointer(pointer); }
std::function<void(Inputs&)> SetScenario(const char* pointer, json value) {
  return [pointer, value](Inputs& in) { in.scenario[Ptr(pointer)] = value; };
}
std::function<void(Inputs&)> EraseScenario(const char* pointer) {
  return [pointer](Inputs& in) {
    const json::json_pointer p = Ptr(pointer);
    in.scenario[p.parent_pointer()].erase(p.back());
  };
}
std::function<void(Inputs&)> SetTable(const char* pointer, json value) {
  return [pointer, value](Inputs& in) { in.table[Ptr(pointer)] = value; };
}
std::function<void(Inputs&)> ScenarioLiteral(const char* pointer, const char* literal) {
  return [pointer, literal](Inputs& in) {
    in.scenario[Ptr(pointer)] = kMarker;
    in.scenario_text = ReplaceAll(in.scenario.dump(1), kMarkerText, literal);
  };
}
const std::function<void(Inputs&)> kUnchanged = [](Inputs&) {};
// A scenario whose reference is `reference` (kind path unless it says otherwise), with
// path.csv holding `csv` next to it.
std::function<void(Inputs&)> PathReference(const char* csv, json reference) {
  return [csv, reference](Inputs& in) {
    json r = {{"kind", "path"}, {"file", "path.csv"}, {"closed", false}};
    r.update(reference);
    in.scenario["reference"] = r;
    in.files["path.csv"] = csv;
  };
}
constexpr const char* kGoodPath = "x_m,y_m\n0,0\n1,0\n2,0.1\n3,0.3\n";

#define GRID "grid --config {scenario} --out {out}/table.json --threads 1"
#define CERTIFY "certify --config {scenario} --table {table}"
#define CODEGEN "codegen --table {table} --name T --out-dir {out}"
#define SIMULATE "simulate --config {scenario} --generated --out-dir {out} --no-plot"
#define STEP "step --config {scenario} --table {table} --phi 0 --error=-0.1,-0.2,0.2"

// The number of entries below: 90 of scenarios, tables and options, 21 of path references, 10
// of the plants' keys, 13 of limits and axes, 1 of the controller option.
constexpr std::size_t kCatalogueSize = 140;

const std::vector<Case>& Catalogue() {
  static const std::vector<Case> cases = {
      // --- scenario: wrong types -------------------------------------------------------------
      {"number given as a string", GRID, SetScenario("/sample_time_s", "0.1"),
       {"scenario.json: sample_time_s: expected a number, got \"0.1\""}},
      {"object given as an array", GRID, SetScenario("/vehicle", json::array({0.2})),
       {"scenario.json: vehicle: expected a JSON object"}},
      {"array given as a number", GRID, SetScenario("/weights/Q1", 2.0),
       {"weights.Q1: expected an array of 3 numbers, got 2.0"}},
      {"integer given as a boolean", GRID, SetScenario("/horizon", true), {"horizon: expected an integer, got true"}},
      {"enum given as a number", GRID, SetScenario("/reference/kind", 3), {"reference.kind: expected a string, got 3"}},
      {"array element null", GRID, SetScenario("/reference/center_m/1", nullptr),
       {"reference.center_m[1]: expected a number, got null"}},
      {"top level is an array", GRID, [](Inputs& in) { in.scenario_text = std::string("[1, 2]"); },
       {"scenario.json: top level: expected a JSON object"}},
      // --- scenario: missing and unknown keys -----------------------------------------------
      {"missing nested key", GRID, EraseScenario("/vehicle/wheelbase_m"), {"vehicle.wheelbase_m: missing required key"}},
      {"missing section", GRID, EraseScenario("/quantizer"), {"scenario.json: quantizer: missing required key"}},
      {"missing schema", GRID, EraseScenario("/schema"), {"scenario.json: schema: missing required key"}},
      {"unknown nested key, did-you-mean", GRID, SetScenario("/quantizer/rnage", 10.0),
       {"quantizer.rnage: unknown key (did you mean \"range\"?)"}},
      {"unknown lmi key, did-you-mean", GRID, SetScenario("/lmi/multiplyer", "scalar"),
       {"lmi.multiplyer: unknown key (did you mean \"multiplier\"?)"}},
      {"unknown key without a near match", GRID, SetScenario("/colour", "red"), {"scenario.json: colour: unknown key"}},
      {"control character in a key stays on one line", GRID, SetScenario("/bad\nkey", 1),
       {"bad\\u000akey: unknown key"}},
      // --- scenario: non-finite and absurd numbers -------------------------------------------
      {"NaN literal", GRID, ScenarioLiteral("/sample_time_s", "NaN"), {"scenario.json: not valid JSON", "parse error"}},
      {"1e400 overflows a double", GRID, ScenarioLiteral("/sample_time_s", "1e400"),
       {"scenario.json: not valid JSON", "number overflow"}},
      {"absurd sample time 1e300", GRID, SetScenario("/sample_time_s", 1e300),
       {"sample_time_s: 1e+300 violates the rule: must be > 0 and <= 10"}},
      {"absurd wheelbase 1e300", GRID, SetScenario("/vehicle/wheelbase_m", 1e300),
       {"vehicle.wheelbase_m: 1e+300 violates the rule: must be in [0.001, 100]"}},
      {"absurd weight 1e300", GRID, SetScenario("/weights/Q2/0", 1e300),
       {"weights.Q2[0]: 1e+300 violates the rule: weights must be in [1e-06, 1e+06]"}},
      {"denormal weight (Q2 inverse overflows)", GRID, SetScenario("/weights/Q2/1", 1e-310),
       {"weights.Q2[1]: ", "violates the rule: weights must be in [1e-06, 1e+06]"}},
      {"absurd reference speed", GRID, SetScenario("/reference/speed_mps", 1e6),
       {"reference.speed_mps: 1000000.0 violates the rule: must be > 0 and <= 100"}},
      {"absurd initial error", GRID, SetScenario("/simulation/initial_error/2", -1e300),
       {"simulation.initial_error[2]: -1e+300 violates the rule: |x| must be <= 1000"}},
      // --- scenario: the model's rules ---------------------------------------------------------
      {"gamma_bar = 1 (no dropouts)", GRID, SetScenario("/dropout/success_probability", 1.0),
       {"dropout.success_probability: 1.0 violates the rule: must be in the open interval (0, 1)"}},
      {"gamma_bar = 0", GRID, SetScenario("/dropout/success_probability", 0.0),
       {"dropout.success_probability: 0.0 violates the rule: must be in the open interval (0, 1)"}},
      {"T = 0", GRID, SetScenario("/sample_time_s", 0.0), {"sample_time_s: 0.0 violates the rule: must be > 0"}},
      {"T < 0", GRID, SetScenario("/sample_time_s", -0.1), {"sample_time_s: -0.1 violates the rule: must be > 0"}},
      {"negative wheelbase", GRID, SetScenario("/vehicle/wheelbase_m", -0.2),
       {"vehicle.wheelbase_m: -0.2 violates the rule: must be in [0.001, 100]"}},
      {"circle steering at pi/2 (radius 1e-9)", GRID, SetScenario("/reference/radius_m", 1e-9),
       {"reference.radius_m: too small for the wheelbase: steering atan(l/r) exceeds 1.5 rad"}},
      {"steering axis reaching +-pi/2", GRID,
       SetScenario("/grid/steer_rad", {{"min", -1.5707963267948966}, {"max", 1.5707963267948966}, {"points", 3}}),
       {"grid.steer_rad: |δ_d| must stay below 1.5 rad"}},
      {"v_d = 0", GRID, SetScenario("/reference/speed_mps", 0.0),
       {"reference.speed_mps: 0.0 violates the rule", "v_d = 0 makes the error model uncontrollable"}},
      {"speed axis starting at v_d = 0", GRID,
       SetScenario("/grid/speed_mps", {{"min", 0.0}, {"max", 0.2}, {"points", 3}}),
       {"grid.speed_mps.min: 0.0 violates the rule: must be > 0"}},
      {"Delta_u = M_u", GRID, SetScenario("/quantizer/range", 1.0),
       {"quantizer.range: 1.0 violates the rule: must be > quantizer.error_bound"}},
      {"Delta_u > M_u", GRID, SetScenario("/quantizer/error_bound", 20.0),
       {"quantizer.range: 10.0 violates the rule: must be > quantizer.error_bound"}},
      {"horizon 0", GRID, SetScenario("/horizon", 0), {"horizon: 0 is out of range [1, 4096]"}},
      {"prediction_step 0", SIMULATE, SetScenario("/prediction_step", 0), {"prediction_step: 0 is out of range [1, 100]"}},
      {"prediction_step without preview", SIMULATE, SetScenario("/prediction_step", 2),
       {"prediction_step: 2 needs \"preview\": true"}},
      {"simulate --prediction-step without preview", SIMULATE " --prediction-step 2", kUnchanged,
       {"--prediction-step: 2 needs preview on"}},
      {"horizon 1e9", GRID, SetScenario("/horizon", 1000000000), {"horizon: 1000000000 is out of range [1, 4096]"}},
      {"horizon 2^64 - 1", GRID, SetScenario("/horizon", UINT64_MAX),
       {"horizon: 18446744073709551615 is out of range [1, 4096]"}},
      {"simulate --plant unknown", SIMULATE " --plant bicycle", kUnchanged,
       {"--plant: \"bicycle\" is not one of \"linear\", \"kinematic\", \"dynamic\""}},
      {"simulate --controller unknown", SIMULATE " --controller mppi", kUnchanged,
       {"--controller: \"mppi\" is not one of mpc, pure-pursuit, stanley, lqr"}},
      {"simulate --scalar float beyond p = 5", SIMULATE " --scalar float --horizon 10 --preview on", kUnchanged,
       {"--scalar: float runs on horizons 1, 2 and 5 (the fixed-size controller); horizon is 10"}},
      // --- scenario: the physical plants' keys -------------------------------------------------
      {"simulation.plant unknown", SIMULATE, SetScenario("/simulation/plant", "bicycle"),
       {"simulation.plant: \"bicycle\" is not one of \"linear\", \"kinematic\", \"dynamic\""}},
      {"steering time constant above 5 s", SIMULATE, SetScenario("/simulation/steer_time_constant_s", 6.0),
       {"simulation.steer_time_constant_s: 6.0 violates the rule: must be in [0, 5]"}},
      {"negative steering time constant", SIMULATE, SetScenario("/simulation/steer_time_constant_s", -0.1),
       {"simulation.steer_time_constant_s: -0.1 violates the rule: must be in [0, 5]"}},
      // --- scenario: actuator limits, discretisation, axes from the reference ----------------------
      {"negative steering limit", SIMULATE, SetScenario("/limits", json{{"steer_rad", -0.1}}),
       {"limits.steer_rad: -0.1 violates the rule: must be in [0.001, 1.5]"}},
      {"steering limit beyond pi/2", SIMULATE, SetScenario("/limits", json{{"steer_rad", 2.0}}),
       {"limits.steer_rad: 2.0 violates the rule: must be in [0.001, 1.5]"}},
      {"zero steering rate limit", SIMULATE, SetScenario("/limits", json{{"steer_rate_radps", 0.0}}),
       {"limits.steer_rate_radps: 0.0 violates the rule: must be in [0.001, 100]"}},
      {"speed limits reversed", SIMULATE, SetScenario("/limits", json{{"speed_mps", {5.0, 1.0}}}),
       {"limits.speed_mps: must be [min, max] with min < max"}},
      {"speed limits of one number", SIMULATE, SetScenario("/limits", json{{"speed_mps", {5.0}}}),
       {"limits.speed_mps"}},
      {"steering limit as a string", SIMULATE, SetScenario("/limits", json{{"steer_rad", "0.5"}}),
       {"limits.steer_rad: expected a number"}},
      {"unknown limit key", SIMULATE, SetScenario("/limits", json{{"steer_deg", 30}}),
       {"limits.steer_deg"}},
      {"limits as a number", SIMULATE, SetScenario("/limits", 0.5), {"limits"}},
      {"unknown discretisation", SIMULATE, SetScenario("/discretization", "rk4"),
       {"discretization: \"rk4\" is not one of \"euler\", \"zoh\""}},
      {"axes from the reference with an explicit axis", GRID,
       [](Inputs& in) {
         in.scenario["grid"] = {{"axes", "from-reference"}, {"steer_points", 3},
                                {"steer_rad", {{"min", 0.1}, {"max", 0.3}, {"points", 3}}}};
       },
       {"grid.axes", "give speed_points and steer_points instead"}},
      {"axes from the reference with one steering point", GRID,
       SetScenario("/grid", json{{"axes", "from-reference"}, {"steer_points", 1}}),
       {"grid.steer_points: must be 0 (no axis) or at least 2"}},
      {"unknown axes mode", GRID, SetScenario("/grid", json{{"axes", "auto"}}),
       {"grid.axes: \"auto\" is not one of \"explicit\", \"from-reference\""}},
      {"simulate: table misses the reference's speed", "simulate --config {scenario} --table {table} --out-dir {out} --no-plot",
       SetScenario("/reference/speed_mps", 2.0),
       {"table.json: the table's domain", "misses the reference's", "--allow-outside-table"}},
      {"negative input delay", SIMULATE, SetScenario("/simulation/input_delay_s", -0.05),
       {"simulation.input_delay_s: -0.05 violates the rule: must be in [0, 2]"}},
      {"input delay above 2 s", SIMULATE, SetScenario("/simulation/input_delay_s", 1e300),
       {"simulation.input_delay_s: 1e+300 violates the rule: must be in [0, 2]"}},
      {"front axle beyond the wheelbase", SIMULATE, SetScenario("/vehicle/front_axle_m", 0.3),
       {"vehicle.front_axle_m: 0.3 violates the rule: must be > 0 and < vehicle.wheelbase_m"}},
      {"zero mass", SIMULATE, SetScenario("/vehicle/mass_kg", 0.0),
       {"vehicle.mass_kg: 0.0 violates the rule: must be in [1, 100000]"}},
      {"absurd yaw inertia", SIMULATE, SetScenario("/vehicle/yaw_inertia_kgm2", 1e300),
       {"vehicle.yaw_inertia_kgm2: 1e+300 violates the rule: must be in [0.001, 1e+07]"}},
      {"negative cornering stiffness", SIMULATE, SetScenario("/vehicle/cornering_stiffness_front_npr", -8e4),
       {"vehicle.cornering_stiffness_front_npr: -80000.0 violates the rule: must be in [1, 1e+07]"}},
      {"cornering stiffness given as a string", SIMULATE, SetScenario("/vehicle/cornering_stiffness_rear_npr", "8e4"),
       {"vehicle.cornering_stiffness_rear_npr: expected a number, got \"8e4\""}},
      {"grid of 0 points", GRID, SetScenario("/grid/phi_points", 0), {"grid.phi_points: 0 is out of range [2, 100000]"}},
      {"grid of 1 point", GRID, SetScenario("/grid/phi_points", 1), {"grid.phi_points: 1 is out of range [2, 100000]"}},
      {"speed axis of 1 point", GRID, SetScenario("/grid/speed_mps", {{"min", 0.1}, {"max", 0.2}, {"points", 1}}),
       {"grid.speed_mps.points: 1 is out of range [2, 100000]"}},
      // --- path references: the CSV file and the reference keys -------------------------------
      {"path: file missing", GRID, PathReference("", {{"file", "absent.csv"}, {"speed_mps", 1.0}}),
       {"scenario.json: reference.file: ", "absent.csv: cannot open path file (No such file or directory)"}},
      {"path: unknown column", GRID, PathReference("x_m,z_m\n0,0\n", {{"speed_mps", 1.0}}),
       {"scenario.json: reference.file: ", "path.csv:1: unknown column \"z_m\""}},
      {"path: missing column", GRID, PathReference("x_m\n0\n", {{"speed_mps", 1.0}}),
       {"path.csv:1: missing column y_m"}},
      {"path: wrong number of fields", GRID, PathReference("x_m,y_m\n0,0\n1,0,2\n", {{"speed_mps", 1.0}}),
       {"path.csv:3: expected 2 fields (x_m,y_m), got 3"}},
      {"path: not a number", GRID, PathReference("x_m,y_m\n0,0\n1,one\n", {{"speed_mps", 1.0}}),
       {"path.csv:3: y_m: \"one\" is not a finite number"}},
      {"path: NaN coordinate", GRID, PathReference("x_m,y_m\n0,0\nNaN,1\n", {{"speed_mps", 1.0}}),
       {"path.csv:3: x_m: \"NaN\" is not a finite number"}},
      {"path: infinite speed", GRID, PathReference("x_m,y_m,speed_mps\n0,0,1\n1,0,inf\n", json::object()),
       {"path.csv:3: speed_mps: \"inf\" is not a finite number"}},
      {"path: fewer than 4 points", GRID, PathReference("x_m,y_m\n0,0\n1,0\n2,0\n", {{"speed_mps", 1.0}}),
       {"path.csv:4: only 3 distinct waypoints, a path needs at least 4"}},
      {"path: duplicate consecutive point", GRID,
       PathReference("x_m,y_m\n0,0\n1,0\n2,0\n3,0\n4,1\n4,1\n5,2\n", {{"speed_mps", 1.0}}),
       {"path.csv:7: duplicate consecutive point (same as line 6)"}},
      {"path: zero-length segment", GRID,
       PathReference("x_m,y_m\n0,0\n1,0\n1.0000000001,0\n2,0\n3,0\n", {{"speed_mps", 1.0}}),
       {"path.csv:4: zero-length segment from line 3"}},
      {"path: speed 0", GRID, PathReference("x_m,y_m,speed_mps\n0,0,1\n1,0,0\n2,0,1\n3,0,1\n", json::object()),
       {"path.csv:3: speed_mps 0 must be > 0 and <= 100"}},
      {"path: absurd speed", GRID, PathReference("x_m,y_m,speed_mps\n0,0,1\n1,0,1\n2,0,1e6\n3,0,1\n", json::object()),
       {"path.csv:4: speed_mps 1e+06 must be > 0 and <= 100"}},
      {"path: no speed anywhere", GRID, PathReference(kGoodPath, json::object()),
       {"path.csv:1: no speed_mps column and no speed_mps given"}},
      {"path: speed column and speed_mps", GRID,
       PathReference("x_m,y_m,speed_mps\n0,0,1\n1,0,1\n2,0,1\n3,0,1\n", {{"speed_mps", 2.0}}),
       {"path.csv:1: has a speed_mps column and speed_mps is also given"}},
      {"path: curvature beyond the steering limit", GRID,
       PathReference("x_m,y_m\n0,0\n0.01,0\n0.01,0.01\n0,0.01\n", {{"closed", true}, {"speed_mps", 1.0}}),
       {"scenario.json: reference.file: ", "path.csv:", "needs steering atan(l κ) = ", "> 1.5 rad for wheelbase 0.2 m"}},
      {"path: closed is not a boolean", GRID, PathReference(kGoodPath, {{"closed", "yes"}, {"speed_mps", 1.0}}),
       {"scenario.json: reference.closed: expected true or false, got \"yes\""}},
      {"path: file is not a string", GRID, PathReference(kGoodPath, {{"file", 3}, {"speed_mps", 1.0}}),
       {"scenario.json: reference.file: expected a string, got 3"}},
      {"path: unknown key", GRID, PathReference(kGoodPath, {{"speed_mps", 1.0}, {"max_lat_accel_mps2", 2.0}}),
       {"scenario.json: reference.max_lat_accel_mps2: unknown key"}},
      {"path: lateral acceleration 0", GRID, PathReference(kGoodPath, {{"speed_mps", 1.0}, {"max_lateral_accel_mps2", 0.0}}),
       {"reference.max_lateral_accel_mps2: 0.0 violates the rule: must be > 0 and <= 100"}},
      {"double lane change: no vehicle width", GRID,
       SetScenario("/reference", {{"kind", "double-lane-change"}, {"speed_mps", 10.0}}),
       {"scenario.json: reference.vehicle_width_m: missing required key"}},
      {"double lane change: absurd vehicle width", GRID,
       SetScenario("/reference", {{"kind", "double-lane-change"}, {"speed_mps", 10.0}, {"vehicle_width_m", 1e300}}),
       {"reference.vehicle_width_m: 1e+300 violates the rule: must be > 0 and <= 10"}},
      // --- scenario files: missing, unreadable, malformed -------------------------------------
      {"missing scenario file", "grid --config {in}/absent.json --out {out}/table.json", kUnchanged,
       {"absent.json: cannot open scenario file (No such file or directory)"}},
      {"scenario path is a directory", "grid --config {in} --out {out}/table.json", kUnchanged,
       {": is a directory, not a scenario file"}},
      {"malformed JSON: missing comma", GRID,
       [](Inputs& in) { in.scenario_text = ReplaceAll(in.scenario.dump(1), "\"horizon\": 2,", "\"horizon\": 2"); },
       {"scenario.json: not valid JSON", "parse error"}},
      {"truncated JSON", GRID,
       [](Inputs& in) {
         const std::string text = in.scenario.dump(1);
         in.scenario_text = text.substr(0, text.size() / 2);
       },
       {"scenario.json: not valid JSON", "parse error"}},
      {"empty scenario file", GRID, [](Inputs& in) { in.scenario_text = std::string(1, ' '); },
       {"scenario.json: not valid JSON"}},
      // --- options ---------------------------------------------------------------------------
      {"--phi-points 0", GRID " --phi-points 0", kUnchanged, {"phi-points: 0 is out of range [2, 100000]"}},
      {"--phi-points 1", GRID " --phi-points 1", kUnchanged, {"phi-points: 1 is out of range [2, 100000]"}},
      {"--shard 3/2", GRID " --shard 3/2", kUnchanged, {"--shard: \"3/2\" is not i/n with 0 <= i < n"}},
      {"--shard 0/0", GRID " --shard 0/0", kUnchanged, {"--shard: \"0/0\" is not i/n with 0 <= i < n"}},
      {"--shard -1/2", GRID " --shard=-1/2", kUnchanged, {"--shard: \"-1/2\" is not i/n with 0 <= i < n"}},
      {"--shard 1/2/3", GRID " --shard 1/2/3", kUnchanged, {"--shard: \"1/2/3\" is not i/n"}},
      {"--threads 0", "grid --config {scenario} --out {out}/table.json --threads 0", kUnchanged,
       {"threads: 0 is out of range [1, 256]"}},
      {"--subdivisions 0", GRID " --subdivisions 0", kUnchanged, {"--subdivisions: must be in [1, 1000]"}},
      {"--interp quadratic", GRID " --interp quadratic", kUnchanged, {"interp: \"quadratic\" is not one of"}},
      {"--out in a missing directory", "grid --config {scenario} --out {in}/absent/table.json", kUnchanged,
       {"--out: ", "absent/table.json: directory", "does not exist"}},
      {"--out is a directory", "grid --config {scenario} --out {out}", kUnchanged, {"--out: ", "is a directory"}},
      {"unknown option", GRID " --phi-pionts 8", kUnchanged, {"--phi-pionts"}},
      {"required option missing", "grid --out {out}/table.json", kUnchanged, {"--config is required"}},
      {"lmi --steer at pi/2", "lmi --config {scenario} --steer 1.5707963267948966", kUnchanged,
       {"--steer: |δ_d| must be below 1.5 rad"}},
      {"lmi --speed 0", "lmi --config {scenario} --speed 0", kUnchanged, {"--speed: must be > 0"}},
      {"step --error with two numbers", "step --config {scenario} --generated --phi 0 --error=1,2", kUnchanged,
       {"--error: expected 3 comma-separated numbers"}},
      {"step --error inf", "step --config {scenario} --generated --phi 0 --error=1,inf,3", kUnchanged,
       {"--error: \"inf\" is not a finite number"}},
      {"step --solver unknown", "step --config {scenario} --generated --phi 0 --error=0,0,0 --solver fast", kUnchanged,
       {"--solver: \"fast\" is not one of"}},
      {"step --generated for another T", "step --config {scenario} --generated --phi 0 --error=0,0,0",
       SetScenario("/sample_time_s", 0.05), {"--generated: no generated table in this build was solved for this scenario"}},
      {"simulate --duration 0", "simulate --config {scenario} --generated --duration 0 --out-dir {out} --no-plot",
       kUnchanged, {"--duration: must be in (0, 1e6] s"}},
      {"codegen --name not an identifier", "codegen --table {table} --name 1bad --out-dir {out}", kUnchanged,
       {"--name: \"1bad\" is not a C++ identifier"}},
      {"codegen --out-dir missing", "codegen --table {table} --name T --out-dir {in}/absent", kUnchanged,
       {"--out-dir: ", "absent is not a directory"}},
      {"codegen --interp cubic on a linear table", CODEGEN " --interp cubic", kUnchanged,
       {"codegen: the table is not certified for cubic interpolation"}},
      {"codegen --horizon beyond the fixed-size controller's", CODEGEN " --config {scenario} --horizon 21", kUnchanged,
       {"--horizon: must be in [1, 20]"}},
      {"codegen --preview neither on nor off", CODEGEN " --config {scenario} --preview maybe", kUnchanged,
       {"--preview: \"maybe\" is not on or off"}},
      {"codegen --horizon without --config", CODEGEN " --horizon 5", kUnchanged,
       {"--horizon, --preview, --quantizer-uncertainty, --prediction-step: need --config"}},
      {"codegen --prediction-step beyond 1", CODEGEN " --config {scenario} --preview on --prediction-step 2", kUnchanged,
       {"prediction_step: 2: the generated loop passes the reference at every sample"}},
      // --- damaged tables (certify, codegen, step) -------------------------------------------
      {"table: truncated JSON", CODEGEN,
       [](Inputs& in) {
         const std::string text = in.table.dump(1);
         in.table_text = text.substr(0, text.size() * 2 / 3);
       },
       {"table.json: not valid JSON", "parse error"}},
      {"table: 1e400 in a point", CERTIFY,
       [](Inputs& in) {
         in.table["points"][4]["nu"] = kMarker;
         in.table_text = ReplaceAll(in.table.dump(1), kMarkerText, "1e400");
       },
       {"table.json: not valid JSON", "number overflow"}},
      {"table: a point removed", CODEGEN, [](Inputs& in) { in.table["points"].erase(3); },
       {"table.json: points: has 47 points, the grid needs 48 (truncated table?)"}},
      {"table: points reordered", STEP, [](Inputs& in) { std::swap(in.table["points"][2], in.table["points"][3]); },
       {"table.json: points[3].index: points must be in increasing index order"}},
      {"table: W-bar not positive definite", CODEGEN, SetTable("/points/5/Wbar/1/1", -1.0),
       {"table.json: points[5].Wbar: not positive definite"}},
      {"table: non-finite matrix entry", CODEGEN, SetTable("/points/2/Wbar/0/1", "NaN"),
       {"table.json: points[2].Wbar: entry (0,1) is not a finite number"}},
      {"table: feasible point with max_eig > 0", CODEGEN, SetTable("/points/1/max_eig", 0.5),
       {"table.json: points[1].max_eig: a feasible point must have max_eig <= -margin"}},
      {"table: alpha_u out of (0, 1)", CODEGEN, SetTable("/points/0/alpha_u", 1.5),
       {"table.json: points[0].alpha_u: 1.5 violates the rule: must be in (0, 1)"}},
      {"table: parameters edited (hash)", STEP, SetTable("/scenario/parameters/success_probability", 0.8),
       {"table.json: scenario.hash: does not match scenario.parameters"}},
      {"table: solved for another T", CERTIFY, SetScenario("/sample_time_s", 0.05),
       {"table.json: scenario.hash: table was solved for other LMI parameters"}},
      {"table: solved for another gamma_bar", STEP, SetScenario("/dropout/success_probability", 0.8),
       {"table.json: scenario.hash: table was solved for other LMI parameters"}},
      {"table: schema version", CODEGEN, SetTable("/schema", "almmpc.table/3"),
       {"table.json: schema: \"almmpc.table/3\" is not \"almmpc.table/2\" (or \"almmpc.table/1\")"}},
      {"table: reduced with several headings", CODEGEN, SetTable("/grid/heading", "reduced"),
       {"table.json: grid.phi_points: "}},
      {"table: chunk size", CERTIFY, SetTable("/grid/chunk_size", 4), {"table.json: grid.chunk_size: must be 8"}},
      {"table: certificate cells missing", STEP, [](Inputs& in) { in.table["certification"]["cell_max_eig"].erase(47); },
       {"table.json: certification.cell_max_eig: has 47 entries, the grid has 48 cells"}},
      {"table: certificate forged", CODEGEN, SetTable("/certification/worst_max_eig", 0.1),
       {"table.json: certification.certified: true contradicts worst_max_eig"}},
      {"table: points not an array", CERTIFY, SetTable("/points", json::object()),
       {"table.json: points: expected an array"}},
      {"missing table file", "codegen --table {in}/absent.json --name T --out-dir {out}", kUnchanged,
       {"absent.json: cannot open table file (No such file or directory)"}},
      {"table path is a directory", "step --config {scenario} --table {in} --phi 0 --error=0,0,0", kUnchanged,
       {": is a directory, not a table file"}},
  };
  return cases;
}

struct Snapshot {
  std::map<std::string, std::pair<std::string, long long>> files;  // name → (bytes, mtime ns)
  bool operator==(const Snapshot&) const = default;
};

Snapshot Take(const fs::path& dir) {
  Snapshot s;
  for (const auto& entry : fs::directory_iterator(dir)) {
    struct stat st {};
    ::stat(entry.path().c_str(), &st);
    const long long mtime = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
    s.files[entry.path().filename().string()] = {entry.is_directory() ? "<dir>" : ReadFile(entry.path()), mtime};
  }
  return s;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

}  // namespace

TEST_CASE("the validation catalogue: every malformed input is refused clearly and writes nothing",
          "[validation][catalogue]") {
  const fs::path root = fs::temp_directory_path() / ("almmpc-catalogue-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  Inputs base;
  base.scenario = json::parse(ReadFile(test::Example1()));
  {
    const std::string make = std::string(ALMMPC_CLI) + " grid --config " + test::Example1() +
                             " --heading gridded --phi-points 48 --threads 2 --out " + (root / "base.json").string() +
                             " >/dev/null 2>&1";
    REQUIRE(std::system(make.c_str()) == 0);
    base.table = json::parse(ReadFile(root / "base.json"));
    REQUIRE(base.table["certification"]["certified"] == true);
  }
  const std::vector<Case>& cases = Catalogue();
  {
    // Each entry is distinct and says what its message must contain.
    std::set<std::string> names;
    for (const Case& c : cases) {
      INFO("case " << c.name);
      CHECK(names.insert(c.name).second);
      REQUIRE_FALSE(c.expected.empty());
      for (const std::string& fragment : c.expected) CHECK_FALSE(fragment.empty());
    }
  }
  std::vector<std::string> refused;  // names of the entries refused exactly as specified
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    INFO("case " << k << ": " << c.name << " (" << c.args << ")");
    const fs::path dir = root / std::to_string(k), in_dir = dir / "in", out_dir = dir / "out";
    fs::create_directories(in_dir);
    fs::create_directories(out_dir);
    Inputs inputs = base;
    c.mutate(inputs);
    WriteFile(in_dir / "scenario.json", inputs.scenario_text.empty() ? inputs.scenario.dump(1) : inputs.scenario_text);
    WriteFile(in_dir / "table.json", inputs.table_text.empty() ? inputs.table.dump(1) : inputs.table_text);
    for (const auto& [name, bytes] : inputs.files) WriteFile(in_dir / name, bytes);
    // Pre-existing outputs that a refused run must leave untouched.
    WriteFile(out_dir / "table.json", "previous table\n");
    WriteFile(out_dir / "T.hpp", "// previous header\n");
    const Snapshot in_before = Take(in_dir), out_before = Take(out_dir);

    std::string args = c.args;
    args = ReplaceAll(args, "{scenario}", (in_dir / "scenario.json").string());
    args = ReplaceAll(args, "{table}", (in_dir / "table.json").string());
    args = ReplaceAll(args, "{in}", in_dir.string());
    args = ReplaceAll(args, "{out}", out_dir.string());
    const fs::path stdout_path = dir / "stdout", stderr_path = dir / "stderr";
    const std::string command = std::string(ALMMPC_CLI) + " " + args + " >" + stdout_path.string() + " 2>" +
                                stderr_path.string() + " </dev/null";
    const int status = std::system(command.c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    const std::string err = ReadFile(stderr_path);
    INFO("exit " << code << ", stderr: " << err);
    const std::vector<std::string> lines = Lines(err);
    const bool one_line = lines.size() == 1 && err.back() == '\n';
    const bool prefixed = err.rfind("almmpc: error: ", 0) == 0;
    CHECK(code == 2);
    CHECK(one_line);
    CHECK(prefixed);
    bool fragments_found = true;
    for (const std::string& fragment : c.expected) {
      INFO("expected fragment: " << fragment);
      const bool found = err.find(fragment) != std::string::npos;
      CHECK(found);
      fragments_found = fragments_found && found;
    }
    const bool silent = ReadFile(stdout_path).empty();
    const bool untouched = Take(out_dir) == out_before && Take(in_dir) == in_before;
    CHECK(silent);
    CHECK(untouched);
    if (code == 2 && one_line && prefixed && fragments_found && silent && untouched) refused.push_back(c.name);
  }
  std::cout << "validation catalogue: " << refused.size() << " of " << cases.size()
            << " malformed inputs refused with exit 2, one line naming the rule, nothing written\n";
  // Every entry, by name, was refused as its entry says; and the catalogue is the one
  // documented in docs/reliability.md (an entry removed or added must be accounted for there).
  std::vector<std::string> all;
  for (const Case& c : cases) all.push_back(c.name);
  CHECK(refused == all);
  CHECK(cases.size() == kCatalogueSize);
  fs::remove_all(root);
}

}  // namespace almmpc
