#include "cli/tune.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "offline/scenario/input_error.h"

namespace almmpc::cli {
namespace {

// Every pair of a × b, as the candidates of one controller; the first of each is its default.
std::vector<TuneCandidate> Product(ControllerKind controller, const std::string& name_a, const std::vector<double>& a,
                                   const std::string& name_b, const std::vector<double>& b) {
  std::vector<TuneCandidate> out;
  for (double x : a)
    for (double y : b) out.push_back({controller, {{name_a, x}, {name_b, y}}});
  return out;
}

// The weights' scales of the MPC and the LQR: the same grid around their common default (1, 1),
// which goes first.
std::vector<TuneCandidate> Scales(ControllerKind controller, const std::string& position, const std::string& input) {
  std::vector<TuneCandidate> grid = Product(controller, position, {0.3, 1.0, 3.0, 10.0}, input, {0.3, 1.0, 3.0});
  std::vector<TuneCandidate> out{{controller, {{position, 1.0}, {input, 1.0}}}};
  for (const TuneCandidate& c : grid)
    if (c.gains[0].second != 1.0 || c.gains[1].second != 1.0) out.push_back(c);
  return out;
}

// The path of `target` (absolute, normal) as written from directory `from` (the same): relative
// when the two share their top directory (configs/paths/x.csv from configs/tuned), else absolute,
// so that a copy in /tmp does not name the CSV by a climb to the root.
std::string PathFrom(const std::filesystem::path& target, const std::filesystem::path& from) {
  auto t = target.begin(), f = from.begin();
  const bool share_top =
      t != target.end() && f != from.end() && *t == *f && ++t != target.end() && ++f != from.end() && *t == *f;
  const std::filesystem::path relative = target.lexically_relative(from);
  return share_top && !relative.empty() ? relative.generic_string() : target.generic_string();
}

}  // namespace

std::vector<TuneCandidate> TuneCandidates(ControllerKind controller) {
  switch (controller) {
    case ControllerKind::kPurePursuit:
      return Product(controller, "pure-pursuit.lookahead_ratio_s", {2.4, 1.2, 0.6, 0.3, 0.15},
                     "pure-pursuit.lookahead_min_m", {4.35, 2.0, 1.0});
    case ControllerKind::kStanley:
      return Product(controller, "stanley.gain_per_s", {0.5, 1.0, 2.0, 4.0, 8.0}, "stanley.softening_speed_mps",
                     {1.0, 5.0});
    case ControllerKind::kLqr:
      return Scales(controller, "lqr.position_weight_scale", "lqr.input_weight_scale");
    case ControllerKind::kMpc:
      break;
  }
  return Scales(controller, kQ1PositionScale, kQ2Scale);
}

std::string CandidateLabel(const TuneCandidate& candidate) {
  std::vector<std::pair<std::string, double>> gains = candidate.gains;
  std::sort(gains.begin(), gains.end());
  std::ostringstream text;
  for (const auto& [name, value] : gains)
    text << (text.tellp() > 0 ? " " : "") << name.substr(name.find('.') + 1) << "=" << value;
  return text.str();
}

double CandidateGain(const TuneCandidate& candidate, const std::string& name) {
  for (const auto& [gain, value] : candidate.gains)
    if (gain == name) return value;
  return 1.0;
}

bool Eligible(const CandidateResult& result) {
  return result.not_run.empty() && result.runs > 0 && result.completed == result.runs && result.violations == 0;
}

std::size_t PickCandidate(const std::vector<CandidateResult>& results) {
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < results.size(); ++i) {
    if (Eligible(results[i]) && (!best || results[i].mean_rms_m < results[*best].mean_rms_m)) best = i;
  }
  return best.value_or(0);
}

std::string PickReason(const std::vector<CandidateResult>& results, std::size_t pick) {
  const CandidateResult& chosen = results[pick];
  const CandidateResult& base = results.front();
  std::ostringstream text;
  text.precision(4);
  text << std::fixed;
  if (pick == 0) {
    if (!Eligible(base)) return "default kept: no candidate completed every run without a violation";
    text << "default kept: no eligible candidate beats its mean " << base.mean_rms_m << " m";
    return text.str();
  }
  text << "mean " << chosen.mean_rms_m << " m against the default's " << base.mean_rms_m << " m (";
  if (!Eligible(base)) {
    text << "the default is not eligible: " << base.completed << "/" << base.runs << " completed, " << base.violations
         << " violations)";
  } else {
    text.precision(1);
    text << 100 * (chosen.mean_rms_m / base.mean_rms_m - 1) << " %)";
  }
  return text.str();
}

