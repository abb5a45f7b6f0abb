#!/usr/bin/env bash
# Batch check (ctest batch/grid_parallel_and_slurm): the GNU parallel recipe
# (scripts/grid-parallel.sh) over local processes, and the Slurm script's task and merge modes run
# locally (SLURM_ARRAY_TASK_ID set, a stub sbatch for submit), must give a merged table
# byte-identical (cmp) to the unsharded `almmpc grid` on the same options. Small real configs: the
# car loop reduced (20 points) and Example 1 gridded with 24 headings (3 chunks of 8).
# Usage: run.sh ALMMPC_CLI SOURCE_DIR WORK_DIR
set -euo pipefail
cli=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
export ALMMPC_CLI=$cli
passed=0 failed=0
pass() { echo "ok: $*"; passed=$((passed + 1)); }
fail() { echo "FAILED: $*"; failed=$((failed + 1)); }

for script in grid-slurm.sh grid-parallel.sh; do
  if bash -n "$src/scripts/$script"; then pass "bash -n scripts/$script"; else fail "bash -n scripts/$script"; fi
done

# same NAME A B: the two tables must be the same bytes.
same() {
  if cmp "$2" "$3"; then pass "$1: merged table is byte-identical to the unsharded one"; else fail "$1: tables differ"; fi
}

# case NAME SHARDS CONFIG [grid args...]
check_case() {
  local name=$1 shards=$2 config=$src/configs/$3
  shift 3
  local dir=$work/$name
  mkdir -p "$dir"
  "$cli" grid --config "$config" --out "$dir/unsharded.json" --threads 2 "$@" >/dev/null
  # GNU parallel over local processes.
  if GRID_JOBS=2 bash "$src/scripts/grid-parallel.sh" "$config" "$dir/parallel.json" "$shards" "$@" >/dev/null; then
    same "$name, grid-parallel.sh with $shards shards" "$dir/unsharded.json" "$dir/parallel.json"
  else
    fail "$name: grid-parallel.sh exited non-zero"
  fi
  # The Slurm script: each array task by hand, then its merge step.
  mkdir -p "$dir/slurm"
  local i ok=1
  for ((i = 0; i < shards; ++i)); do
    SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_COUNT=$shards bash "$src/scripts/grid-slurm.sh" task "$config" \
      "$dir/slurm" "$shards" "$@" 2>/dev/null || ok=0
  done
  if [ "$ok" = 1 ] && bash "$src/scripts/grid-slurm.sh" merge "$dir/slurm.json" "$dir/slurm" "$shards" "$@" >/dev/null; then
    same "$name, grid-slurm.sh task x $shards + merge" "$dir/unsharded.json" "$dir/slurm.json"
  else
    fail "$name: grid-slurm.sh task or merge exited non-zero"
  fi
}

check_case car-loop-reduced 3 car-loop.json --heading reduced
check_case example1-gridded-24 3 example1-circle.json --heading gridded --phi-points 24

# The checks can fail: a merge with a shard missing, and a shard that fails, must not produce a table.
dir=$work/car-loop-reduced
rm "$dir/slurm/shard-2.json"
if bash "$src/scripts/grid-slurm.sh" merge "$dir/missing.json" "$dir/slurm" 3 2>/dev/null || [ -e "$dir/missing.json" ]; then
  fail "grid-slurm.sh merge with a missing shard succeeded"
else
  pass "grid-slurm.sh merge with a missing shard fails"
fi
if "$cli" merge "$dir/slurm/shard-0.json" "$dir/slurm/shard-1.json" --out "$dir/missing.json" 2>/dev/null ||
  [ -e "$dir/missing.json" ]; then
  fail "almmpc merge of 2 of 3 shards succeeded"
else
  pass "almmpc merge of 2 of 3 shards fails"
fi
if bash "$src/scripts/grid-parallel.sh" "$src/configs/example1-circle.json" "$dir/bad.json" 2 --heading gridded \
  --phi-points 1 2>/dev/null || [ -e "$dir/bad.json" ]; then
  fail "grid-parallel.sh with failing shards succeeded"
else
  pass "grid-parallel.sh with failing shards fails and writes nothing"
fi
if ! cmp -s "$work/car-loop-reduced/unsharded.json" "$work/example1-gridded-24/unsharded.json"; then
  pass "cmp tells two different tables apart"
else
  fail "cmp found two different tables identical"
fi

# The Slurm submit mode against a stub sbatch: the array is 0..N-1 and the merge depends on it.
stub=$work/stub
mkdir -p "$stub"
cat >"$stub/sbatch" <<'EOF'
#!/usr/bin/env bash
echo "$*" >>"$SBATCH_LOG"
echo "$((1000 + $(wc -l <"$SBATCH_LOG")))"
EOF
chmod +x "$stub/sbatch"
export SBATCH_LOG=$work/sbatch.log
: >"$SBATCH_LOG"
PATH=$stub:$PATH bash "$src/scripts/grid-slurm.sh" submit "$src/configs/car-loop.json" "$work/submit/table.json" 5 \
  --heading reduced >/dev/null
if grep -q -- "--array=0-4 .*grid-slurm.sh task .*car-loop.json .*/submit/table.json.shards 5 --heading reduced" \
  "$SBATCH_LOG" && grep -q -- "--dependency=afterok:1001 .*grid-slurm.sh merge .*/submit/table.json .* 5 --heading reduced" \
  "$SBATCH_LOG"; then
  pass "grid-slurm.sh submit: an array of 5 tasks and a merge after it"
else
  fail "grid-slurm.sh submit: sbatch calls were: $(cat "$SBATCH_LOG")"
fi

echo "batch: $passed passed, $failed failed"
[ "$failed" = 0 ]
