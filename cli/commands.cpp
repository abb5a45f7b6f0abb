#include "cli/commands.h"

#include "cli/command_support.h"
#include "offline/scenario/input_error.h"

namespace almmpc::cli {

void RegisterCommands(CLI::App& app) {
  RegisterStep(app);
  RegisterSimulate(app);
  RegisterCompare(app);
  RegisterTune(app);
  RegisterCodegen(app);
  RegisterLmi(app);
  RegisterGrid(app);
  RegisterMerge(app);
  RegisterCertify(app);
  RegisterLookup(app);
}

int RunSelected(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands()) {
    auto it = Runners().find(sub->get_name());
    if (it != Runners().end()) return it->second();
  }
  throw InputError("no subcommand given (see --help)");
}

}  // namespace almmpc::cli
