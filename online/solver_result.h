// almmpc — the result every min-max solver returns (one interface for alm, exact, structured,
// nominal).
#pragma once

#include <array>
#include <cstdint>

#include "online/active_set_qp.h"
#include "online/enum_names.h"
#include "online/input_limits.h"
#include "online/prediction.h"

namespace almmpc {

/// Which solver of the min-max problem (27) to run.
enum class SolverKind : std::uint8_t {
  kAlm = 0,         ///< Algorithm 1, faithful mode (docs/design.md §7).
  kExact = 1,       ///< min over λ of L(λ), (30)/(37), to ~1e-12 relative in λ.
  kStructured = 2,  ///< uncertainty Y = FÛ, ‖Û‖ ≤ g‖U‖, exact.
  kNominal = 3,     ///< expectation over γ only, no Y.
  kNewton = 4,      ///< the exact λ* of kExact by a safeguarded Newton iteration (newton_solver.h).
};

/// The names used in configuration files and JSON output, by SolverKind.
inline constexpr std::array<const char*, 5> kSolverNames{"alm", "exact", "structured", "nominal", "newton"};
static_assert(NamesEveryValue(kSolverNames, SolverKind::kNewton));
inline const char* SolverName(SolverKind kind) { return EnumName(kind, kSolverNames, "unknown"); }

enum class SolverStatus : std::uint8_t {
  kOk = 0,                  ///< converged: interior λ* (exact, structured), stopped on η (alm), solved (nominal).
  kZeroState = 1,           ///< x = 0: U = 0, cost 0, every λ is optimal (λ reported as λ_low).
  kLambdaAtInfinity = 2,    ///< inf of L(λ) is its limit λ → ∞: U* = 0, cost ‖Φx‖²_{Q_w}.
  kLambdaAtLowerBound = 3,  ///< inf of L(λ) at λ → λ_low⁺ (trust-region hard case): smallest λ probed.
  kMaxIterations = 4,       ///< alm: stopped on h = H, not on η.
  kInvalidProblem = 5,      ///< the Prediction is not valid or the state is not finite: U = 0.
  kSingular = 6,            ///< a system matrix was not positive definite: U = 0.
  kNonFinite = 7,           ///< the result overflowed (e.g. ‖x‖ ~ 1e300): U and cost may be unusable.
  kLimitsFailed = 8,        ///< the constrained QP of the input limits failed (active_set_qp.h): U = 0.
};

/// The name of a solver status, as `almmpc step` prints it.
inline constexpr std::array<const char*, 9> kSolverStatusNames{
    "ok",       "zero-state", "lambda-at-infinity", "lambda-at-lower-bound", "max-iterations", "invalid-problem",
    "singular", "non-finite", "limits-failed"};
static_assert(NamesEveryValue(kSolverStatusNames, SolverStatus::kLimitsFailed));
inline const char* SolverStatusName(SolverStatus status) { return EnumName(status, kSolverStatusNames); }

/// True if the result's U may be applied: the solver's answer (possibly at a limit of λ), or
/// alm's last iterate at h = H (kMaxIterations; the step then reports StepStatus::kIterationLimit).
inline bool IsUsable(SolverStatus status) {
  return status == SolverStatus::kOk || status == SolverStatus::kZeroState ||
         status == SolverStatus::kLambdaAtInfinity || status == SolverStatus::kLambdaAtLowerBound ||
         status == SolverStatus::kMaxIterations;
}

/// The common result of SolveAlm, SolveExact, SolveStructured and SolveNominal.
template <int P, typename Scalar>
struct SolverResult {
  StackedInput<P, Scalar> U = StackedInput<P, Scalar>::Zero();  ///< optimal input sequence (2P×1).
  InputVector<Scalar> u = InputVector<Scalar>::Zero();          ///< first block of U, the applied input.
  /// The multiplier λ of U. exact/structured: λ*; at kLambdaAtInfinity the largest λ probed (λ* = +∞);
  /// alm: λ_h of the last iterate; nominal: 0 (no multiplier).
  Scalar lambda{0};
  /// Robust expected cost: exact/structured: min_λ L(λ) + (1−γ̄)‖Φx‖²_{Q_w} (= max_Y E{J} at U);
  /// alm: L_h of (37) + (1−γ̄)‖Φx‖²_{Q_w} (its own estimate, not the worst case at U);
  /// nominal: E{J} with Y = 0.
  Scalar cost{0};
  int iterations{0};  ///< alm: h at the stop; exact/structured/newton: evaluations of L(λ); nominal: 1.
  SolverStatus status{SolverStatus::kInvalidProblem};
  bool clamped{false};            ///< alm: a safeguard changed λ or the (36) regulariser (see alm_solver.h).
  std::uint8_t limits_active{0};  ///< LimitFlag bits of the input limits U meets with equality.
};

}  // namespace almmpc
