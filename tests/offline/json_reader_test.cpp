// JsonReader, the validated reading of every input file: each accessor's refusals (missing key,
// wrong type, out of range, unknown key) and the one-line message "<file>: <key.path>: <rule>".
#include "offline/scenario/json_reader.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include <catch2/catch.hpp>

#include "offline/scenario/input_error.h"

namespace almmpc {
namespace {

using nlohmann::json;

const json kDocument = json::parse(R"({
  "name": "circle",
  "kind": "linear",
  "speed": 0.4,
  "count": 7,
  "big": 18446744073709551615,
  "flag": true,
  "weights": [1.0, 2.0, 3.0],
  "vehicle": {"wheelbase_m": 0.2, "mass_kg": "heavy"}
})");

bool Positive(double x) { return x > 0; }

// The message of the InputError that `f` throws; fails the test when it throws nothing.
template <typename F>
std::string Refusal(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("no InputError was thrown");
  return {};
}

}  // namespace

TEST_CASE("json reader: accepted values are returned as written", "[json_reader]") {
  JsonReader r(kDocument, "s.json", "");
  CHECK(r.Has("speed"));
  CHECK_FALSE(r.Has("absent"));
  CHECK(r.String("name") == "circle");
  CHECK(r.Enum("kind", {"linear", "kinematic"}) == "linear");
  CHECK(r.Number("speed", Positive, "must be > 0") == 0.4);
  CHECK(r.Integer("count", 1, 10) == 7);
  CHECK(r.Boolean("flag"));
  CHECK(r.Numbers("weights", 3, Positive, "must be > 0") == std::vector<double>{1.0, 2.0, 3.0});
  JsonReader v = r.Object("vehicle");
  CHECK(v.KeyPath("wheelbase_m") == "vehicle.wheelbase_m");
  CHECK(v.Number("wheelbase_m", Positive, "must be > 0") == 0.2);
  // Defaults apply only to absent keys.
  CHECK(r.String("absent_s", "d") == "d");
  CHECK(r.Enum("absent_e", {"a", "b"}, "b") == "b");
  CHECK(r.Number("absent_n", Positive, "must be > 0", 2.5) == 2.5);
  CHECK(r.Integer("absent_i", 0, 5, 3) == 3);
  CHECK_FALSE(r.OptionalNumber("absent_o", Positive, "must be > 0").has_value());
  CHECK(r.OptionalNumber("speed", Positive, "must be > 0") == 0.4);
  CHECK(r.Raw("big").is_number_unsigned());
  // Every key has been read: nothing is unknown.
  CHECK_NOTHROW(r.RejectUnknownKeys());
}

TEST_CASE("json reader: a missing key names the file and the key path", "[json_reader]") {
  JsonReader r(kDocument, "s.json", "");
  CHECK(Refusal([&] { r.String("colour"); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Number("colour", Positive, "must be > 0"); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Integer("colour", 0, 1); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Boolean("colour"); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Numbers("colour", 3, Positive, "must be > 0"); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Object("colour"); }) == "s.json: colour: missing required key");
  CHECK(Refusal([&] { r.Raw("colour"); }) == "s.json: colour: missing required key");
  JsonReader v = r.Object("vehicle");
  CHECK(Refusal([&] { v.Number("track_m", Positive, "must be > 0"); }) ==
        "s.json: vehicle.track_m: missing required key");
}

