#include "cli/commands.h"

#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include "Example1CircleTable.hpp"
#include "Example2FigureEightTable.hpp"
#include "codegen/codegen.h"
#include "offline/certify.h"
#include "offline/grid_driver.h"
#include "offline/input_error.h"
#include "offline/json_output.h"
#include "offline/json_reader.h"
#include "offline/lmi_solver.h"
#include "offline/online_lmi_schedule.h"
#include "offline/scenario.h"
#include "offline/table.h"
#include "offline/table_schedule.h"
#include "online/generated_schedule.h"
#include "online/minmax.h"
#include "sim/compare.h"
#include "sim/plot.h"
#include "sim/simulator.h"
#include "sim/step_report.h"

namespace almmpc::cli {
namespace {

std::map<std::string, std::function<int()>>& Runners() {
  static std::map<std::string, std::function<int()>> runners;
  return runners;
}

// --phi, --speed and --steer of lmi and lookup: an operating point, speed and steering defaulted.
struct PointFlags {
  double phi_rad = 0;
  std::optional<double> speed_mps;
  std::optional<double> steer_rad;
};

void AddPointOptions(CLI::App* sub, PointFlags* flags, const std::string& defaults) {
  sub->add_option("--phi", flags->phi_rad, "reference heading φ_d in rad (default 0)");
  sub->add_option("--speed", flags->speed_mps, "reference speed v_d in m/s (default: " + defaults + ")");
  sub->add_option("--steer", flags->steer_rad, "reference steering δ_d in rad (default: " + defaults + ")");
}

// ---- almmpc lmi ---------------------------------------------------------------------------

struct LmiCommand {
  std::string config;
  PointFlags at;
  std::optional<std::string> objective;
  std::optional<std::string> multiplier;
};

nlohmann::json LmiSolutionJson(const LmiSolution& s) {
  nlohmann::json j;
  j["status"] = ToString(s.status);
  j["W"] = MatrixToJson(s.W);
  j["Wbar"] = MatrixToJson(s.variables.Wbar);
  j["Sbar"] = MatrixToJson(s.variables.Sbar);
  j["K"] = MatrixToJson(s.K);
  j["nu"] = s.variables.nu;
  j["multiplier_m"] = s.variables.m;
  j["alpha_u"] = s.alpha_u;
  j["tau"] = s.tau;
  j["max_eig"] = s.max_eig;
  j["objective_value"] = s.objective_value;
  j["iterations"] = s.iterations;
  j["stages"] = s.stages;
  j["solve_time_s"] = s.solve_time_s;
  if (!s.detail.empty()) j["detail"] = s.detail;
  return j;
}

void RegisterLmi(CLI::App& app) {
  auto cmd = std::make_shared<LmiCommand>();
  CLI::App* sub = app.add_subcommand("lmi", "Solve LMI (19) at one operating point and print the solution as JSON");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  AddPointOptions(sub, &cmd->at, "the reference's at φ_d");
  sub->add_option("--objective", cmd->objective, "analytic-center | max-margin | min-alpha (default: scenario's)");
  sub->add_option("--multiplier", cmd->multiplier, "identity | scalar (default: scenario's)");
  Runners()["lmi"] = [cmd]() {
    Scenario scenario = LoadScenario(cmd->config);
    if (cmd->objective) scenario.lmi.objective = ParseLmiObjective(*cmd->objective);
    if (cmd->multiplier) scenario.lmi.multiplier = ParseMultiplier(*cmd->multiplier);
    if (!std::isfinite(cmd->at.phi_rad)) throw InputError("--phi: must be finite");
    OperatingPoint<double> op = scenario.DefaultOperatingPoint(cmd->at.phi_rad);
    if (cmd->at.speed_mps) {
      if (!(std::isfinite(*cmd->at.speed_mps) && *cmd->at.speed_mps > 0)) throw InputError("--speed: must be > 0");
      op.speed_mps = *cmd->at.speed_mps;
    }
    if (cmd->at.steer_rad) {
      if (!(std::isfinite(*cmd->at.steer_rad) && std::abs(*cmd->at.steer_rad) < 1.5)) {
        throw InputError("--steer: |δ_d| must be below 1.5 rad");
      }
      op.steer_rad = *cmd->at.steer_rad;
    }
    BarrierSolver solver;
    const LmiSolution s = SolveLmiAt(scenario, op, solver);
    nlohmann::json j = LmiSolutionJson(s);
    j["phi_rad"] = op.heading_rad;
    j["speed_mps"] = op.speed_mps;
    j["steer_rad"] = op.steer_rad;
    j["objective"] = ToString(scenario.lmi.objective);
    j["multiplier"] = ToString(scenario.lmi.multiplier);
    std::cout << j.dump(2) << "\n";
    return s.status == LmiStatus::kFeasible ? kExitOk : kExitInfeasible;
  };
}

// ---- almmpc grid / merge / certify ----------------------------------------------------------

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

// Refuses an output file that cannot be written before any work is done (a grid can run for
// minutes): its directory must exist and it must not be a directory itself.
void CheckOutputFile(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent)) {
    throw InputError("--out: " + path + ": directory " + parent.string() + " does not exist");
  }
  if (std::filesystem::is_directory(path)) throw InputError("--out: " + path + " is a directory");
}

