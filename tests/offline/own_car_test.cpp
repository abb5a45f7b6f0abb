// A new team's path, end to end, through the command line only (issue "A team's own car, end to
// end"): its own car (2.9 m wheelbase, 0.55 rad and 0.5 rad/s limits, 50 Hz) on its own 400 m
// route with a turn, an S-bend and a speed column; the mistakes a new user makes; a table, runs
// in double and in float, a failed run, a tuning pass, and firmware generated from the scenario
// alone, compiled and run.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

namespace almmpc::own_car {
namespace fs = std::filesystem;

struct Workspace {
  fs::path dir;
  Workspace() : dir(fs::temp_directory_path() / ("almmpc-own-car-" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir / "paths");
  }
  ~Workspace() { fs::remove_all(dir); }
  // Runs a shell command in the workspace; its exit code, its output in *output.
  int Shell(const std::string& command, std::string* output = nullptr) const {
    const fs::path log = dir / "last.log";
    const int status =
        std::system(("cd '" + dir.string() + "' && " + command + " >'" + log.string() + "' 2>&1").c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    if (output != nullptr) *output = text.str();
    UNSCOPED_INFO(command << "\n" << text.str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  int Cli(const std::string& args, std::string* output = nullptr) const {
    return Shell(std::string(ALMMPC_CLI) + " " + args, output);
  }
  nlohmann::json Json(const std::string& file) const {
    std::ifstream in(dir / file);
    return nlohmann::json::parse(in);
  }
  void Write(const std::string& file, const std::string& text) const { std::ofstream(dir / file) << text; }
};

// The team's route: a recorded path as waypoints every 2 m, its curvature in clothoid ramps (a
// left turn of radius 30 m, then an S-bend of radius 40 m), 10 m/s on the straights, 8 in the
// turns. `scale` shrinks the radii (a route too tight for the car).
std::string Route(double scale) {
  struct Piece {
    double length_m, curvature_from, curvature_to;
  };
  const double k1 = 1.0 / (30 * scale), k2 = 1.0 / (40 * scale);
  const Piece pieces[] = {{60, 0, 0},   {20, 0, k1},   {27, k1, k1},   {20, k1, 0},  {60, 0, 0}, {20, 0, k2},
                          {20, k2, k2}, {40, k2, -k2}, {20, -k2, -k2}, {20, -k2, 0}, {80, 0, 0}};
  std::ostringstream csv;
  csv << "x_m,y_m,speed_mps\n";
  double x = 0, y = 0, heading = 0;
  const double ds = 0.05;
  int step = 0;
  for (const Piece& p : pieces) {
    for (double s = 0; s < p.length_m; s += ds, ++step) {
      const double k = p.curvature_from + (p.curvature_to - p.curvature_from) * s / p.length_m;
      if (step % 40 == 0) csv << x << "," << y << "," << 10 - 2 * std::min(1.0, std::abs(k) * 30) << "\n";
      x += ds * std::cos(heading), y += ds * std::sin(heading), heading += ds * k;
    }
  }
  return csv.str();
}

// The team's scenario, written from the README's car example with its own numbers.
nlohmann::json Scenario(const std::string& route) {
  return nlohmann::json::parse(R"({
    "schema": "almmpc.scenario/1", "name": "own-car",
    "vehicle": {"wheelbase_m": 2.9, "width_m": 1.9, "slip_compensation": "observer", "observer_time_constant_s": 0.1},
    "sample_time_s": 0.02, "discretization": "zoh",
    "reference": {"kind": "path", "file": "paths/)" +
                               route + R"(", "closed": false},
    "weights": {"Q1": [1.0, 1.0, 1.0], "Q2": [1.0, 10.0]},
    "reference_input": "interval", "horizon": 2, "solver": "newton",
    "quantizer": {"error_bound": 1.0, "range": 10.0},
    "dropout": {"success_probability": 0.9, "rule": "predict"},
    "lmi": {"objective": "analytic-center", "multiplier": "scalar", "margin": 1e-9},
    "grid": {"phi_points": 72, "axes": "from-reference", "speed_points": 4, "steer_points": 5},
    "limits": {"steer_rad": 0.55, "steer_rate_radps": 0.5, "speed_mps": [0.0, 20.0]},
    "simulation": {"initial_error": [0.0, 0.3, 0.0], "seed": 1, "plant": "kinematic", "quantizer": "uniform"}
  })");
}

}  // namespace almmpc::own_car

namespace almmpc {

TEST_CASE("own car, own route: from a CSV to firmware, with the mistakes on the way", "[own-car][slow]") {
  namespace fs = std::filesystem;
  using own_car::Scenario;
  own_car::Workspace w;
  w.Write("paths/route.csv", own_car::Route(1.0));
  w.Write("paths/tight.csv", own_car::Route(0.13));  // radius 3.9 m: needs 0.64 rad of 0.55
  w.Write("car.json", Scenario("route.csv").dump(2));
  std::string out;

  // Mistakes: a misspelled top-level key, a misspelled nested key, a route the car cannot drive.
  nlohmann::json typo = Scenario("route.csv");
  typo["sample_tme_s"] = typo["sample_time_s"];
  typo.erase("sample_time_s");
  w.Write("typo.json", typo.dump());
  CHECK(w.Cli("grid --config typo.json --out t.json", &out) == 2);
  CHECK(out.find("sample_time_s: missing required key") != std::string::npos);
  CHECK(out.find("sample_tme_s") != std::string::npos);
  nlohmann::json nested = Scenario("route.csv");
  nested["limits"]["steer_rate_rad_s"] = 0.5;
  nested["limits"].erase("steer_rate_radps");
  w.Write("nested.json", nested.dump());
  CHECK(w.Cli("grid --config nested.json --out t.json", &out) == 2);
  CHECK(out.find("did you mean \"steer_rate_radps\"") != std::string::npos);
  w.Write("tight.json", Scenario("tight.csv").dump());
  CHECK(w.Cli("grid --config tight.json --out t.json", &out) == 2);
  CHECK(out.find("paths/tight.csv:") != std::string::npos);  // names the waypoint's line
  CHECK(!fs::exists(w.dir / "t.json"));                      // nothing half-written

  // The table, then the runs: double and float agree; the figure is written.
  REQUIRE(w.Cli("grid --config car.json --out table.json") == 0);
  REQUIRE(w.Cli("simulate --config car.json --table table.json --out-dir double") == 0);
  REQUIRE(w.Cli("simulate --config car.json --table table.json --scalar float --out-dir float --no-plot") == 0);
  const nlohmann::json wide = w.Json("double/summary.json"), narrow = w.Json("float/summary.json");
  CHECK(wide["end"] == "completed");
  CHECK(narrow["end"] == "completed");
  CHECK(narrow["controller_scalar"] == "float");
  CHECK(wide["command_violations"] == 0);
  CHECK(narrow["command_violations"] == 0);
  CHECK(narrow["fallbacks"] == wide["fallbacks"]);
  const double a = wide["lateral_error_m"]["settled_rms"], b = narrow["lateral_error_m"]["settled_rms"];
  CHECK(std::abs(a - b) <= 1e-3 * a + 1e-6);
  CHECK(a < 0.05);
  CHECK(fs::exists(w.dir / "double" / "figure.png"));
  CHECK(wide["corridor"]["width_m"] == 1.9);

  // A failed run says so: exit 6, and 0 with --allow-failure.
  nlohmann::json far = Scenario("route.csv");
  far["simulation"]["stop_lateral_error_m"] = 0.1;
  far["simulation"]["initial_error"] = {0.0, 0.5, 0.0};
  w.Write("far.json", far.dump());
  CHECK(w.Cli("simulate --config far.json --table table.json --out-dir far --no-plot", &out) == 6);
  CHECK(out.find("the run failed (aborted)") != std::string::npos);
  CHECK(w.Cli("simulate --config far.json --table table.json --out-dir far --no-plot --allow-failure") == 0);

  // A table of another scenario is refused, naming what differs.
  nlohmann::json other = Scenario("route.csv");
  other["weights"]["Q2"] = {1.0, 20.0};
  w.Write("other.json", other.dump());
  CHECK(w.Cli("simulate --config other.json --table table.json --out-dir other --no-plot", &out) == 2);
  CHECK(out.find("weights.Q2") != std::string::npos);

  // Firmware from the scenario alone: generated, compiled with -O2 -Werror, run on the host.
  fs::create_directories(w.dir / "fw");
  REQUIRE(w.Cli("codegen --table table.json --config car.json --path --name OwnCar --scalar float --out-dir fw") == 0);
  const std::string eigen = "$(pkg-config --cflags-only-I eigen3 | sed 's/-I/-isystem /g')";
  REQUIRE(w.Shell("g++ -std=c++17 -O2 -Wall -Wextra -Werror -fno-exceptions -fno-rtti " + eigen +
                  " -I" ALMMPC_SOURCE_DIR " -Ifw -DALMMPC_HOSTED -DALMMPC_FIRMWARE=OwnCar " ALMMPC_SOURCE_DIR
                  "/examples/embedded/firmware_example.cpp -o fw/firmware") == 0);
  CHECK(w.Shell("fw/firmware", &out) == 0);
  CHECK(out.find("own-car, float") != std::string::npos);
  // The headers belong together: a controller header beside another scenario's table does not compile.
  REQUIRE(w.Cli("grid --config other.json --out other-table.json") == 0);
  fs::create_directories(w.dir / "mixed");
  REQUIRE(w.Cli("codegen --table other-table.json --name OwnCar --scalar float --out-dir mixed") == 0);
  fs::copy_file(w.dir / "fw" / "OwnCarController.hpp", w.dir / "mixed" / "OwnCarController.hpp");
  fs::copy_file(w.dir / "fw" / "OwnCarPath.hpp", w.dir / "mixed" / "OwnCarPath.hpp");
  CHECK(w.Shell("g++ -std=c++17 -fsyntax-only " + eigen +
                    " -I" ALMMPC_SOURCE_DIR " -Imixed -DALMMPC_FIRMWARE=OwnCar " ALMMPC_SOURCE_DIR
                    "/examples/embedded/firmware_example.cpp",
                &out) != 0);
  CHECK(out.find("the table was solved for another scenario") != std::string::npos);

  // Its own tuning pass: a copy of the scenario with the chosen weights, which grids.
  REQUIRE(w.Cli("tune --config car.json --out tuned.json --seeds 101 --plants kinematic --controllers mpc,stanley "
                "--duration 10") == 0);
  CHECK(w.Cli("grid --config tuned.json --out tuned-table.json") == 0);
}

}  // namespace almmpc
