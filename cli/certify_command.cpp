// almmpc certify — Check LMI (19) between grid points with interpolated decision variables (the subcommand's options and runner; shared pieces in cli/command_support.h).
#include "cli/command_support.h"

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/tables/certify.h"
#include "offline/tables/table.h"

namespace almmpc::cli {
namespace {

struct CertifyCommand {
  std::string config;
  std::string table;
  CertifyFlags certify;
};

}  // namespace

void RegisterCertify(CLI::App& app) {
  auto cmd = std::make_shared<CertifyCommand>();
  CLI::App* sub =
      app.add_subcommand("certify", "Check LMI (19) between grid points with interpolated decision variables");
  sub->add_option("--config", cmd->config, "scenario file (JSON) the table must match")->required();
  sub->add_option("--table", cmd->table, "table file")->required();
  AddCertifyOptions(sub, &cmd->certify, "sub-points per cell and axis (default 4)", "linear | cubic (default linear)");
  Runners()["certify"] = [cmd]() {
    const Scenario scenario = LoadScenario(cmd->config);
    const Table table = LoadTable(cmd->table);
    CheckTableMatchesScenario(table, scenario, cmd->table);
    const TableCertification c = CertifyTable(table, ParseCertifyFlags(cmd->certify, AllCores()));
    std::cout << CertificationJson(c).dump(2) << "\n";
    return c.certified ? kExitOk : kExitNotCertified;
  };
}

}  // namespace almmpc::cli
