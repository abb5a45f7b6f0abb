// Crash safety: `almmpc grid` killed with SIGKILL at any moment leaves the previous table file
// (or a complete new one), never a partial file.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "offline/scenario/input_error.h"
#include "offline/tables/table.h"
#include "test_paths.h"

namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Starts `almmpc grid` in its own process group (the workers are its children) and kills the
// whole group with SIGKILL after `delay`; returns true if it had already finished.
bool RunAndKill(const std::string& config, const std::string& out, std::chrono::milliseconds delay) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::setpgid(0, 0);
    const std::string cli = ALMMPC_CLI;
    ::execl(cli.c_str(), cli.c_str(), "grid", "--config", config.c_str(), "--heading", "gridded", "--out", out.c_str(),
            "--threads", "2", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  std::this_thread::sleep_for(delay);
  int status = 0;
  const bool finished = ::waitpid(pid, &status, WNOHANG) == pid;
  if (!finished) {
    ::kill(-pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  return finished;
}

}  // namespace

TEST_CASE("a grid run killed with SIGKILL leaves the previous file or a complete one", "[reliability][slow]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("almmpc-kill-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string out = (dir / "table.json").string();
  // What a complete run writes: the grid is solved in fixed chunks, so the bytes do not depend
  // on timing or on the number of workers.
  const std::string make_complete = std::string(ALMMPC_CLI) + " grid --config " + almmpc::test::Example1() +
                                    " --heading gridded --threads 2 --out " + out + " >/dev/null 2>&1";
  REQUIRE(std::system(make_complete.c_str()) == 0);
  const std::string complete = Slurp(out);
  {
    almmpc::Table t;
    REQUIRE_NOTHROW(t = almmpc::ParseTable(nlohmann::json::parse(complete), out));
    REQUIRE(t.points.size() == 72u);
    REQUIRE(t.certification.has_value());
  }
  // The previous file: a valid table of another grid.
  const std::string make_previous = std::string(ALMMPC_CLI) + " grid --config " + almmpc::test::Example1() +
                                    " --heading gridded --phi-points 24 --out " + out + " >/dev/null 2>&1";
  REQUIRE(std::system(make_previous.c_str()) == 0);
  const std::string previous = Slurp(out);
  REQUIRE(previous != complete);
  std::mt19937 rng(9);
  std::uniform_int_distribution<int> ms(0, 1200);  // Example 1's full grid takes about 0.7 s
  int kept = 0, replaced = 0, other = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const int delay = ms(rng);
    const bool finished = RunAndKill(almmpc::test::Example1(), out, std::chrono::milliseconds(delay));
    const std::string now = Slurp(out);
    INFO("trial " << trial << ": killed after " << delay << " ms, finished before the kill: " << finished
                  << ", file of " << now.size() << " bytes");
    // The file on disk is byte for byte one of the two tables, and a run that finished on its
    // own has replaced it.
    if (now == previous) {
      ++kept;
      CHECK_FALSE(finished);
    } else if (now == complete) {
      ++replaced;
      std::ofstream(out, std::ios::binary) << previous;  // restore for the next trial
    } else {
      ++other;
      FAIL_CHECK("the file is neither the previous table nor the complete new one");
      std::ofstream(out, std::ios::binary) << previous;
    }
  }
  std::cout << "SIGKILL at random times (20 runs): previous file kept " << kept << ", complete new file " << replaced
            << ", anything else " << other << "\n";
  CHECK(other == 0);

  // A killed writer's `table.json.tmp.<pid>` (planted here for a pid that has exited, since the
  // kills above rarely land between open and rename) is removed by the next complete run; the
  // temporary of a live writer (this process) is not.
  const pid_t dead = ::fork();
  REQUIRE(dead >= 0);
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  const fs::path stale = dir / ("table.json.tmp." + std::to_string(dead));
  const fs::path live = dir / ("table.json.tmp." + std::to_string(::getpid()));
  std::ofstream(stale) << "{\"partial";
  std::ofstream(live) << "{\"partial";
  RunAndKill(almmpc::test::Example1(), out, std::chrono::milliseconds(200));
  REQUIRE(std::system(make_previous.c_str()) == 0);
  CHECK(Slurp(out) == previous);
  CHECK_FALSE(fs::exists(stale));
  CHECK(fs::exists(live));
  fs::remove(live);
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(dir)) left.push_back(entry.path().filename().string());
  CHECK(left == std::vector<std::string>{"table.json"});
  fs::remove_all(dir);
}
