#!/usr/bin/env bash
# The long, randomised fuzz run (not part of the test command; run it before resolving an issue):
# each libFuzzer target for a time budget with a random seed, from its committed seed corpus and
# the work corpus that earlier long runs left in build-fuzz/corpus/<target>/. A finding's input is
# kept in build-fuzz/findings/; copy it to fuzz/regressions/<target>/ once it is fixed.
# Usage: scripts/fuzz-long.sh [seconds-per-target]   (default 600; env ALMMPC_JOBS: build jobs)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=scripts/fuzz-common.sh
source "$root/scripts/fuzz-common.sh"
seconds=${1:-600}
fuzz_build
status=0
for target in "${FUZZ_TARGETS[@]}"; do
  fuzz_replay_regressions "$target" || status=1
  fuzz_run "$target" -max_total_time="$seconds" -rss_limit_mb=2048 || status=1
done
exit $status