nlohmann::json CertificationJson(const TableCertification& c) {
  nlohmann::json j = {
      {"certified", c.certified},
      {"method", ToString(c.method)},
      {"worst_max_eig", c.worst_max_eig},
      {"worst_at",
       {{"phi_rad", c.worst_at.heading_rad}, {"speed_mps", c.worst_at.speed_mps}, {"steer_rad", c.worst_at.steer_rad}}},
      {"subdivisions", c.subdivisions},
      {"interp", ToString(c.interpolation)}};
  if (c.method == CertificationMethod::kSampled) {
    j["checked_points"] = c.checked_points;
  } else {
    j["bound"] = c.worst_max_eig;  // proven: an upper bound on λ_max over every cell
    j["worst_cell"] = c.worst_cell;
    j["max_depth"] = c.max_depth;
    j["undecided_cells"] = c.undecided_cells;
    if (c.counterexample) {
      j["counterexample"] = {{"phi_rad", c.counterexample->heading_rad},
                             {"speed_mps", c.counterexample->speed_mps},
                             {"steer_rad", c.counterexample->steer_rad},
                             {"max_eig", c.counterexample_max_eig}};
    }
  }
  return j;
}

// The certification options of grid, merge and certify.
struct CertifyFlags {
  int subdivisions = 4;
  std::string interp = "linear";
  std::string method = "auto";
  int max_depth = 12;
};

// --subdivisions and --interp (with each command's help) and --method / --max-depth.
void AddCertifyOptions(CLI::App* sub, CertifyFlags* flags, const std::string& subdivisions_help,
                       const std::string& interp_help) {
  sub->add_option("--subdivisions", flags->subdivisions, subdivisions_help);
  sub->add_option("--interp", flags->interp, interp_help);
  sub->add_option("--method", flags->method,
                  "certification: auto (proven for a reduced table with linear interpolation, else sampled) | proven | "
                  "sampled (default auto)");
  sub->add_option("--max-depth", flags->max_depth, "proven: bisection levels per cell axis (default 12)");
}

std::optional<CertificationMethod> ParseCertificationMethod(const std::string& text) {
  if (text == "auto") return std::nullopt;
  if (text == "proven") return CertificationMethod::kProven;
  if (text == "sampled") return CertificationMethod::kSampled;
  throw InputError("--method: \"" + text + "\" is not one of \"auto\", \"proven\", \"sampled\"");
}

CertifyOptions ParseCertifyFlags(const CertifyFlags& flags, int threads) {
  CertifyOptions options;
  options.subdivisions = flags.subdivisions;
  options.interpolation = ParseInterpolation(flags.interp);
  options.threads = threads;
  options.method = ParseCertificationMethod(flags.method);
  options.max_depth = flags.max_depth;
  return options;
}

