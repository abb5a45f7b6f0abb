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

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config, "scenario file (JSON) the table must match");
    AddTableOption(sub, &table);
    AddCertifyOptions(sub, &certify, "sub-points per cell and axis (default 4)", "linear | cubic (default linear)");
  }
};

int RunCertify(const CertifyCommand& cmd) {
  const Scenario scenario = LoadScenario(cmd.config);
  const Table table = LoadTable(cmd.table);
  CheckTableMatchesScenario(table, scenario, cmd.table);
  const TableCertification c = CertifyTable(table, ParseCertifyFlags(cmd.certify, AllCores()));
  std::cout << CertificationJson(c).dump(2) << "\n";
  return c.certified ? kExitOk : kExitNotCertified;
}

}  // namespace

void RegisterCertify(CLI::App& app) {
  AddSubcommand<CertifyCommand>(app, "certify",
                                "Check LMI (19) between grid points with interpolated decision variables", RunCertify);
}

}  // namespace almmpc::cli
