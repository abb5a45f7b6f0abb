// almmpc merge — Combine shard tables into the full table (the bytes of the unsharded run) (the subcommand's options and runner; shared pieces in cli/command_support.h).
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
#include "offline/tables/grid_driver.h"
#include "offline/tables/table.h"

namespace almmpc::cli {
namespace {

struct MergeCommand {
  std::vector<std::string> shards;
  std::string out;
  CertifyFlags certify;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    sub->add_option("shards", shards, "shard table files")->required();
    sub->add_option("--out", out, "merged table file")->required();
    AddCertifyOptions(sub, &certify, "certification sub-points (as given to grid; default 4)",
                      "interpolation certified (as given to grid; default linear)");
  }
};

int RunMerge(const MergeCommand& cmd) {
  CheckOutputFile(cmd.out);
  std::vector<Table> tables;
  for (const auto& path : cmd.shards) tables.push_back(LoadTable(path));
  Table merged = MergeTables(tables, cmd.shards);
  merged.certification = CertifyTable(merged, ParseCertifyFlags(cmd.certify, AllCores()));
  SaveTable(merged, cmd.out);
  nlohmann::json summary = CertificationJson(*merged.certification);
  summary["table"] = cmd.out;
  summary["points"] = merged.points.size();
  std::cout << summary.dump(2) << "\n";
  return merged.certification->certified ? kExitOk : kExitNotCertified;
}

}  // namespace

void RegisterMerge(CLI::App& app) {
  AddSubcommand<MergeCommand>(app, "merge", "Combine shard tables into the full table (the bytes of the unsharded run)",
                              RunMerge);
}

}  // namespace almmpc::cli
