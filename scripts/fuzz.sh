#!/usr/bin/env bash
# The seeded fuzz run of the test command: builds the libFuzzer targets of fuzz/ with
# clang++ into build-fuzz/, replays every past finding (fuzz/regressions/<target>/, each input run
# once; a regression must pass), then fuzzes each target from its committed seed corpus
# (fuzz/corpus/<target>/, read only) with a fixed seed and a fixed number of executions, into a
# work corpus that is emptied first. Two runs on the same commit start from the same corpus and
# seed and make the same number of executions; fuzz_step then usually keeps the same corpus (one run
# in six measured on one build did not), fuzz_table and fuzz_scenario less often
# (docs/reliability.md). Each run prints its corpus's digest.
# Exits non-zero on a finding, whose input is kept in build-fuzz/findings/.
# Usage: scripts/fuzz.sh   (env ALMMPC_FUZZ_SEED, default 1; ALMMPC_FUZZ_RUNS_SCALE, a factor on
# the executions per target, default 1; ALMMPC_JOBS: build jobs). For a longer, randomised,
# time-bounded run (before resolving an issue): scripts/fuzz-long.sh.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=scripts/fuzz-common.sh
source "$root/scripts/fuzz-common.sh"
seed=${ALMMPC_FUZZ_SEED:-1}
scale=${ALMMPC_FUZZ_RUNS_SCALE:-1}
# Executions per target: about 20 s each on the reference machine (docs/reliability.md).
declare -A runs=([fuzz_scenario]=200000 [fuzz_table]=60000 [fuzz_step]=100000)
fuzz_build
status=0
for target in "${FUZZ_TARGETS[@]}"; do
  fuzz_replay_regressions "$target" || status=1
done
for target in "${FUZZ_TARGETS[@]}"; do
  rm -rf "$FUZZ_BUILD/corpus/$target"
  # Towards reproducible (docs/reliability.md): no comparison-guided mutations (-use_cmp=0: the values
  # that the instrumented comparisons record differ from run to run) and no rereading of the work
  # corpus every second (-reload=0: when it falls decides whether an extra input runs).
  fuzz_run "$target" -seed="$seed" -runs=$((runs[$target] * scale)) -use_cmp=0 -reload=0 -rss_limit_mb=2048 || status=1
done
exit $status