int AllCores() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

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
  int threads = 1;
  std::optional<std::string> shard;
  bool allow_infeasible = false;
  bool refine = false;
  std::optional<std::string> heading;
  CertifyFlags certify;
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
  GridOptions options;
  options.phi_points = cmd.phi_points.value_or(scenario.grid.phi_points);
  options.heading = cmd.heading ? ParseHeadingChoice(*cmd.heading) : scenario.grid.heading;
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

void RegisterGrid(CLI::App& app) {
  auto cmd = std::make_shared<GridCommand>();
  cmd->threads = AllCores();
  CLI::App* sub =
      app.add_subcommand("grid", "Solve LMI (19) on the scenario's grid, certify it, and write a table file");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  sub->add_option("--out", cmd->out, "table file to write (atomically)")->required();
  sub->add_option("--phi-points", cmd->phi_points,
                  "number of φ_d grid points on [0, 2π) (default: scenario's grid.phi_points)");
  sub->add_option("--threads", cmd->threads, "worker processes (default: number of cores)");
  sub->add_option("--shard", cmd->shard, "solve only shard i of n (i/n); combine the shards with almmpc merge");
  sub->add_flag("--allow-infeasible", cmd->allow_infeasible,
                "record infeasible points in the table instead of failing (exit 3)");
  sub->add_flag("--refine", cmd->refine,
                "refine until the table certifies (at most 6 times): double the φ grid (gridded) or halve the cells "
                "of the speed and steering axes (reduced)");
  sub->add_option("--heading", cmd->heading,
                  "auto (reduced when Q1 commutes with the heading rotation) | reduced | gridded (default: the "
                  "scenario's grid.heading, auto)");
  AddCertifyOptions(sub, &cmd->certify, "sampled certification: sub-points per cell and axis (default 4)",
                    "interpolation certified: linear | cubic (default linear)");
  Runners()["grid"] = [cmd]() { return RunGrid(*cmd); };
}

struct MergeCommand {
  std::vector<std::string> shards;
  std::string out;
  CertifyFlags certify;
};

void RegisterMerge(CLI::App& app) {
  auto cmd = std::make_shared<MergeCommand>();
  CLI::App* sub =
      app.add_subcommand("merge", "Combine shard tables into the full table (the bytes of the unsharded run)");
  sub->add_option("shards", cmd->shards, "shard table files")->required();
  sub->add_option("--out", cmd->out, "merged table file")->required();
  AddCertifyOptions(sub, &cmd->certify, "certification sub-points (as given to grid; default 4)",
                    "interpolation certified (as given to grid; default linear)");
  Runners()["merge"] = [cmd]() {
    CheckOutputFile(cmd->out);
    std::vector<Table> tables;
    for (const auto& path : cmd->shards) tables.push_back(LoadTable(path));
    Table merged = MergeTables(tables, cmd->shards);
    merged.certification = CertifyTable(merged, ParseCertifyFlags(cmd->certify, AllCores()));
    SaveTable(merged, cmd->out);
    nlohmann::json summary = CertificationJson(*merged.certification);
    summary["table"] = cmd->out;
    summary["points"] = merged.points.size();
    std::cout << summary.dump(2) << "\n";
    return merged.certification->certified ? kExitOk : kExitNotCertified;
  };
}

struct CertifyCommand {
  std::string config;
  std::string table;
  CertifyFlags certify;
};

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

// ---- almmpc codegen ---------------------------------------------------------------------

struct CodegenCommand {
  std::string table;
  std::string name;
  std::string out_dir;
  std::optional<std::string> interp;
  std::string scalar = "double";
};

