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

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddTableOption(sub, &table, "certified table file");
    sub->add_option("--name", name, "C++ identifier of the generated struct (file NAME.hpp)")->required();
    sub->add_option("--out-dir", out_dir, "directory to write NAME.hpp into")->required();
    sub->add_option("--interp", interp, "linear | cubic (default: the table's certified interpolation)");
    sub->add_option("--scalar", scalar, "double | float (default double)");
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
  const std::string path = (std::filesystem::path(cmd.out_dir) / (cmd.name + ".hpp")).string();
  WriteFileAtomically(path, header);
  std::cerr << "almmpc: wrote " << path << "\n";
  return kExitOk;
}

}  // namespace

void RegisterCodegen(CLI::App& app) {
  AddSubcommand<CodegenCommand>(app, "codegen", "Emit a dependency-free C++ header: table and lookup", RunCodegen);
}

}  // namespace almmpc::cli
