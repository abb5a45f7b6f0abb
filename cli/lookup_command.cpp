// almmpc lookup — Print, as JSON, what the controller reads from a table at one operating point (the subcommand's options and runner; shared pieces in cli/command_support.h).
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
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"
#include "online/minmax.h"

namespace almmpc::cli {
namespace {

struct LookupCommand {
  std::string table;
  PointFlags at;
  std::optional<std::string> interp;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddTableOption(sub, &table);
    AddPointOptions(sub, &at, "the table's lowest");
    sub->add_option("--interp", interp, "linear | cubic (default: the table's certified interpolation)");
  }
};

// A row-major array of rows x cols doubles as JSON rows (MatrixToJson over a map).
template <int Rows, int Cols>
nlohmann::json RowMajor(const double* v) {
  return MatrixToJson(Eigen::Map<const Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>>(v));
}

int RunLookup(const LookupCommand& cmd) {
  const Table table = LoadTable(cmd.table);
  if (table.shard) throw InputError(cmd.table + ": is one shard of a grid; merge the shards first");
  const Interpolation interpolation = cmd.interp ? ParseInterpolation(*cmd.interp) : table.CertifiedInterpolation();
  const bool certified = table.CertifiedFor(interpolation);
  const std::vector<double> values = table.InterpolationValues();
  const std::vector<std::uint8_t> feasible = table.FeasibleFlags();
  const std::vector<double>* cells = certified ? &table.certification->cell_max_eig : nullptr;
  const double speed = cmd.at.speed_mps.value_or(table.speed.min), steer = cmd.at.steer_rad.value_or(table.steer.min);
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"--phi", cmd.at.phi_rad}, {"--speed", speed}, {"--steer", steer}}) {
    if (!std::isfinite(value)) throw InputError(std::string(name) + ": must be a finite number");
  }
  const TableLookupResult<double> r =
      LookupTable(table.View(values, feasible, cells, interpolation), cmd.at.phi_rad, speed, steer);
  nlohmann::json out;
  out["table"] = cmd.table;
  out["heading"] = ToString(table.heading);
  out["interp"] = ToString(interpolation);
  out["certified"] = certified;
  out["at"] = {{"phi_rad", cmd.at.phi_rad}, {"speed_mps", speed}, {"steer_rad", steer}};
  const double wbar[9] = {r.x[0], r.x[1], r.x[2], r.x[1], r.x[3], r.x[4], r.x[2], r.x[4], r.x[5]};
  out["Wbar"] = RowMajor<3, 3>(wbar);
  out["Sbar"] = RowMajor<2, 3>(r.x + kValueSbar);
  out["nu"] = r.x[kValueNu];
  out["multiplier_m"] = r.x[kValueM];
  if (r.valid) {
    out["W"] = RowMajor<3, 3>(r.W);
    out["K"] = RowMajor<2, 3>(r.K);
    out["alpha_u"] = r.alpha_u;
    out["max_eig"] = r.max_eig;
  }
  out["clamped"] = r.clamped;
  out["valid"] = r.valid && certified;
  std::cout << out.dump(2) << "\n";
  return r.valid && certified ? kExitOk : kExitNotCertified;
}

}  // namespace

void RegisterLookup(CLI::App& app) {
  AddSubcommand<LookupCommand>(
      app, "lookup", "Print, as JSON, what the controller reads from a table at one operating point", RunLookup);
}

}  // namespace almmpc::cli
