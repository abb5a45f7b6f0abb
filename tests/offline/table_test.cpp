// Tables: deterministic bytes, exact round trip, shards merging to the unsharded bytes,
// certification between grid points, and refusal of damaged tables.
#include "offline/tables/table.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "offline/scenario/input_error.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "test_paths.h"

namespace almmpc {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("almmpc-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

int Run(const std::string& args) {
  const std::string command = std::string(ALMMPC_CLI) + " " + args + " >/dev/null 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Gridded in heading on request: these tests are about the φ grid (sharding, sampling).
Table SmallTable(int phi_points) {
  const Scenario s = LoadScenario(test::Example1());
  GridOptions o;
  o.heading = HeadingChoice::kGridded;
  o.phi_points = phi_points;
  return SolveGrid(s, o);
}

}  // namespace

TEST_CASE("a table serialises deterministically and round-trips exactly", "[table]") {
  Table t = SmallTable(16);
  REQUIRE(t.points.size() == 16);
  const std::string bytes = SerializeTable(t);
  CHECK(SerializeTable(SmallTable(16)) == bytes);  // same input, same bytes
  const Table back = ParseTable(nlohmann::json::parse(bytes), "memory");
  CHECK(SerializeTable(back) == bytes);
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    CHECK((back.points[i].variables.Wbar - t.points[i].variables.Wbar).norm() == 0.0);
    CHECK(back.points[i].variables.nu == t.points[i].variables.nu);
    CHECK(back.points[i].max_eig == t.points[i].max_eig);
  }
}

TEST_CASE("shards merge into exactly the bytes of the unsharded run", "[table][cli]") {
  const std::string dir = TempDir("merge");
  const std::string cfg = test::Example1();
  REQUIRE(Run("grid --config " + cfg + " --heading gridded --phi-points 40 --threads 2 --out " + dir + "/full.json") ==
          0);
  REQUIRE(Run("grid --config " + cfg + " --heading gridded --phi-points 40 --threads 1 --out " + dir + "/full1.json") ==
          0);
  CHECK(ReadFile(dir + "/full.json") == ReadFile(dir + "/full1.json"));  // independent of the worker count
  for (int i = 0; i < 3; ++i) {
    REQUIRE(Run("grid --config " + cfg + " --heading gridded --phi-points 40 --shard " + std::to_string(i) +
                "/3 --out " + dir + "/s" + std::to_string(i) + ".json") == 0);
  }
  REQUIRE(Run("merge " + dir + "/s2.json " + dir + "/s0.json " + dir + "/s1.json --out " + dir + "/merged.json") == 0);
  CHECK(ReadFile(dir + "/merged.json") == ReadFile(dir + "/full.json"));
  // A missing shard is refused and writes nothing.
  CHECK(Run("merge " + dir + "/s0.json " + dir + "/s1.json --out " + dir + "/partial.json") == 2);
  CHECK_FALSE(std::filesystem::exists(dir + "/partial.json"));
  // A duplicated shard is refused.
  CHECK(Run("merge " + dir + "/s0.json " + dir + "/s0.json " + dir + "/s1.json " + dir + "/s2.json --out " + dir +
            "/dup.json") == 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("certification fails on a coarse table and passes on a fine one", "[table][certify]") {
  CertifyOptions options;
  options.subdivisions = 4;
  const TableCertification coarse = CertifyTable(SmallTable(8), options);
  const TableCertification fine = CertifyTable(SmallTable(48), options);
  std::cout << "certify Example 1, linear, K=4: 8 points worst max_eig " << coarse.worst_max_eig << " (at phi "
            << coarse.worst_at.heading_rad << "), 48 points worst max_eig " << fine.worst_max_eig << "\n";
  CHECK_FALSE(coarse.certified);
  CHECK(coarse.worst_max_eig > 0);
  CHECK(fine.certified);
  CHECK(fine.worst_max_eig <= -1e-9);
  CHECK(fine.checked_points == 48 * 5);
  // Every grid point is a sub-point: the cell worst is at least as bad as its corners.
  const Table t = SmallTable(48);
  for (int c = 0; c < 48; ++c)
    CHECK(fine.cell_max_eig[static_cast<std::size_t>(c)] >= t.points[static_cast<std::size_t>(c)].max_eig - 1e-15);
}

TEST_CASE("interpolation reproduces the grid points exactly", "[table][certify]") {
  const Table t = SmallTable(16);
  const auto values = t.InterpolationValues();
  const auto flags = t.FeasibleFlags();
  for (Interpolation scheme : {Interpolation::kLinear, Interpolation::kCubic}) {
    for (const TablePoint& p : t.points) {
      const LmiVariables v = InterpolateVariables(t, values, flags, p.op, scheme);
      CHECK((v.Wbar - p.variables.Wbar).cwiseAbs().maxCoeff() <= 1e-15);
      CHECK((v.Sbar - p.variables.Sbar).cwiseAbs().maxCoeff() <= 1e-14);
    }
  }
}

TEST_CASE("damaged tables are refused with the offending point named", "[table][validation]") {
  const nlohmann::json good = TableToJson(SmallTable(8));
  auto expect_error = [&](nlohmann::json doc, const std::string& fragment) {
    try {
      ParseTable(doc, "t.json");
      FAIL("accepted a damaged table; expected an error containing: " << fragment);
    } catch (const InputError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(fragment) != std::string::npos);
    }
  };
  {
    auto doc = good;
    doc["points"].erase(doc["points"].begin() + 3);
    expect_error(doc, "truncated");
  }
  {
    auto doc = good;
    std::swap(doc["points"][2], doc["points"][3]);
    expect_error(doc, "points[3].index");
  }
  {
    auto doc = good;
    doc["points"][5]["Wbar"][1][1] = -1.0;
    expect_error(doc, "points[5].Wbar");
  }
  {
    auto doc = good;
    doc["points"][4]["nu"] = "NaN";
    expect_error(doc, "points[4].nu");
  }
  {
    auto doc = good;
    doc["scenario"]["parameters"]["success_probability"] = 0.8;
    expect_error(doc, "scenario.hash");
  }
  {
    auto doc = good;
    doc["schema"] = "almmpc.table/0";
    expect_error(doc, "schema");
  }
  {
    auto doc = good;
    doc["points"][1]["max_eig"] = 0.5;
    expect_error(doc, "points[1].max_eig");
  }
}

TEST_CASE("a table is refused for a scenario with other LMI parameters", "[table][validation]") {
  const Table t = SmallTable(8);
  Scenario other = LoadScenario(test::Example1());
  CHECK_NOTHROW(CheckTableMatchesScenario(t, other, "t.json"));
  other.vehicle.sample_time_s = 0.05;
  CHECK_THROWS_AS(CheckTableMatchesScenario(t, other, "t.json"), InputError);
  other = LoadScenario(test::Example1());
  other.success_probability = 0.8;
  CHECK_THROWS_AS(CheckTableMatchesScenario(t, other, "t.json"), InputError);
  // Input units other than the paper's are an LMI parameter (B D, D Q2 D): the table of D = I is
  // refused, and naming them [1, 1] keeps the paper's hash.
  other = LoadScenario(test::Example1());
  other.input_units = {1.0, 0.5};
  CHECK_THROWS_AS(CheckTableMatchesScenario(t, other, "t.json"), InputError);
  other.input_units = {1.0, 1.0};
  CHECK_NOTHROW(CheckTableMatchesScenario(t, other, "t.json"));
}

namespace {

std::string MismatchOf(const Table& table, const Scenario& scenario) {
  try {
    CheckTableMatchesScenario(table, scenario, "t.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("a table/scenario mismatch names each differing parameter with both values", "[table][validation]") {
  const Table t = SmallTable(8);
  const Scenario example = LoadScenario(test::Example1());
  const std::string prefix = "t.json: scenario.hash: table was solved for other LMI parameters: ";
  Scenario other = example;
  other.q1 = {2, 3, 2};
  other.vehicle.sample_time_s = 0.05;
  CHECK(MismatchOf(t, other) == prefix +
                                    "weights.Q1 [2.0,2.0,2.0] in the table, [2.0,3.0,2.0] in the scenario; "
                                    "sample_time_s 0.1 in the table, 0.05 in the scenario");
  // The paper's Euler tables omit the discretisation; the default is named.
  other = example;
  other.vehicle.discretization = Discretization::kZeroOrderHold;
  CHECK(MismatchOf(t, other) == prefix + "discretization \"euler\" in the table, \"zoh\" in the scenario");
  // Each parameter alone: one difference, under its scenario key.
  const std::vector<std::pair<std::string, std::function<void(Scenario&)>>> changes = {
      {"vehicle.wheelbase_m", [](Scenario& s) { s.vehicle.wheelbase_m = 0.3; }},
      {"weights.Q2", [](Scenario& s) { s.q2[1] = 1; }},
      {"quantizer.error_bound", [](Scenario& s) { s.error_bound = 0.5; }},
      {"quantizer.range", [](Scenario& s) { s.range = 20; }},
      {"dropout.success_probability", [](Scenario& s) { s.success_probability = 0.8; }},
      {"lmi.multiplier", [](Scenario& s) { s.lmi.multiplier = Multiplier::kScalar; }},
      {"lmi.objective", [](Scenario& s) { s.lmi.objective = LmiObjective::kMaxMargin; }},
      {"lmi.margin", [](Scenario& s) { s.lmi.margin = 0.25; }}};
  for (const auto& [key, change] : changes) {
    other = example;
    change(other);
    const std::string message = MismatchOf(t, other);
    INFO(message);
    CHECK(message.rfind(prefix + key + " ", 0) == 0);
    CHECK(message.find(';') == std::string::npos);
    CHECK(message.find(" in the table, ") != std::string::npos);
  }
  // Without stored parameters to compare (an equal set under another hash) the hash is named.
  Table edited = t;
  edited.scenario_hash = "0123456789abcdef";
  CHECK(MismatchOf(edited, example) ==
        "t.json: scenario.hash: table was solved for other LMI parameters (hash 0123456789abcdef, this scenario's is " +
            t.scenario_hash + ")");
}

}  // namespace almmpc