void RegisterCodegen(CLI::App& app) {
  auto cmd = std::make_shared<CodegenCommand>();
  CLI::App* sub = app.add_subcommand("codegen", "Emit a dependency-free C++ header with the table and its lookup");
  sub->add_option("--table", cmd->table, "certified table file")->required();
  sub->add_option("--name", cmd->name, "C++ identifier of the generated struct (file NAME.hpp)")->required();
  sub->add_option("--out-dir", cmd->out_dir, "directory to write NAME.hpp into")->required();
  sub->add_option("--interp", cmd->interp, "linear | cubic (default: the table's certified interpolation)");
  sub->add_option("--scalar", cmd->scalar, "double | float (default double)");
  Runners()["codegen"] = [cmd]() {
    const std::string bytes = ReadInputFile(cmd->table, "table");
    const Table table = ParseTable(ParseJsonText(bytes, cmd->table), cmd->table);
    CodegenOptions options;
    options.name = cmd->name;
    options.interpolation = cmd->interp ? ParseInterpolation(*cmd->interp) : table.CertifiedInterpolation();
    if (cmd->scalar != "double" && cmd->scalar != "float") {
      throw InputError("--scalar: \"" + cmd->scalar + "\" is not one of \"double\", \"float\"");
    }
    options.scalar = cmd->scalar == "double" ? GeneratedScalar::kDouble : GeneratedScalar::kFloat;
    options.table_hash = Fnv1a64Hex(bytes);
    const std::string header = GenerateTableHeader(table, options);
    if (!std::filesystem::is_directory(cmd->out_dir))
      throw InputError("--out-dir: " + cmd->out_dir + " is not a directory");
    const std::string path = (std::filesystem::path(cmd->out_dir) / (cmd->name + ".hpp")).string();
    WriteFileAtomically(path, header);
    std::cerr << "almmpc: wrote " << path << "\n";
    return kExitOk;
  };
}

// ---- almmpc lookup ----------------------------------------------------------------------

struct LookupCommand {
  std::string table;
  PointFlags at;
  std::optional<std::string> interp;
};

// A row-major array of rows x cols doubles as JSON rows (MatrixToJson over a map).
template <int Rows, int Cols>
nlohmann::json RowMajor(const double* v) {
  return MatrixToJson(Eigen::Map<const Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>>(v));
}

void RegisterLookup(CLI::App& app) {
  auto cmd = std::make_shared<LookupCommand>();
  CLI::App* sub =
      app.add_subcommand("lookup", "Print, as JSON, what the controller reads from a table at one operating point");
  sub->add_option("--table", cmd->table, "table file")->required();
  AddPointOptions(sub, &cmd->at, "the table's lowest");
  sub->add_option("--interp", cmd->interp, "linear | cubic (default: the table's certified interpolation)");
  Runners()["lookup"] = [cmd]() {
    const Table table = LoadTable(cmd->table);
    if (table.shard) throw InputError(cmd->table + ": is one shard of a grid; merge the shards first");
    const Interpolation interpolation = cmd->interp ? ParseInterpolation(*cmd->interp) : table.CertifiedInterpolation();
    const bool certified = table.CertifiedFor(interpolation);
    const std::vector<double> values = table.InterpolationValues();
    const std::vector<std::uint8_t> feasible = table.FeasibleFlags();
    const std::vector<double>* cells = certified ? &table.certification->cell_max_eig : nullptr;
    const double speed = cmd->at.speed_mps.value_or(table.speed.min),
                 steer = cmd->at.steer_rad.value_or(table.steer.min);
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"--phi", cmd->at.phi_rad}, {"--speed", speed}, {"--steer", steer}}) {
      if (!std::isfinite(value)) throw InputError(std::string(name) + ": must be a finite number");
    }
    const TableLookupResult<double> r =
        LookupTable(table.View(values, feasible, cells, interpolation), cmd->at.phi_rad, speed, steer);
    nlohmann::json out;
    out["table"] = cmd->table;
    out["heading"] = ToString(table.heading);
    out["interp"] = ToString(interpolation);
    out["certified"] = certified;
    out["at"] = {{"phi_rad", cmd->at.phi_rad}, {"speed_mps", speed}, {"steer_rad", steer}};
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
  };
}

// ---- schedules for step / simulate / compare -------------------------------------------------

struct ScheduleChoice {
  std::optional<std::string> table;
  bool generated = false;
  bool online_lmi = false;
};