TEST_CASE("json reader: a value of the wrong type is refused with what was found", "[json_reader]") {
  JsonReader r(kDocument, "s.json", "");
  CHECK(Refusal([&] { r.String("speed"); }) == "s.json: speed: expected a string, got 0.4");
  CHECK(Refusal([&] { r.Enum("count", {"a"}); }) == "s.json: count: expected a string, got 7");
  CHECK(Refusal([&] { r.Number("name", Positive, "must be > 0"); }) ==
        "s.json: name: expected a number, got \"circle\"");
  CHECK(Refusal([&] { r.Integer("speed", 0, 10); }) == "s.json: speed: expected an integer, got 0.4");
  CHECK(Refusal([&] { r.Integer("flag", 0, 10); }) == "s.json: flag: expected an integer, got true");
  CHECK(Refusal([&] { r.Boolean("count"); }) == "s.json: count: expected true or false, got 7");
  CHECK(Refusal([&] { r.Numbers("speed", 3, Positive, "must be > 0"); }) ==
        "s.json: speed: expected an array of 3 numbers, got 0.4");
  CHECK(Refusal([&] { r.Numbers("weights", 2, Positive, "must be > 0"); }) ==
        "s.json: weights: expected an array of 2 numbers, got [1.0,2.0,3.0]");
  CHECK(Refusal([&] { r.Object("speed"); }) == "s.json: speed: expected a JSON object, got 0.4");
  JsonReader v = r.Object("vehicle");
  CHECK(Refusal([&] { v.Number("mass_kg", Positive, "must be > 0"); }) ==
        "s.json: vehicle.mass_kg: expected a number, got \"heavy\"");
  // An array element names its index; a long value is shortened.
  const json doc = {{"w", {1.0, "x"}}, {"long", std::string(60, 'a')}};
  JsonReader d(doc, "d.json", "weights");
  CHECK(Refusal([&] { d.Numbers("w", 2, Positive, "must be > 0"); }) ==
        "d.json: weights.w[1]: expected a number, got \"x\"");
  CHECK(Refusal([&] { d.Number("long", Positive, "must be > 0"); }) ==
        "d.json: weights.long: expected a number, got \"" + std::string(36, 'a') + "...");
  // The top level itself must be an object.
  CHECK(Refusal([] {
          JsonReader(json::array({1, 2}), "t.json", "");
        }) == "t.json: top level: expected a JSON object, got [1,2]");
}

TEST_CASE("json reader: values outside their rule or range are refused with the rule", "[json_reader]") {
  const json doc = {{"n", -1.5}, {"i", 11}, {"neg", -3}, {"big", UINT64_MAX}, {"e", "cubic"}, {"w", {1.0, -2.0}}};
  JsonReader r(doc, "s.json", "grid");
  CHECK(Refusal([&] { r.Number("n", Positive, "must be > 0"); }) ==
        "s.json: grid.n: -1.5 violates the rule: must be > 0");
  CHECK(Refusal([&] { r.Number("n", Positive, "must be > 0", 1.0); }) ==
        "s.json: grid.n: -1.5 violates the rule: must be > 0");
  CHECK(Refusal([&] { r.OptionalNumber("n", Positive, "must be > 0"); }) ==
        "s.json: grid.n: -1.5 violates the rule: must be > 0");
  CHECK(Refusal([&] { r.Integer("i", 0, 10); }) == "s.json: grid.i: 11 is out of range [0, 10]");
  CHECK(Refusal([&] { r.Integer("neg", 0, 10, 5); }) == "s.json: grid.neg: -3 is out of range [0, 10]");
  // An unsigned value beyond int64 is not wrapped into range.
  CHECK(Refusal([&] { r.Integer("big", 1, 4096); }) ==
        "s.json: grid.big: 18446744073709551615 is out of range [1, 4096]");
  CHECK(Refusal([&] {
          r.Enum("e", {"linear", "none"});
        }) == "s.json: grid.e: \"cubic\" is not one of \"linear\", \"none\"");
  CHECK(Refusal([&] { r.Numbers("w", 2, Positive, "must be > 0"); }) ==
        "s.json: grid.w[1]: -2.0 violates the rule: must be > 0");
}

