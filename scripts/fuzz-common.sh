# Shared by scripts/fuzz.sh and scripts/fuzz-long.sh (sourced; needs $root).
FUZZ_BUILD="$root/build-fuzz"
FUZZ_TARGETS=(fuzz_scenario fuzz_table fuzz_step)
export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

fuzz_build() {
  cmake -S "$root/fuzz" -B "$FUZZ_BUILD" -DCMAKE_CXX_COMPILER=clang++ >/dev/null
  cmake --build "$FUZZ_BUILD" -j"${ALMMPC_JOBS:-$(nproc)}"
}

# Runs every input of fuzz/regressions/<target>/ once (libFuzzer's file mode).
fuzz_replay_regressions() {
  local target=$1 dir="$root/fuzz/regressions/$1" log="$FUZZ_BUILD/$1-regressions.log"
  [ -d "$dir" ] || return 0
  local inputs=("$dir"/*)
  [ -e "${inputs[0]}" ] || return 0
  if "$FUZZ_BUILD/$target" -runs=1 "${inputs[@]}" >"$log" 2>&1; then
    echo "fuzz: $target: ${#inputs[@]} regression inputs pass"
  else
    echo "fuzz: $target: a REGRESSION input fails (log $log):" >&2
    grep -E "ERROR|finding|SUMMARY|runtime error|Running:" "$log" | tail -20 >&2
    return 1
  fi
}

# Fuzzes one target from fuzz/corpus/<target>/ into build-fuzz/corpus/<target>/; extra libFuzzer
# flags (the seed, the budget, the memory limit) follow the target's name.
fuzz_run() {
  local target=$1
  shift
  mkdir -p "$FUZZ_BUILD/corpus/$target" "$FUZZ_BUILD/findings"
  local log="$FUZZ_BUILD/$target.log"
  if "$FUZZ_BUILD/$target" "$@" -max_len=8192 -timeout=10 \
      -artifact_prefix="$FUZZ_BUILD/findings/$target-" -print_final_stats=1 \
      "$FUZZ_BUILD/corpus/$target" "$root/fuzz/corpus/$target" >"$log" 2>&1; then
    local done_line inputs digest
    done_line=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\1 executions in \2 s/p' "$log")
    inputs=$(find "$FUZZ_BUILD/corpus/$target" -type f | wc -l)
    # libFuzzer names each kept input by the SHA-1 of its bytes: the sorted names digest the corpus.
    digest=$(find "$FUZZ_BUILD/corpus/$target" -type f -printf '%f\n' | LC_ALL=C sort | sha1sum | cut -c1-12)
    echo "fuzz: $target ($*): ${done_line:-? executions}, corpus $inputs inputs (digest $digest), no finding"
  else
    echo "fuzz: $target: FINDING (input in $FUZZ_BUILD/findings/; log $log):" >&2
    grep -E "ERROR|finding|SUMMARY|runtime error|Test unit written" "$log" | head -20 >&2
    return 1
  fi
}
