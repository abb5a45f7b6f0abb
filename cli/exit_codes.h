// almmpc — the program's exit codes, in one place. README.md ("Exit codes") lists them.
#pragma once

namespace almmpc::cli {

/// Success: the command did what it was asked, and what it reports is ok.
inline constexpr int kExitOk = 0;
/// Internal error: an exception that is not bad input (a bug, or the system failing).
inline constexpr int kExitInternalError = 1;
/// Bad input: one line on stderr naming the file, key or option and the rule; nothing written.
inline constexpr int kExitBadInput = 2;
/// An LMI (19) point, or a grid point, is not feasible (tune: of the scenario's own table, which
/// every controller's channel reads; nothing written).
inline constexpr int kExitInfeasible = 3;
/// A table is not certified between its grid points (grid, merge, certify, prove, lookup; tune: the
/// scenario's own table, nothing written).
inline constexpr int kExitNotCertified = 4;
/// `almmpc step`: the step ran but its status is not `ok` (e.g. `iteration-limit`, `lmi-failed`).
inline constexpr int kExitStepNotOk = 5;
/// `almmpc simulate`: the run failed: a stop condition ended it (`end` aborted), or its duration
/// covered the track and the vehicle did not reach the end or a lap (`end` behind). The outputs
/// are written; --allow-failure exits 0 instead.
inline constexpr int kExitRunFailed = 6;

}  // namespace almmpc::cli
