// The program's exit codes (cli/exit_codes.h) as almmpc returns them: a step whose status is not
// ok has its own code, apart from success, bad input and internal errors.
#include "cli/exit_codes.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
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

TEST_CASE("exit codes: one code per outcome", "[cli][exit]") {
  const std::set<int> codes{cli::kExitOk,         cli::kExitInternalError, cli::kExitBadInput,
                            cli::kExitInfeasible, cli::kExitNotCertified,  cli::kExitStepNotOk};
  CHECK(codes.size() == 6);
  CHECK(cli::kExitOk == 0);
  CHECK(cli::kExitInternalError == 1);  // what main.cpp returns for an exception that is not bad input
  CHECK(cli::kExitBadInput == 2);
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
  std::ifstream example(test::Example1());
  nlohmann::json scenario = nlohmann::json::parse(example);
  scenario["alm"]["max_iterations"] = 1;
  const std::filesystem::path limited = dir / "h1.json";
  {
    std::ofstream out(limited);
    out << scenario.dump(2);
  }
  const Outcome stopped = Run("step --config " + limited.string() + step, dir);
  REQUIRE(stopped.output.is_object());
  CHECK(stopped.output["status"] == "iteration-limit");
  CHECK(stopped.output["iterations"] == 1);
  CHECK(stopped.code == cli::kExitStepNotOk);

  // Bad input stays 2, whatever the step would have been.
  CHECK(Run("step --config " + limited.string() + " --generated --phi 0 --error=1,2", dir).code == cli::kExitBadInput);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace almmpc