void AddScheduleOptions(CLI::App* sub, ScheduleChoice* choice, bool with_generated) {
  auto* t = sub->add_option("--table", choice->table, "certified table file (almmpc grid)");
  if (with_generated) {
    auto* g = sub->add_flag("--generated", choice->generated, "the generated table compiled into almmpc (generated/)");
    g->excludes(t);
  }
  auto* o = sub->add_flag("--online-lmi", choice->online_lmi, "solve LMI (19) at every step (the paper's way)");
  o->excludes(t);
}

template <typename Generated>
bool GeneratedMatches(const Scenario& s) {
  return Fnv1a64Hex(LmiParametersJson(s).dump()) == Generated::kScenarioHash;
}

// A table whose (v_d, δ_d) domain misses the range the reference takes over the run by more than
// the scenario's grid margins is refused: most lookups would be clamped to its edge, where the
// certificate says nothing about the operating point.
void CheckTableCoversReference(const Table& table, const Scenario& scenario, double duration_s,
                               const std::string& path) {
  const ReferenceRange range = scenario.Range(duration_s);
  const double dv = scenario.grid.speed_margin_mps, dd = scenario.grid.steer_margin_rad;
  const bool speed_ok = range.speed_min_mps >= table.speed.min - dv && range.speed_max_mps <= table.speed.max + dv;
  const bool steer_ok = range.steer_min_rad >= table.steer.min - dd && range.steer_max_rad <= table.steer.max + dd;
  if (speed_ok && steer_ok) return;
  char text[512];
  std::snprintf(text, sizeof text,
                "%s: the table's domain (v_d in [%.4g, %.4g] m/s, delta_d in [%.4g, %.4g] rad) misses the reference's "
                "(v_d in [%.4g, %.4g], delta_d in [%.4g, %.4g]) by more than the grid margins (%.3g m/s, %.3g rad); "
                "regrid with \"axes\": \"from-reference\" or pass --allow-outside-table",
                path.c_str(), table.speed.min, table.speed.max, table.steer.min, table.steer.max, range.speed_min_mps,
                range.speed_max_mps, range.steer_min_rad, range.steer_max_rad, dv, dd);
  throw InputError(text);
}

// Whether a table must cover the reference over [0, span_s] (CheckTableCoversReference). Plain
// fields, both always set: no optional for the compiler to think uninitialised.
struct CoverageCheck {
  bool check = false;
  double span_s = 0;
};

std::unique_ptr<Schedule<double>> MakeSchedule(const Scenario& scenario, const ScheduleChoice& choice,
                                               std::string* name, CoverageCheck coverage = {}) {
  if (choice.table) {
    Table table = LoadTable(*choice.table);
    CheckTableMatchesScenario(table, scenario, *choice.table);
    if (coverage.check) CheckTableCoversReference(table, scenario, coverage.span_s, *choice.table);
    *name = "table";
    return std::make_unique<TableSchedule>(std::move(table));
  }
  if (choice.generated) {
    *name = "generated";
    if (GeneratedMatches<Example1CircleTable>(scenario))
      return std::make_unique<GeneratedSchedule<Example1CircleTable>>();
    if (GeneratedMatches<Example2FigureEightTable>(scenario)) {
      return std::make_unique<GeneratedSchedule<Example2FigureEightTable>>();
    }
    throw InputError("--generated: no generated table in this build was solved for this scenario's LMI parameters");
  }
  *name = "online-lmi";
  LmiOptions options;
  options.objective = scenario.lmi.objective;
  options.margin = scenario.lmi.margin;
  return std::make_unique<OnlineLmiSchedule>(LmiParameters::FromScenario(scenario), options);
}

/// The online LMI's failed lookups, if `schedule` is one: `online_lmi` in the summary (lookups,
/// failed_lookups, first_error), and one line on stderr when any failed. Each failed lookup was a
/// step with status schedule-unavailable and a zero correction.
void ReportOnlineLmi(const Schedule<double>& schedule, nlohmann::json* summary) {
  const auto* online = dynamic_cast<const OnlineLmiSchedule*>(&schedule);
  if (!online) return;
  (*summary)["online_lmi"] = {{"lookups", online->lookups()},
                              {"failed_lookups", online->failed_lookups()},
                              {"first_error", online->first_error()}};
  if (online->failed_lookups() > 0) {
    std::cerr << "almmpc: online LMI: " << online->failed_lookups() << " of " << online->lookups()
              << " lookups failed (each such step applied a zero correction, status schedule-unavailable); first: "
              << online->first_error() << "\n";
  }
}

