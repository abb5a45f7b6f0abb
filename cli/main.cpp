// almmpc — the command-line program: one binary, one subcommand per task.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "offline/scenario/input_error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "almmpc: ALM-based robust MPC for trajectory tracking with measurement dropouts and dynamic "
      "quantization. Offline LMI tables, code generation, online control."};
  app.require_subcommand(1);
  almmpc::cli::RegisterCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "almmpc: error: " << e.what() << " (see --help)\n";
    return almmpc::cli::kExitBadInput;
  }
  try {
    return almmpc::cli::RunSelected(app);
  } catch (const almmpc::InputError& e) {
    std::cerr << "almmpc: error: " << e.what() << "\n";
    return almmpc::cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "almmpc: internal error: " << e.what() << "\n";
    return almmpc::cli::kExitInternalError;
  }
}
