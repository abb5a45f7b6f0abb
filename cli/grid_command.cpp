// almmpc grid — Solve LMI (19) on the scenario's grid, certify it, and write a table file (the subcommand's options and runner; shared pieces in cli/command_support.h).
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

// --refine doubles the φ grid at most this many times (72 → 4608 points at most).
constexpr int kMaxRefinements = 6;

std::pair<int, int> ParseShard(const std::string& text) {
  int i = 0, n = 0;
  char slash = 0;
  std::istringstream in(text);
  if (!(in >> i >> slash >> n) || slash != '/' || !in.eof() || n < 1 || i < 0 || i >= n) {
    throw InputError("--shard: \"" + text + "\" is not i/n with 0 <= i < n");
  }
  return {i, n};
}

// Lists infeasible points on stderr; returns how many there are.
int ReportInfeasible(const Table& table) {
  int count = 0;
  for (const TablePoint& p : table.points) {
    if (p.status == LmiStatus::kFeasible) continue;
    ++count;
    std::cerr << "almmpc: " << ToString(p.status) << " point " << p.index << ": phi_rad=" << p.op.heading_rad
              << " speed_mps=" << p.op.speed_mps << " steer_rad=" << p.op.steer_rad << " best max_eig=" << p.max_eig
              << "\n";
  }
  return count;
}

struct GridCommand {
  std::string config;
  std::string out;
  std::optional<int> phi_points;
  int threads = AllCores();
  std::optional<std::string> shard;
  bool allow_infeasible = false;
  bool refine = false;
  std::optional<std::string> heading;
  CertifyFlags certify;

  // The subcommand's options, bound to the fields above.
  void Bind(CLI::App* sub) {
    AddConfigOption(sub, &config);
    sub->add_option("--out", out, "table file to write (atomically)")->required();
    sub->add_option("--phi-points", phi_points,
                    "number of φ_d grid points on [0, 2π) (default: scenario's grid.phi_points)");
    sub->add_option("--threads", threads, "worker processes (default: number of cores)");
    sub->add_option("--shard", shard, "solve only shard i of n (i/n); combine the shards with almmpc merge");
    sub->add_flag("--allow-infeasible", allow_infeasible,
                  "record infeasible points in the table instead of failing (exit 3)");
    sub->add_flag("--refine", refine,
                  "refine until the table certifies (at most 6 times): double the φ grid (gridded) or halve the cells "
                  "of the speed and steering axes (reduced)");
    sub->add_option("--heading", heading,
                    "auto (reduced when Q1 commutes with the heading rotation) | reduced | gridded (default: the "
                    "scenario's grid.heading, auto)");
    AddCertifyOptions(sub, &certify, "sampled certification: sub-points per cell and axis (default 4)",
                      "interpolation certified: linear | cubic (default linear)");
  }
};

// One --refine step after a table did not certify: doubles the φ grid (gridded) or halves every
// cell of the gridded axes (reduced; the old nodes stay nodes).
void Refine(const Table& table, const TableCertification& c, GridOptions* options, Scenario* refined) {
  if (table.heading == HeadingForm::kGridded) {
    std::cerr << "almmpc: " << options->phi_points << " phi points do not certify (worst max_eig " << c.worst_max_eig
              << " at phi_rad=" << c.worst_at.heading_rad << "); doubling\n";
    options->phi_points *= 2;
    return;
  }
  std::cerr << "almmpc: " << table.speed.points << "x" << table.steer.points
            << " (speed x steer) points do not certify (worst max_eig " << c.worst_max_eig
            << " at speed_mps=" << c.worst_at.speed_mps << " steer_rad=" << c.worst_at.steer_rad
            << "); halving the cells\n";
  for (std::optional<Axis>* axis : {&refined->grid.speed_mps, &refined->grid.steer_rad}) {
    if (*axis && (*axis)->points > 1) (*axis)->points = 2 * (*axis)->points - 1;
  }
}

// Writes a certified (or not) full table and prints its summary; returns the exit code.
int WriteGridTable(const Table& table, int infeasible, const std::string& out) {
  const TableCertification& c = *table.certification;
  SaveTable(table, out);
  nlohmann::json summary = CertificationJson(c);
  summary["table"] = out;
  summary["heading"] = ToString(table.heading);
  summary["heading_reason"] = table.heading_reason;
  summary["phi_points"] = table.phi_points;
  summary["speed_points"] = table.speed.points;
  summary["steer_points"] = table.steer.points;
  summary["points"] = table.points.size();
  summary["infeasible_points"] = infeasible;
  std::cout << summary.dump(2) << "\n";
  if (!c.certified) {
    std::cerr << "almmpc: table written but NOT certified between grid points: worst max_eig " << c.worst_max_eig
              << " at phi_rad=" << c.worst_at.heading_rad << " speed_mps=" << c.worst_at.speed_mps
              << " steer_rad=" << c.worst_at.steer_rad << " (use --refine, or a finer grid)\n";
    return kExitNotCertified;
  }
  return infeasible > 0 ? kExitInfeasible : kExitOk;
}

int RunGrid(const GridCommand& cmd) {
  const Scenario scenario = LoadScenario(cmd.config);
  CheckOutputFile(cmd.out);
  GridOptions options = GridOptionsFor(scenario);
  if (cmd.phi_points) options.phi_points = *cmd.phi_points;
  if (cmd.heading) options.heading = ParseHeadingChoice(*cmd.heading);
  options.threads = cmd.threads;
  Scenario refined = scenario;
  if (cmd.shard) options.shard = ParseShard(*cmd.shard);
  if (cmd.shard && cmd.refine) throw InputError("--refine: cannot be combined with --shard (refine the merged grid)");
  options.show_progress = ::isatty(STDERR_FILENO) != 0;
  const CertifyOptions certify = ParseCertifyFlags(cmd.certify, cmd.threads);
  if (certify.subdivisions < 1 || certify.subdivisions > kMaxSubdivisions)
    throw InputError("--subdivisions: must be in [1, " + std::to_string(kMaxSubdivisions) + "]");
  for (int round = 0;; ++round) {
    Table table = SolveGrid(refined, options);
    const int infeasible = ReportInfeasible(table);
    if (infeasible > 0 && !cmd.allow_infeasible) {
      std::cerr << "almmpc: " << infeasible << " of " << table.points.size()
                << " grid points are not feasible; nothing written (use --allow-infeasible to record them)\n";
      return kExitInfeasible;
    }
    if (table.shard) {
      SaveTable(table, cmd.out);
      std::cerr << "almmpc: wrote shard " << table.shard->first << "/" << table.shard->second << " ("
                << table.points.size() << " points) to " << cmd.out << "\n";
      return infeasible > 0 ? kExitInfeasible : kExitOk;
    }
    table.certification = CertifyTable(table, certify);
    const bool can_refine = table.heading == HeadingForm::kGridded || table.speed.points > 1 || table.steer.points > 1;
    if (!table.certification->certified && cmd.refine && round < kMaxRefinements && can_refine) {
      Refine(table, *table.certification, &options, &refined);
      continue;
    }
    return WriteGridTable(table, infeasible, cmd.out);
  }
}

}  // namespace

void RegisterGrid(CLI::App& app) {
  AddSubcommand<GridCommand>(app, "grid", "Solve LMI (19) on the scenario's grid, certify it, and write a table file",
                             RunGrid);
}

}  // namespace almmpc::cli
