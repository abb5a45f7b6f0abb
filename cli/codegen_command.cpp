// almmpc codegen — Emit a dependency-free C++ header: table and lookup (the subcommand's options and runner; shared pieces in cli/command_support.h).
#include "cli/command_support.h"

#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "codegen/codegen.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/scenario/json_reader.h"
#include "offline/tables/table.h"

namespace almmpc::cli {
namespace {

struct CodegenCommand {
  std::string table;
  std::string name;
  std::string out_dir;
  std::optional<std::string> interp;
  std::string scalar = "double";
  std::optional<std::string> config;
  bool path = false;
  PredictionChoice prediction;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddTableOption(sub, &table, "certified table file");
    sub->add_option("--name", name, "C++ identifier of the generated struct (file NAME.hpp)")->required();
    sub->add_option("--out-dir", out_dir, "directory to write NAME.hpp into")->required();
    sub->add_option("--interp", interp, "linear | cubic (default: the table's certified interpolation)");
    sub->add_option("--scalar", scalar, "double | float (default double)");
    sub->add_option("--config", config,
                    "scenario file: also emit NAMEController.hpp, the firmware's whole controller configuration and "
                    "a constructor that needs nothing else (the table must be solved for this scenario)");
    sub->add_flag("--path", path,
                  "with --config: also emit NAMEPath.hpp, the scenario's path as a fixed-size table with sampling "
                  "by time and arc length and the projection that gives the lateral error");
    AddPredictionOptions(sub, &prediction, "with --config; 1 to " + std::to_string(kMaxGeneratedHorizon));
  }
};

int RunCodegen(const CodegenCommand& cmd) {
  const std::string bytes = ReadInputFile(cmd.table, "table");
  const Table table = ParseTable(ParseJsonText(bytes, cmd.table), cmd.table);
  CodegenOptions options;
  options.name = cmd.name;
  options.interpolation = cmd.interp ? ParseInterpolation(*cmd.interp) : table.CertifiedInterpolation();
  if (cmd.scalar != "double" && cmd.scalar != "float") {
    throw InputError("--scalar: \"" + cmd.scalar + "\" is not one of \"double\", \"float\"");
  }
  options.scalar = cmd.scalar == "double" ? GeneratedScalar::kDouble : GeneratedScalar::kFloat;
  options.table_hash = Fnv1a64Hex(bytes);
  const std::string header = GenerateTableHeader(table, options);
  if (!std::filesystem::is_directory(cmd.out_dir))
    throw InputError("--out-dir: " + cmd.out_dir + " is not a directory");
  // Every header is made before any is written: a scenario that the table does not belong to, or
  // without a path, writes nothing.
  if (cmd.path && !cmd.config) throw InputError("--path: needs --config (the scenario whose path it emits)");
  const PredictionChoice& p = cmd.prediction;
  if ((p.horizon || p.preview || p.uncertainty || p.prediction_step) && !cmd.config)
    throw InputError(
        "--horizon, --preview, --quantizer-uncertainty, --prediction-step: need --config (they override its scenario)");
  std::vector<std::pair<std::string, std::string>> files{{cmd.name + ".hpp", header}};
  if (cmd.config) {
    Scenario scenario = LoadScenario(*cmd.config);
    ApplyPredictionChoice(cmd.prediction, kMaxGeneratedHorizon, &scenario);
    files.emplace_back(cmd.name + "Controller.hpp", GenerateControllerHeader(scenario, table, options, *cmd.config));
    if (cmd.path) files.emplace_back(cmd.name + "Path.hpp", GeneratePathHeader(scenario, options, *cmd.config));
  }
  for (const auto& [file, text] : files) {
    const std::string out = (std::filesystem::path(cmd.out_dir) / file).string();
    WriteFileAtomically(out, text);
    std::cerr << "almmpc: wrote " << out << "\n";
  }
  return kExitOk;
}

}  // namespace

void RegisterCodegen(CLI::App& app) {
  AddSubcommand<CodegenCommand>(app, "codegen", "Emit a dependency-free C++ header: table and lookup", RunCodegen);
}

}  // namespace almmpc::cli