CandidateResult RunCandidate(const Scenario& scenario, Schedule<double>& schedule, const TuneCandidate& candidate,
                             const TuneRuns& runs) {
  CandidateResult result;
  result.candidate = candidate;
  SimulationOptions options = SimulationOptions::FromScenario(scenario);
  options.controller = candidate.controller;
  options.time_steps = false;
  if (runs.duration_s) options.duration_s = *runs.duration_s;
  if (candidate.controller != ControllerKind::kMpc) {
    for (const auto& [name, value] : candidate.gains) {
      std::ostringstream assignment;
      assignment.precision(17);
      assignment << name << "=" << value;
      SetBaselineGain(assignment.str(), &options.baseline_gains);
    }
  }
  double rms_sum = 0;
  for (PlantKind plant : runs.plants) {
    for (std::uint64_t seed : runs.seeds) {
      options.plant = plant;
      options.seed = seed;
      const nlohmann::json summary = Simulate(scenario, schedule, options).summary;
      rms_sum += summary["lateral_error_m"]["rms"].get<double>();
      result.completed += summary["failed"].get<bool>() ? 0 : 1;
      result.violations += summary["command_violations"].get<long>();
      ++result.runs;
    }
  }
  result.mean_rms_m = result.runs > 0 ? rms_sum / result.runs : 0;
  return result;
}

nlohmann::ordered_json ScaledWeights(const nlohmann::ordered_json& scenario, const TuneCandidate& candidate) {
  nlohmann::ordered_json out = scenario;
  const double position = CandidateGain(candidate, kQ1PositionScale), input = CandidateGain(candidate, kQ2Scale);
  nlohmann::ordered_json& weights = out.at("weights");
  // A scale of 1 leaves the number as written (1.0 stays 1.0).
  for (int i : {0, 1})
    if (position != 1.0) weights.at("Q1").at(i) = position * weights.at("Q1").at(i).get<double>();
  if (input != 1.0)
    for (auto& w : weights.at("Q2")) w = input * w.get<double>();
  return out;
}

nlohmann::ordered_json RelocatedScenario(nlohmann::ordered_json scenario, const std::string& source,
                                         const std::string& destination) {
  auto reference = scenario.find("reference");
  if (reference == scenario.end() || !reference->is_object()) return scenario;
  auto file = reference->find("file");
  if (file == reference->end() || !file->is_string()) return scenario;
  const std::filesystem::path csv(file->get<std::string>());
  if (csv.is_absolute()) return scenario;
  // The loader resolves the file from the scenario's directory (offline/scenario/scenario.cpp).
  const std::filesystem::path from = std::filesystem::absolute(source).parent_path();
  const std::filesystem::path to = std::filesystem::absolute(destination).parent_path();
  if (from.lexically_normal() == to.lexically_normal()) return scenario;
  *file = PathFrom((from / csv).lexically_normal(), to.lexically_normal());
  return scenario;
}

std::optional<Table> CertifiedTable(const Scenario& scenario, const GridOptions& grid, const CertifyOptions& certify,
                                    std::string* why, bool* infeasible) {
  Table table = SolveGrid(scenario, grid);
  const auto failed = std::count_if(table.points.begin(), table.points.end(),
                                    [](const TablePoint& p) { return p.status != LmiStatus::kFeasible; });
  if (infeasible) *infeasible = failed > 0;
  if (failed > 0) {
    *why = "LMI (19) infeasible at " + std::to_string(failed) + " of " + std::to_string(table.points.size()) +
           " grid points";
    return std::nullopt;
  }
  table.certification = CertifyTable(table, certify);
  if (!table.certification->certified) {
    std::ostringstream text;
    text << "table not certified (worst max_eig " << table.certification->worst_max_eig << ")";
    *why = text.str();
    return std::nullopt;
  }
  return table;
}

nlohmann::json TunedGainsJson(const std::vector<TuneCandidate>& picks, const std::vector<std::uint64_t>& seeds) {
  nlohmann::json out = {{"picks", nlohmann::json::object()}, {"tuning_seeds", seeds}};
  for (const TuneCandidate& pick : picks) {
    nlohmann::json& gains = out["picks"][ControllerName(pick.controller)];
    gains = nlohmann::json::object();
    for (const auto& [name, value] : pick.gains) gains[name] = value;
  }
  return out;
}

}  // namespace almmpc::cli