TEST_CASE("json reader: a key never read is unknown, with a did-you-mean for a near match", "[json_reader]") {
  {
    const json doc = {{"range", 10.0}, {"rnage", 1.0}};
    JsonReader r(doc, "s.json", "quantizer");
    r.Number("range", Positive, "must be > 0");
    CHECK(Refusal([&] { r.RejectUnknownKeys(); }) == "s.json: quantizer.rnage: unknown key (did you mean \"range\"?)");
  }
  {
    const json doc = {{"range", 10.0}, {"colour", "red"}};
    JsonReader r(doc, "s.json", "");
    r.Number("range", Positive, "must be > 0");
    CHECK(Refusal([&] { r.RejectUnknownKeys(); }) ==
          "s.json: colour: unknown key (the closest known key is \"range\")");
  }
  {
    // A defaulted or optional key that was asked for counts as known, and suggests itself.
    const json doc = {{"plantt", "x"}};
    JsonReader r(doc, "s.json", "simulation");
    r.String("plant", "linear");
    CHECK(Refusal([&] { r.RejectUnknownKeys(); }) ==
          "s.json: simulation.plantt: unknown key (did you mean \"plant\"?)");
  }
  {
    // A control character in a key stays on one line.
    const json doc = {{"bad\nkey", 1}};
    JsonReader r(doc, "s.json", "");
    CHECK(Refusal([&] { r.RejectUnknownKeys(); }) == "s.json: bad\\u000akey: unknown key");
  }
}

TEST_CASE("json reader: Expect's keys name unknown keys beside a missing one, and the closest", "[json_reader]") {
  {
    // The missing key and an unknown key unlike it: both named; the expected "range" is not.
    const json doc = {{"range", 10.0}, {"delta", 1.0}};
    JsonReader r(doc, "s.json", "quantizer");
    r.Expect({"error_bound", "range"});
    CHECK(Refusal([&] { r.Number("error_bound", Positive, "must be > 0"); }) ==
          "s.json: quantizer.error_bound: missing required key (the file has the unknown key \"delta\")");
  }
  {
    // Without Expect the unread keys are not known to be unknown: only a near one is named.
    const json doc = {{"range", 10.0}, {"delta", 1.0}};
    JsonReader r(doc, "s.json", "quantizer");
    CHECK(Refusal([&] { r.Number("error_bound", Positive, "must be > 0"); }) ==
          "s.json: quantizer.error_bound: missing required key");
  }
  {
    // An expected key never asked about is a did-you-mean.
    const json doc = {{"speed_point", 3}};
    JsonReader r(doc, "s.json", "grid");
    r.Expect({"speed_points", "steer_points"});
    CHECK(Refusal([&] { r.RejectUnknownKeys(); }) ==
          "s.json: grid.speed_point: unknown key (did you mean \"speed_points\"?)");
  }
  {
    // A key read but missing from Expect's list is still known: no refusal, no other exception
    // (a parser's input ends in a scenario or an InputError, never anything else).
    const json doc = {{"a", 1.0}};
    JsonReader r(doc, "s.json", "");
    r.Expect({"b"});
    r.Number("a", Positive, "must be > 0");
    CHECK_NOTHROW(r.RejectUnknownKeys());
  }
}

TEST_CASE("json reader: files and JSON text", "[json_reader]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("almmpc-json-reader-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string file = (dir / "s.json").string();
  std::ofstream(file) << "{\"a\": 1}";
  CHECK(ReadInputFile(file, "scenario") == "{\"a\": 1}");
  CHECK(Refusal([&] { ReadInputFile((dir / "absent.json").string(), "scenario"); }) ==
        (dir / "absent.json").string() + ": cannot open scenario file (No such file or directory)");
  CHECK(Refusal([&] { ReadInputFile(dir.string(), "table"); }) == dir.string() + ": is a directory, not a table file");
  CHECK(ParseJsonText("{\"a\": 1}", "s.json")["a"] == 1);
  CHECK_THAT(Refusal([] { ParseJsonText("{\"a\": 1", "s.json"); }),
             Catch::StartsWith("s.json: not valid JSON (") && Catch::Contains("parse error"));
  CHECK_THAT(Refusal([] { ParseJsonText("[1e400]", "s.json"); }),
             Catch::StartsWith("s.json: not valid JSON (") && Catch::Contains("number overflow"));
  fs::remove_all(dir);
  CHECK(EditDistance("range", "rnage") == 2);
  CHECK(EditDistance("", "abc") == 3);
  CHECK(EditDistance("kitten", "sitting") == 3);
}

}  // namespace almmpc
