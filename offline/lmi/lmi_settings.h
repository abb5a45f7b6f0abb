// almmpc — the vocabulary of LMI (19) that a scenario names: Lemma 1's multiplier, the
// objective, the certification margin. Plain data, no functions: the scenario (which reads
// them) and the LMI layer (which solves with them) both include it; the names and their parsing
// are the scenario's (offline/scenario/scenario.h).
#pragma once

namespace almmpc {

/// Lemma 1's multiplier M: `identity` is the paper's M = I; `scalar` makes M = mI with m a
/// decision variable (docs/design.md §4), which extends feasibility to large steering angles.
enum class Multiplier { kIdentity, kScalar };
/// What LMI (19) is solved for (docs/design.md §4, "Objectives").
enum class LmiObjective { kAnalyticCenter, kMaxMargin, kMinAlpha };

struct LmiSettings {
  LmiObjective objective = LmiObjective::kAnalyticCenter;
  Multiplier multiplier = Multiplier::kIdentity;
  /// Certification margin: a solution is `feasible` only when λ_max(M(x)) ≤ −margin.
  double margin = 1e-9;
};

}  // namespace almmpc
