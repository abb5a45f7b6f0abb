#!/usr/bin/env bash
# Runs `almmpc grid` as N shards with GNU parallel (Debian package `parallel`), then `almmpc merge`:
# the merged table is byte-identical to the unsharded run's (docs/batch.md).
# Usage: scripts/grid-parallel.sh CONFIG OUT N [extra grid args...]
#   ALMMPC_CLI   the almmpc binary (default: build/bin/almmpc of this checkout)
#   GRID_JOBS    shards run at once (default: the number of cores); each shard runs with
#                --threads 1 unless the extra args give --threads
#   GRID_SSH     optional: a GNU parallel --sshloginfile, to spread the shards over machines that
#                see the same paths (shared file system)
# The certification options among the extra args (--method, --max-depth, --subdivisions, --interp)
# are passed to merge too, which certifies the merged table. Exit: merge's (0 certified, 4 not
# certified); 1 if a shard failed; 2 on bad arguments.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
usage="usage: scripts/grid-parallel.sh CONFIG OUT N [extra grid args...]"
[ $# -ge 3 ] || { echo "grid-parallel: $usage" >&2; exit 2; }
config=$1 out=$2 shards=$3
shift 3
extra=("$@")
cli=${ALMMPC_CLI:-$root/build/bin/almmpc}
[ -x "$cli" ] || { echo "grid-parallel: $cli is not an executable almmpc (set ALMMPC_CLI or build it)" >&2; exit 2; }
command -v parallel >/dev/null || { echo "grid-parallel: GNU parallel not found (apt-get install parallel)" >&2; exit 2; }
[ -f "$config" ] || { echo "grid-parallel: $config: no such scenario file" >&2; exit 2; }
[[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "grid-parallel: N: \"$shards\" is not a positive integer" >&2; exit 2; }
jobs=${GRID_JOBS:-$(nproc)}
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "grid-parallel: GRID_JOBS: \"$jobs\" is not a positive integer" >&2; exit 2; }

# Split the extra args: everything goes to grid; the certification options go to merge as well.
grid_args=() merge_args=()
allow_infeasible=0 threads_given=0
for ((k = 0; k < ${#extra[@]}; ++k)); do
  a=${extra[k]}
  case $a in
    --refine) echo "grid-parallel: --refine cannot be sharded (refine on one machine, or give --phi-points)" >&2; exit 2 ;;
    --shard | --shard=* | --out | --out=* | --config | --config=*)
      echo "grid-parallel: $a is set by the recipe" >&2; exit 2 ;;
    --allow-infeasible) allow_infeasible=1 grid_args+=("$a") ;;
    --threads=*) threads_given=1 grid_args+=("$a") ;;
    --threads) threads_given=1 grid_args+=("$a" "${extra[k + 1]:-}") k=$((k + 1)) ;;
    --method=* | --max-depth=* | --subdivisions=* | --interp=*) grid_args+=("$a") merge_args+=("$a") ;;
    --method | --max-depth | --subdivisions | --interp)
      [ $((k + 1)) -lt ${#extra[@]} ] || { echo "grid-parallel: $a needs a value" >&2; exit 2; }
      grid_args+=("$a" "${extra[k + 1]}") merge_args+=("$a" "${extra[k + 1]}") k=$((k + 1)) ;;
    *) grid_args+=("$a") ;;
  esac
done
[ "$threads_given" = 1 ] || grid_args+=(--threads 1)

work=$(mktemp -d "${TMPDIR:-/tmp}/almmpc-grid-parallel.XXXXXX")
trap 'rm -rf "$work"' EXIT

# A shard that finds infeasible points exits 3; with --allow-infeasible it has written its file.
halt=(--halt soon,fail=1)
[ "$allow_infeasible" = 0 ] || halt=()
ssh=()
[ -z "${GRID_SSH:-}" ] || ssh=(--sshloginfile "$GRID_SSH")
echo "grid-parallel: $shards shards of $config, $jobs at a time" >&2
rc=0
seq 0 $((shards - 1)) | parallel -q -j "$jobs" "${halt[@]}" "${ssh[@]}" --joblog "$work/joblog" \
  "$cli" grid --config "$config" --out "$work/shard-{}.json" --shard "{}/$shards" "${grid_args[@]}" || rc=$?
# Every shard must have exited 0 (or 3 with --allow-infeasible) and written its file.
bad=$(awk -v ok3="$allow_infeasible" 'NR > 1 && ($8 != 0 || !($7 == 0 || (ok3 == 1 && $7 == 3))) { n++ } END { print n + 0 }' "$work/joblog")
for ((i = 0; i < shards; ++i)); do [ -f "$work/shard-$i.json" ] || bad=$((bad + 1)); done
if [ "$rc" != 0 ] && [ "$allow_infeasible" = 0 ] || [ "$bad" != 0 ]; then
  echo "grid-parallel: $bad of $shards shards failed (GNU parallel exit $rc); nothing merged" >&2
  exit 1
fi
files=()
for ((i = 0; i < shards; ++i)); do files+=("$work/shard-$i.json"); done
rc=0
"$cli" merge "${files[@]}" --out "$out" "${merge_args[@]}" || rc=$?
exit "$rc"
