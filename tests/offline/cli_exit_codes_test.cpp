// The program's exit codes (cli/exit_codes.h) as almmpc returns them: a step whose status is not
// ok has its own code, apart from success, bad input and internal errors.
#include "cli/exit_codes.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace almmpc {
namespace {

struct Outcome {
  int code = -1;
  nlohmann::json output;
};

// Runs almmpc with `args`; stdout parsed as JSON (null when it is not).
Outcome Run(const std::string& args, const std::filesystem::path& dir) {
  const std::filesystem::path out = dir / "stdout.json";
  const std::string command = std::string(ALMMPC_CLI) + " " + args + " >" + out.string() + " 2>/dev/null";
  const int status = std::system(command.c_str());
  Outcome o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  o.output = nlohmann::json::parse(text.str(), nullptr, false);
  return o;
}

std::filesystem::path TempDir() {
  const auto dir = std::filesystem::temp_directory_path() / ("almmpc-test-exit-codes-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

// Example 1's scenario with the value at `pointer` replaced, written to `path`.
std::filesystem::path Example1With(const std::string& pointer, const nlohmann::json& value,
                                   const std::filesystem::path& path) {
  std::ifstream example(test::Example1());
  nlohmann::json scenario = nlohmann::json::parse(example);
  scenario[nlohmann::json::json_pointer(pointer)] = value;
  std::ofstream(path) << scenario.dump(2);
  return path;
}

TEST_CASE("exit codes: a step whose online LMI fails exits kExitStepNotOk and says why", "[cli][exit]") {
  const std::filesystem::path dir = TempDir();
  // Example 1 with margin 0.99: LMI (19) is infeasible (phase I proves it), so the online
  // schedule has no entry and the step applies the zero correction.
  const std::filesystem::path config = Example1With("/lmi/margin", 0.99, dir / "margin.json");
  const std::filesystem::path err = dir / "stderr.txt";
  const std::string command = std::string(ALMMPC_CLI) + " step --config " + config.string() +
                              " --phi 0.3 --error=-0.1,-0.2,0.2 >" + (dir / "stdout.json").string() + " 2>" +
                              err.string();
  const int status = std::system(command.c_str());
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == cli::kExitStepNotOk);
  std::ifstream out(dir / "stdout.json");
  const nlohmann::json j = nlohmann::json::parse(out);
  CHECK(j["status"] == "schedule-unavailable");
  CHECK(j["online_lmi"]["lookups"] == 1);
  CHECK(j["online_lmi"]["failed_lookups"] == 1);
  CHECK(j["online_lmi"]["first_error"].get<std::string>().find("infeasible") != std::string::npos);
  std::ifstream in(err);
  std::stringstream text;
  text << in.rdbuf();
  CHECK(text.str().find("online LMI: 1 of 1 lookups failed") != std::string::npos);
  // The paper's margin: the same step is ok, and the summary counts no failure.
  const Outcome ok = Run("step --config " + test::Example1() + " --phi 0.3 --error=-0.1,-0.2,0.2", dir);
  CHECK(ok.code == cli::kExitOk);
  CHECK(ok.output["online_lmi"]["failed_lookups"] == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("exit codes: step exits 0 when ok and kExitStepNotOk when it stopped on H", "[cli][exit]") {
  const std::filesystem::path dir = TempDir();
  const std::string step = " --generated --phi 0.3 --error=-0.1,-0.2,0.2";

  const Outcome ok = Run("step --config " + test::Example1() + step, dir);
  REQUIRE(ok.output.is_object());
  CHECK(ok.output["status"] == "ok");
  CHECK(ok.code == cli::kExitOk);

  // Example 1 with H = 1: Algorithm 1 stops on the iteration limit, not on η (with H = 100 it meets
  // η at this point; at φ = 0 it does not, and the step reports iteration-limit too).
  const std::filesystem::path limited = Example1With("/alm/max_iterations", 1, dir / "h1.json");
  const Outcome stopped = Run("step --config " + limited.string() + step, dir);
  REQUIRE(stopped.output.is_object());
  CHECK(stopped.output["status"] == "iteration-limit");
  CHECK(stopped.output["iterations"] == 1);
  CHECK(stopped.code == cli::kExitStepNotOk);

  // Bad input stays 2, whatever the step would have been.
  CHECK(Run("step --config " + limited.string() + " --generated --phi 0 --error=1,2", dir).code == cli::kExitBadInput);
  std::filesystem::remove_all(dir);
}

TEST_CASE("exit codes: simulate exits kExitRunFailed when a stop condition ends the run", "[cli][exit]") {
  const std::filesystem::path dir = TempDir();
  // Example 1 starts 0.2 m off the circle: a stop at 0.05 m ends the run at its first step.
  const std::filesystem::path config = Example1With("/simulation/stop_lateral_error_m", 0.05, dir / "stop.json");
  const std::string simulate = std::string(ALMMPC_CLI) + " simulate --generated --no-plot --config " + config.string() +
                               " --out-dir " + (dir / "out").string() + " >/dev/null 2>" +
                               (dir / "stderr.txt").string();
  int status = std::system(simulate.c_str());
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == cli::kExitRunFailed);
  {
    std::ifstream in(dir / "out" / "summary.json");  // written all the same
    const nlohmann::json summary = nlohmann::json::parse(in);
    CHECK(summary["end"] == "aborted");
    CHECK(summary["failed"] == true);
    CHECK(summary["aborted"]["reason"] == "lateral error above simulation.stop_lateral_error_m");
    std::ifstream err(dir / "stderr.txt");
    std::stringstream text;
    text << err.rdbuf();
    CHECK(text.str().find("almmpc: simulate: the run failed (aborted): lateral error above") == 0);
  }
  status = std::system((simulate + " --allow-failure").c_str());  // appended after the redirections
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == cli::kExitOk);
  // The paper's example completes its lap: exit 0, end completed.
  const Outcome ok =
      Run("simulate --generated --no-plot --config " + test::Example1() + " --out-dir " + (dir / "ok").string(), dir);
  CHECK(ok.code == cli::kExitOk);
  CHECK(ok.output["end"] == "completed");
  CHECK(ok.output["failed"] == false);
  std::filesystem::remove_all(dir);
}

TEST_CASE("exit codes: simulate's rule and actuator flags refuse bad values with the names and bounds", "[cli][exit]") {
  const std::filesystem::path dir = TempDir();
  // One line on stderr, exit kExitBadInput, nothing written: the message names the flag, the value
  // and what is allowed (from the tables and constants the parsers read, not a copy of them).
  const auto refused = [&](const std::string& flags) {
    const std::filesystem::path out = dir / "refused";
    const std::string command = std::string(ALMMPC_CLI) + " simulate --generated --no-plot --config " +
                                test::Example1() + " --out-dir " + out.string() + " " + flags + " >/dev/null 2>" +
                                (dir / "stderr.txt").string();
    const int status = std::system(command.c_str());
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == cli::kExitBadInput);
    CHECK_FALSE(std::filesystem::exists(out / "summary.json"));
    std::ifstream err(dir / "stderr.txt");
    std::stringstream text;
    text << err.rdbuf();
    const std::string message = text.str();
    CHECK(std::count(message.begin(), message.end(), '\n') == 1);
    return message;
  };
  const std::string rule = refused("--dropout-rule hold");
  CHECK(rule.find("--dropout-rule: \"hold\" is not one of \"zero\", \"predict\", \"plan\"") != std::string::npos);
  const std::string delay = refused("--actuator 2.5,0.1");
  CHECK(delay.find("--actuator: \"2.5,0.1\" is not DELAY,TAU with the delay in [0, 2] s") != std::string::npos);
  CHECK(delay.find("steering time constant in [0, 5] s") != std::string::npos);
  const std::string text = refused("--plant-actuator 0.1");
  CHECK(text.find("--plant-actuator: \"0.1\" is not DELAY,TAU") != std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace almmpc