std::array<double, 3> ParseError(const std::string& text) {
  std::array<double, 3> e{};
  std::istringstream in(text);
  std::string item;
  int i = 0;
  while (std::getline(in, item, ',')) {
    if (i >= 3) throw InputError("--error: expected 3 comma-separated numbers x,y,theta");
    std::size_t used = 0;
    try {
      e[static_cast<std::size_t>(i)] = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || !std::isfinite(e[static_cast<std::size_t>(i)])) {
      throw InputError("--error: \"" + item + "\" is not a finite number");
    }
    ++i;
  }
  if (i != 3) throw InputError("--error: expected 3 comma-separated numbers x,y,theta");
  return e;
}

// ---- the solver options of step, simulate and compare ---------------------------------------

/// The solver choice on the command line: --solver and --alm-safeguard, each overriding the
/// scenario's `solver` and `alm.safeguard` when given.
struct SolverChoice {
  std::optional<std::string> solver;
  std::optional<std::string> alm_safeguard;
};

template <std::size_t N>
std::string NamesText(const std::array<const char*, N>& names) {
  std::string text;
  for (const char* name : names) text += (text.empty() ? "" : " | ") + std::string(name);
  return text;
}

void AddSolverOptions(CLI::App* sub, SolverChoice* choice) {
  sub->add_option("--solver", choice->solver, NamesText(kSolverNames) + " (default: the scenario's solver, else alm)");
  sub->add_option("--alm-safeguard", choice->alm_safeguard,
                  NamesText(kAlmSafeguardNames) +
                      ": Algorithm 1's multiplier safeguard (default: the scenario's "
                      "alm.safeguard, else none, the paper's)");
}

/// The scenario of --config with --alm-safeguard applied.
Scenario LoadScenarioWith(const std::string& config, const SolverChoice& choice) {
  Scenario scenario = LoadScenario(config);
  if (choice.alm_safeguard && !EnumFromName(*choice.alm_safeguard, kAlmSafeguardNames, &scenario.alm.safeguard))
    throw InputError("--alm-safeguard: \"" + *choice.alm_safeguard + "\" is not one of " +
                     NamesText(kAlmSafeguardNames));
  return scenario;
}

// ---- almmpc step ----------------------------------------------------------------------------

struct StepCommand {
  std::string config;
  ScheduleChoice schedule;
  double phi_rad = 0;
  std::string error;
  SolverChoice solver;
};

void RegisterStep(CLI::App& app) {
  auto cmd = std::make_shared<StepCommand>();
  CLI::App* sub = app.add_subcommand("step", "One controller step at heading phi and error x; prints JSON");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  AddScheduleOptions(sub, &cmd->schedule, true);
  sub->add_option("--phi", cmd->phi_rad, "reference heading φ_d (rad)")->required();
  sub->add_option("--error", cmd->error, "tracking error x,y,theta (use --error=-0.1,-0.2,0.2 for negatives)")
      ->required();
  AddSolverOptions(sub, &cmd->solver);
  Runners()["step"] = [cmd]() {
    const Scenario scenario = LoadScenarioWith(cmd->config, cmd->solver);
    const SolverKind solver = cmd->solver.solver ? ParseSolverKind(*cmd->solver.solver) : scenario.solver;
    const std::array<double, 3> error = ParseError(cmd->error);
    if (!std::isfinite(cmd->phi_rad)) throw InputError("--phi: must be finite");
    std::string name;
    auto schedule = MakeSchedule(scenario, cmd->schedule, &name);
    nlohmann::json j = StepReport(scenario, *schedule, solver, cmd->phi_rad, error);
    j["schedule"] = name;
    ReportOnlineLmi(*schedule, &j);
    std::cout << j.dump(2) << "\n";
    return j["status"] == "ok" ? kExitOk : kExitStepNotOk;
  };
}

