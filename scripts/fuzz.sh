#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang++ into build-fuzz/ and runs each for a bounded
# time, starting from its seed corpus (fuzz/corpus/<target>/, read only; new inputs go to
# build-fuzz/corpus/<target>/). Prints the executions per target; exits non-zero on a finding,
# whose input is kept in build-fuzz/findings/.
# Usage: scripts/fuzz.sh [seconds-per-target]   (default 20; env ALMMPC_JOBS: build jobs)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-20}
build="$root/build-fuzz"
jobs=${ALMMPC_JOBS:-$(nproc)}
cmake -S "$root/fuzz" -B "$build" -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$build" -j"$jobs"
export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
status=0
for target in fuzz_scenario fuzz_table fuzz_step; do
  mkdir -p "$build/corpus/$target" "$build/findings"
  log="$build/$target.log"
  if "$build/$target" -max_total_time="$seconds" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="$build/findings/$target-" -print_final_stats=1 \
      "$build/corpus/$target" "$root/fuzz/corpus/$target" >"$log" 2>&1; then
    runs=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\1 executions in \2 s/p' "$log")
    inputs=$(find "$build/corpus/$target" -type f | wc -l)
    echo "fuzz: $target: ${runs:-? executions}, corpus $inputs inputs, no finding"
  else
    status=1
    echo "fuzz: $target: FINDING (input in $build/findings/; log $log):" >&2
    grep -E "ERROR|finding|SUMMARY|runtime error|Test unit written" "$log" | head -20 >&2
  fi
done
exit $status
