// almmpc tune (cli/tune.h): bench/tune's candidates, the selection rule as a pure function, the
// tuned copy of a scenario (only its weights change; a relative reference.file still resolves from
// another directory), and one short run of the subcommand.
#include "cli/tune.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "offline/scenario/json_output.h"
#include "test_paths.h"

namespace almmpc {
namespace {

namespace fs = std::filesystem;
using cli::CandidateResult;
using cli::PickCandidate;

fs::path TuneDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("almmpc-tune-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

nlohmann::ordered_json ReadOrdered(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::ordered_json::parse(in);
}

// A result of `runs` runs: `completed` of them completed, `violations` in all, the given mean.
CandidateResult Result(double mean, int completed = 3, long violations = 0, int runs = 3) {
  CandidateResult r;
  r.mean_rms_m = mean;
  r.completed = completed;
  r.runs = runs;
  r.violations = violations;
  return r;
}

// almmpc with `args`; its exit code (stdout and stderr into `dir`).
int RunCli(const std::string& args, const fs::path& dir) {
  const std::string command = std::string(ALMMPC_CLI) + " " + args + " >" + (dir / "stdout.txt").string() + " 2>" +
                              (dir / "stderr.txt").string();
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST_CASE("tune: bench/tune's candidates, the published default first", "[tune]") {
  CHECK(cli::TuneCandidates(ControllerKind::kPurePursuit).size() == 15);
  CHECK(cli::TuneCandidates(ControllerKind::kStanley).size() == 10);
  CHECK(cli::TuneCandidates(ControllerKind::kLqr).size() == 12);
  CHECK(cli::TuneCandidates(ControllerKind::kMpc).size() == 12);
  CHECK(cli::CandidateLabel(cli::TuneCandidates(ControllerKind::kPurePursuit)[0]) ==
        "lookahead_min_m=4.35 lookahead_ratio_s=2.4");
  CHECK(cli::CandidateLabel(cli::TuneCandidates(ControllerKind::kStanley)[0]) ==
        "gain_per_s=0.5 softening_speed_mps=1");
  CHECK(cli::CandidateLabel(cli::TuneCandidates(ControllerKind::kMpc)[0]) == "q1_position_scale=1 q2_scale=1");
  // Each candidate's gains are names simulate --gain accepts.
  for (ControllerKind kind : {ControllerKind::kPurePursuit, ControllerKind::kStanley, ControllerKind::kLqr}) {
    for (const cli::TuneCandidate& c : cli::TuneCandidates(kind)) {
      BaselineGains gains;
      for (const auto& [name, value] : c.gains)
        CHECK_NOTHROW(SetBaselineGain(name + "=" + std::to_string(value), &gains));
    }
  }
}

TEST_CASE("tune: the rule picks the lowest mean among the candidates that completed every run cleanly", "[tune]") {
  SECTION("the lowest mean wins") {
    CHECK(PickCandidate({Result(0.10), Result(0.08), Result(0.05), Result(0.09)}) == 2);
  }
  SECTION("a violation or an incomplete run is never chosen, however low its mean") {
    CHECK(PickCandidate({Result(0.10), Result(0.01, 3, 1), Result(0.02, 2), Result(0.09)}) == 3);
    CandidateResult not_run = Result(0.0);
    not_run.not_run = "LMI (19) infeasible";
    CHECK(PickCandidate({Result(0.10), not_run}) == 0);
    CHECK(PickCandidate({Result(0.10), Result(0.01, 0, 0, 0)}) == 0);
  }
  SECTION("the default wins ties") {
    CHECK(PickCandidate({Result(0.05), Result(0.05), Result(0.06)}) == 0);
    CHECK(cli::PickReason({Result(0.05), Result(0.05)}, 0).find("default kept") == 0);
  }
  SECTION("no eligible candidate: the default") {
    CHECK(PickCandidate({Result(0.10, 2), Result(0.05, 3, 4)}) == 0);
    CHECK(cli::PickReason({Result(0.10, 2), Result(0.05, 3, 4)}, 0).find("no candidate completed") !=
          std::string::npos);
  }
  SECTION("an ineligible default loses to an eligible candidate with a higher mean") {
    CHECK(PickCandidate({Result(0.05, 2), Result(0.08)}) == 1);
  }
  SECTION("the reason says by how much the pick beats the default") {
    CHECK(cli::PickReason({Result(0.10), Result(0.08)}, 1).find("-20.0 %") != std::string::npos);
  }
}

TEST_CASE("tune: the tuned copy changes only the weights, and finds its path from another directory", "[tune]") {
  const fs::path dir = TuneDir("copy");
  fs::create_directories(dir / "own" / "paths");
  fs::create_directories(dir / "tuned");
  fs::copy_file(test::SourcePath("configs/paths/car-loop.csv"), dir / "own" / "paths" / "car-loop.csv");
  const fs::path source = dir / "own" / "car.json";
  fs::copy_file(test::SourcePath("configs/car-loop.json"), source);
  const nlohmann::ordered_json original = ReadOrdered(source);
  REQUIRE(original["reference"]["file"] == "paths/car-loop.csv");
  const cli::TuneCandidate pick{ControllerKind::kMpc, {{cli::kQ1PositionScale, 3.0}, {cli::kQ2Scale, 0.3}}};

  const fs::path out = dir / "tuned" / "car-tuned.json";
  const nlohmann::ordered_json tuned =
      cli::RelocatedScenario(cli::ScaledWeights(original, pick), source.string(), out.string());
  WriteFileAtomically(out.string(), tuned.dump(2) + "\n");
  CHECK(tuned["reference"]["file"] == "../own/paths/car-loop.csv");
  // Everything but the weights and the path's spelling, key by key and in order.
  nlohmann::ordered_json same = tuned, expected = original;
  same["reference"]["file"] = expected["reference"]["file"];
  same.erase("weights");
  expected.erase("weights");
  CHECK(same.dump() == expected.dump());

  const Scenario loaded = LoadScenario(out.string());
  const Scenario base = LoadScenario(source.string());
  CHECK(loaded.q1[0] == 3.0 * base.q1[0]);
  CHECK(loaded.q1[1] == 3.0 * base.q1[1]);
  CHECK(loaded.q1[2] == base.q1[2]);
  CHECK(loaded.q2[0] == 0.3 * base.q2[0]);
  CHECK(loaded.q2[1] == 0.3 * base.q2[1]);
  CHECK(loaded.Sample(3.0).x_m == base.Sample(3.0).x_m);
  CHECK(loaded.Sample(3.0).y_m == base.Sample(3.0).y_m);

  // Beside the source, the path is left as written; from an unrelated directory it is absolute.
  CHECK(cli::RelocatedScenario(original, source.string(), (dir / "own" / "b.json").string())["reference"]["file"] ==
        "paths/car-loop.csv");
  // (The rule is lexical: fixed paths give the same answer on every machine.)
  CHECK(cli::RelocatedScenario(original, "/srv/cars/own/car.json", "/home/team/tuned/car.json")["reference"]["file"] ==
        "/srv/cars/own/paths/car-loop.csv");
  // The shipped scenario copied next to this test's output: whichever form the rule picks (it depends
  // on where the checkout and the temporary directory are), the path resolves from the copy.
  const std::string shipped = test::SourcePath("configs/car-loop.json");
  const nlohmann::ordered_json far = cli::RelocatedScenario(ReadOrdered(shipped), shipped, out.string());
  const fs::path far_file = far["reference"]["file"].get<std::string>();
  CHECK(fs::exists(far_file.is_absolute() ? far_file : out.parent_path() / far_file));
  // The default candidate leaves the weights as written.
  CHECK(cli::ScaledWeights(original, cli::TuneCandidates(ControllerKind::kMpc)[0]).dump() == original.dump());
}

TEST_CASE("tune: a short pass on car-circle writes a tuned copy that loads, and refuses bad flags", "[tune][cli]") {
  const fs::path dir = TuneDir("run");
  const std::string config = test::SourcePath("configs/car-circle.json");
  const fs::path out = dir / "tuned.json", gains = dir / "gains.json";
  const std::string base = "tune --config " + config + " --out " + out.string();
  SECTION("bad flags: exit 2, one line, nothing written") {
    for (const std::string bad :
         {" --controllers mpc,pid", " --plants kinematic,bicycle", " --seeds ''", " --seeds 101,,102", " --seeds=1x"}) {
      INFO(bad);
      CHECK(RunCli(base + bad, dir) == cli::kExitBadInput);
      CHECK(ReadText(dir / "stderr.txt").find("almmpc: error: --") == 0);
      CHECK_FALSE(fs::exists(out));
    }
  }
  SECTION("the pass") {
    REQUIRE(RunCli(base + " --gains-out " + gains.string() +
                       " --seeds 101 --plants kinematic --controllers mpc,stanley --duration 8",
                   dir) == cli::kExitOk);
    const std::string printed = ReadText(dir / "stdout.txt");
    // One line per candidate (12 mpc + 10 stanley), then the picks.
    CHECK(printed.find("mpc           q1_position_scale=1 q2_scale=1") != std::string::npos);
    CHECK(printed.find("stanley       gain_per_s=8 softening_speed_mps=5") != std::string::npos);
    CHECK(printed.find("picks (") != std::string::npos);
    CHECK(printed.find("--controller stanley --gain stanley.gain_per_s=") != std::string::npos);
    const Scenario tuned = LoadScenario(out.string());
    const Scenario original = LoadScenario(config);
    std::ifstream in(gains);
    const nlohmann::json picks = nlohmann::json::parse(in);
    CHECK(picks["tuning_seeds"] == nlohmann::json::array({101}));
    REQUIRE(picks["picks"].contains("stanley"));
    const double position = picks["picks"]["mpc"][cli::kQ1PositionScale], input = picks["picks"]["mpc"][cli::kQ2Scale];
    CHECK(tuned.q1[0] == position * original.q1[0]);
    CHECK(tuned.q2[1] == input * original.q2[1]);
    CHECK(tuned.name == original.name);
  }
}

}  // namespace
}  // namespace almmpc