// ---- almmpc simulate / compare --------------------------------------------------------------

struct SimulateCommand {
  std::string config;
  ScheduleChoice schedule;
  SolverChoice solver;
  std::optional<std::string> plant;
  std::string controller = "mpc";
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;
  std::string out_dir;
  bool no_plot = false;
  bool allow_outside_table = false;
  bool allow_failure = false;
  std::optional<double> channel_success_probability;
  std::vector<std::string> gains;
};

SimulationOptions OptionsFor(const Scenario& scenario, const std::optional<std::string>& solver,
                             const std::optional<std::string>& plant, const std::optional<std::uint64_t>& seed,
                             const std::optional<double>& duration) {
  SimulationOptions o = SimulationOptions::FromScenario(scenario);
  if (solver) o.solver = ParseSolverKind(*solver);
  if (plant) {
    if (*plant != "linear" && *plant != "kinematic" && *plant != "dynamic")
      throw InputError("--plant: must be linear, kinematic or dynamic");
    o.plant = ParsePlantKind(*plant);
  }
  if (seed) o.seed = *seed;
  if (duration) {
    if (!DurationInRange(*duration)) throw InputError(std::string("--duration: ") + kDurationRule + " s");
    o.duration_s = *duration;
  }
  return o;
}

void MakeOutDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) throw InputError("--out-dir: cannot create " + dir);
}

void RegisterSimulate(CLI::App& app) {
  auto cmd = std::make_shared<SimulateCommand>();
  CLI::App* sub = app.add_subcommand("simulate", "Closed-loop simulation; writes trace.csv, summary.json, figure.png");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  AddScheduleOptions(sub, &cmd->schedule, true);
  AddSolverOptions(sub, &cmd->solver);
  sub->add_option("--plant", cmd->plant, "linear | kinematic | dynamic (default: scenario's)");
  sub->add_option("--controller", cmd->controller,
                  "mpc | pure-pursuit | stanley | lqr (default mpc; the baselines ignore --solver)");
  sub->add_option("--seed", cmd->seed, "dropout sequence seed (default: scenario's)");
  sub->add_option("--duration", cmd->duration_s, "simulated time in s (default: scenario's)");
  sub->add_option("--out-dir", cmd->out_dir, "output directory")->required();
  sub->add_flag("--no-plot", cmd->no_plot, "skip the figure (gnuplot)");
  sub->add_flag("--allow-outside-table", cmd->allow_outside_table,
                "run with a table whose domain misses the reference (lookups clamp to its edge; counted in "
                "clamped_lookups)");
  sub->add_flag("--allow-failure", cmd->allow_failure,
                "exit 0 when the run failed (aborted, or behind the reference at the end); the default exits 6");
  // The channel apart from the design, and the baselines' gains (bench/tracking, bench/tune).
  sub->add_option("--success-probability", cmd->channel_success_probability,
                  "the channel's P(measurement arrives) in [0, 1] (1: no dropouts); the table and the controller "
                  "keep the scenario's design value");
  sub->add_option("--gain", cmd->gains, "a baseline gain NAME=VALUE (repeatable; docs/benchmark.md lists the names)");
  Runners()["simulate"] = [cmd]() {
    const Scenario scenario = LoadScenarioWith(cmd->config, cmd->solver);
    const SimulationOptions options = [&] {
      SimulationOptions o = OptionsFor(scenario, cmd->solver.solver, cmd->plant, cmd->seed, cmd->duration_s);
      o.controller = ParseControllerKind(cmd->controller);
      if (const auto& p = cmd->channel_success_probability) {
        if (!(std::isfinite(*p) && *p >= 0 && *p <= 1)) throw InputError("--success-probability: must be in [0, 1]");
        o.channel_success_probability = *p;
      }
      for (const std::string& g : cmd->gains) SetBaselineGain(g, &o.baseline_gains);
      CheckBaselineGains(o.baseline_gains);
      if (!cmd->gains.empty() && o.controller == ControllerKind::kMpc)
        throw InputError("--gain: sets a baseline's gains; the mpc's are the scenario's weights");
      return o;
    }();
    std::string name;
    const CoverageCheck coverage{!cmd->allow_outside_table, options.duration_s};
    auto schedule = MakeSchedule(scenario, cmd->schedule, &name, coverage);
    MakeOutDir(cmd->out_dir);
    const SimulationResult r = Simulate(scenario, *schedule, options);
    nlohmann::json summary = r.summary;
    summary["schedule"] = name;
    summary["scenario"] = scenario.name;
    ReportOnlineLmi(*schedule, &summary);
    WriteFileAtomically((std::filesystem::path(cmd->out_dir) / "trace.csv").string(), TraceCsv(r.trace));
    if (!cmd->no_plot) {
      summary["figures"] = PlotSimulation(
          r, cmd->out_dir,
          scenario.name + " (" + name + ", " +
              (options.controller == ControllerKind::kMpc ? std::string(SolverName(options.solver))
                                                          : std::string(ControllerName(options.controller))) +
              ")",
          scenario.vehicle.wheelbase_m);
    }
    WriteFileAtomically((std::filesystem::path(cmd->out_dir) / "summary.json").string(), summary.dump(2) + "\n");
    std::cout << summary.dump(2) << "\n";
    if (!summary["failed"].get<bool>()) return kExitOk;
    std::cerr << "almmpc: simulate: the run failed (" << summary["end"].get<std::string>() << "): "
              << (summary["aborted"].is_object()
                      ? summary["aborted"]["reason"].get<std::string>() +
                            " at t = " + std::to_string(summary["aborted"]["t_s"].get<double>()) + " s"
                      : "the vehicle did not reach the track's end or a lap within the run's duration")
              << (cmd->allow_failure ? " (--allow-failure: exit 0)" : "") << "\n";
    return cmd->allow_failure ? kExitOk : kExitRunFailed;
  };
}

