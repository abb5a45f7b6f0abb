// almmpc — subcommand registration. Each subcommand stores its options in a struct and runs
// through RunSelected after parsing.
#pragma once

#include <CLI/CLI.hpp>

#include "cli/exit_codes.h"

namespace almmpc::cli {

void RegisterCommands(CLI::App& app);
/// Runs the subcommand that was parsed; returns the exit code. Throws InputError on bad input.
int RunSelected(CLI::App& app);

}  // namespace almmpc::cli
