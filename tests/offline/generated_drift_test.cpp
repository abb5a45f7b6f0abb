// generated/ must be exactly what the generator emits from configs/ today.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>

#include "test_paths.h"

namespace {

std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_CASE("generated/ is byte-identical to a fresh regeneration from configs/", "[codegen][drift][slow]") {
  namespace fs = std::filesystem;
  const fs::path build = fs::path(ALMMPC_CLI).parent_path().parent_path();
  const fs::path out = fs::temp_directory_path() / ("almmpc-drift-" + std::to_string(::getpid()));
  fs::create_directories(out);
  const std::string command =
      "bash " + almmpc::test::SourcePath("scripts/regenerate.sh") + " " + build.string() + " " + out.string();
  REQUIRE(std::system(command.c_str()) == 0);
  int compared = 0;
  for (const auto& entry : fs::directory_iterator(almmpc::test::SourcePath("generated"))) {
    if (entry.path().extension() != ".hpp") continue;
    INFO("generated/" << entry.path().filename().string()
                      << " differs from a fresh regeneration: run scripts/regenerate.sh and commit the result");
    REQUIRE(fs::exists(out / entry.path().filename()));
    CHECK(Slurp(entry.path()) == Slurp(out / entry.path().filename()));
    ++compared;
  }
  CHECK(compared == 2);
  fs::remove_all(out);
}