struct CompareCommand {
  std::string config;
  std::string table;
  SolverChoice solver;
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;
  std::string out_dir;
  bool no_plot = false;
};

void RegisterCompare(CLI::App& app) {
  auto cmd = std::make_shared<CompareCommand>();
  CLI::App* sub = app.add_subcommand("compare", "Closed loop with the table vs LMI (19) solved online, same dropouts");
  sub->add_option("--config", cmd->config, "scenario file (JSON)")->required();
  sub->add_option("--table", cmd->table, "certified table file")->required();
  AddSolverOptions(sub, &cmd->solver);
  sub->add_option("--seed", cmd->seed, "dropout sequence seed (default: scenario's)");
  sub->add_option("--duration", cmd->duration_s, "simulated time in s (default: scenario's)");
  sub->add_option("--out-dir", cmd->out_dir, "output directory")->required();
  sub->add_flag("--no-plot", cmd->no_plot, "skip the figures (gnuplot)");
  Runners()["compare"] = [cmd]() {
    const Scenario scenario = LoadScenarioWith(cmd->config, cmd->solver);
    const SimulationOptions options =
        OptionsFor(scenario, cmd->solver.solver, std::nullopt, cmd->seed, cmd->duration_s);
    ScheduleChoice table_choice;
    table_choice.table = cmd->table;
    std::string name;
    auto table = MakeSchedule(scenario, table_choice, &name);
    auto online = MakeSchedule(scenario, ScheduleChoice{}, &name);
    MakeOutDir(cmd->out_dir);
    const Comparison c = CompareSchedules(scenario, *table, *online, options);
    nlohmann::json summary = c.summary;
    ReportOnlineLmi(*online, &summary);
    if (!cmd->no_plot) {
      summary["figures"] = PlotComparison(c, cmd->out_dir, scenario.name + ": table vs online LMI");
    }
    WriteFileAtomically((std::filesystem::path(cmd->out_dir) / "comparison.json").string(), summary.dump(2) + "\n");
    std::cout << summary.dump(2) << "\n";
    return kExitOk;
  };
}

}  // namespace

void RegisterCommands(CLI::App& app) {
  RegisterStep(app);
  RegisterSimulate(app);
  RegisterCompare(app);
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
