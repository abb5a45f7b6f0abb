// almmpc tune — the tuning pass of bench/tune (docs/benchmark.md, "Tuning") on one scenario: the
// candidates of each controller, a candidate's closed-loop runs, the selection rule, and the copy
// of the scenario with the chosen weights. No CLI11 here: the offline tests compile this file.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "offline/scenario/scenario.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "offline/tables/table.h"
#include "online/schedule.h"
#include "sim/baselines.h"
#include "sim/simulator.h"

namespace almmpc::cli {

/// The MPC's two gains: the scales of Q1's x, y entries and of Q2 (bench/tune's names).
inline constexpr const char* kQ1PositionScale = "q1_position_scale";
inline constexpr const char* kQ2Scale = "q2_scale";

/// One candidate: its controller and its gains by name, `simulate --gain` names for the peers,
/// kQ1PositionScale and kQ2Scale for the MPC.
struct TuneCandidate {
  ControllerKind controller = ControllerKind::kMpc;
  std::vector<std::pair<std::string, double>> gains;
};

/// bench/tune's grid for `controller`, the published default first.
std::vector<TuneCandidate> TuneCandidates(ControllerKind controller);
/// "gain_per_s=4 softening_speed_mps=5": the gains without their controller's prefix.
std::string CandidateLabel(const TuneCandidate& candidate);
/// The gain named `name` of an MPC candidate (1 when absent).
double CandidateGain(const TuneCandidate& candidate, const std::string& name);

/// What a candidate did over every (plant, seed) of the pass.
struct CandidateResult {
  TuneCandidate candidate;
  /// Empty when the candidate ran; else why not (weights out of range, LMI (19) infeasible, the
  /// table not certified).
  std::string not_run;
  double mean_rms_m = 0;  ///< mean of the runs' whole-run lateral RMS (summary lateral_error_m.rms)
  int completed = 0;      ///< runs that did not fail (summary `failed` false)
  int runs = 0;
  long violations = 0;  ///< steps whose transmitted input broke a limit (summary command_violations)
};

/// Eligible: it ran, every run completed, and no run violated a limit.
bool Eligible(const CandidateResult& result);
/// The selection rule of bench/tune: among the eligible results, the lowest mean; the earliest on a
/// tie, so the default (results[0]) wins ties; results[0] when none is eligible. `results` is not
/// empty.
std::size_t PickCandidate(const std::vector<CandidateResult>& results);

/// Why results[pick] was chosen, for the pick line: by how much it beats the default, or why the
/// default was kept.
std::string PickReason(const std::vector<CandidateResult>& results, std::size_t pick);

/// The pass's runs: every plant times every seed, each for `duration_s` (unset: the scenario's).
struct TuneRuns {
  std::vector<PlantKind> plants;
  std::vector<std::uint64_t> seeds;
  std::optional<double> duration_s;
};

/// Runs `candidate` (a peer's gains, or an MPC whose weights `schedule` was solved for) in the
/// closed loop of `scenario` on every run of `runs`, each with the scenario's own settings.
CandidateResult RunCandidate(const Scenario& scenario, Schedule<double>& schedule, const TuneCandidate& candidate,
                             const TuneRuns& runs);

/// The scenario document with its weights scaled by an MPC candidate (Q1's x, y entries by
/// kQ1PositionScale, Q2 by kQ2Scale); every other key and value as it was, in its order.
nlohmann::ordered_json ScaledWeights(const nlohmann::ordered_json& scenario, const TuneCandidate& candidate);
/// The document of scenario file `source` to be written at `destination`: a relative
/// reference.file is rewritten to name the same CSV from the destination's directory (relative
/// when the two directories share their top directory, else absolute). Nothing else changes.
nlohmann::ordered_json RelocatedScenario(nlohmann::ordered_json scenario, const std::string& source,
                                         const std::string& destination);

/// Solves and certifies the table of `scenario` (as almmpc grid does with its defaults). Null, with
/// the reason in *why, when a point is infeasible (*infeasible set, when given) or the table does
/// not certify.
std::optional<Table> CertifiedTable(const Scenario& scenario, const GridOptions& grid, const CertifyOptions& certify,
                                    std::string* why, bool* infeasible = nullptr);

/// tuned-gains.json as bench/tune writes it: {"picks": {controller: {gain: value}}, "tuning_seeds"}.
nlohmann::json TunedGainsJson(const std::vector<TuneCandidate>& picks, const std::vector<std::uint64_t>& seeds);

}  // namespace almmpc::cli
