#!/usr/bin/env bash
#SBATCH --job-name=almmpc-grid
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=almmpc-grid-%A_%a.out
# almmpc grid as a Slurm job array: task i of N runs `almmpc grid --shard i/N`, and a merge job,
# dependent on the whole array (afterok), runs `almmpc merge` into the final table (docs/batch.md).
# The #SBATCH lines are defaults; `submit` overrides --array with N.
#
#   On the login node (paths on a file system the nodes share; the directory must exist):
#     scripts/grid-slurm.sh submit CONFIG OUT N [extra grid args...]
#   which runs, for you:
#     sbatch --array=0-(N-1) scripts/grid-slurm.sh task  CONFIG SHARD_DIR N [extra...]
#     sbatch --dependency=afterok:ARRAY_JOB scripts/grid-slurm.sh merge OUT SHARD_DIR N [extra...]
#   Without the submit step (a hand-written array), run the merge when the array is done:
#     almmpc merge SHARD_DIR/shard-*.json --out OUT [the certification options given to grid]
#
#   ALMMPC_CLI  the almmpc binary on the nodes (default: build/bin/almmpc of this checkout)
# Exit codes are almmpc's (grid: 0, 3 infeasible; merge: 0 certified, 4 not certified); 2 on bad
# arguments. Slurm is not available on the development machine: tests/batch/run.sh checks this
# script with `bash -n` and runs its task and merge modes locally with SLURM_ARRAY_TASK_ID set and a
# stub sbatch.
set -euo pipefail
usage="usage: grid-slurm.sh submit CONFIG OUT N [extra grid args...] | task CONFIG SHARD_DIR N [extra...] | merge OUT SHARD_DIR N [extra...]"
[ $# -ge 4 ] || { echo "grid-slurm: $usage" >&2; exit 2; }
mode=$1 shards=$4
[[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "grid-slurm: N: \"$shards\" is not a positive integer" >&2; exit 2; }

# Under sbatch this file is a copy in Slurm's spool: the checkout comes from ALMMPC_ROOT (set by submit).
root=${ALMMPC_ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
cli=${ALMMPC_CLI:-$root/build/bin/almmpc}

# The certification options among the extra args, which merge needs as grid had them.
certify_args() {
  local -a out=()
  while [ $# -gt 0 ]; do
    case $1 in
      --method=* | --max-depth=* | --subdivisions=* | --interp=*) out+=("$1") ;;
      --method | --max-depth | --subdivisions | --interp) out+=("$1" "${2:-}") && shift ;;
    esac
    shift
  done
  [ ${#out[@]} -eq 0 ] || printf '%s\n' "${out[@]}"
}

case $mode in
  submit)
    config=$(realpath "$2") out=$(realpath -m "$3")
    shift 4
    command -v sbatch >/dev/null || { echo "grid-slurm: sbatch not found (submit on a Slurm login node)" >&2; exit 2; }
    [ -x "$cli" ] || { echo "grid-slurm: $cli is not an executable almmpc (set ALMMPC_CLI)" >&2; exit 2; }
    for a in "$@"; do
      case $a in --refine | --shard* | --out* | --config*)
        echo "grid-slurm: $a cannot be given to a sharded grid" >&2; exit 2 ;;
      esac
    done
    shard_dir="$out.shards"
    mkdir -p "$shard_dir"
    export ALMMPC_ROOT=$root ALMMPC_CLI=$(realpath "$cli")
    array=$(sbatch --parsable --export=ALL --array=0-$((shards - 1)) --output="$shard_dir/grid-%A_%a.out" \
      "$root/scripts/grid-slurm.sh" task "$config" "$shard_dir" "$shards" "$@")
    array=${array%%;*}
    merge=$(sbatch --parsable --export=ALL --job-name=almmpc-merge --dependency="afterok:$array" --array=0 \
      --output="$shard_dir/merge-%A.out" "$root/scripts/grid-slurm.sh" merge "$out" "$shard_dir" "$shards" "$@")
    echo "grid-slurm: array job ${array} ($shards shards into $shard_dir), merge job ${merge%%;*} into $out"
    ;;
  task)
    config=$2 shard_dir=$3
    shift 4
    task=${SLURM_ARRAY_TASK_ID:?grid-slurm: task runs inside a Slurm array (SLURM_ARRAY_TASK_ID is not set)}
    if [ -n "${SLURM_ARRAY_TASK_COUNT:-}" ] && [ "$SLURM_ARRAY_TASK_COUNT" != "$shards" ]; then
      echo "grid-slurm: the array has $SLURM_ARRAY_TASK_COUNT tasks but N is $shards (use --array=0-$((shards - 1)))" >&2
      exit 2
    fi
    threads=()
    [[ " $* " == *" --threads"* ]] || threads=(--threads "${SLURM_CPUS_PER_TASK:-1}")
    exec "$cli" grid --config "$config" --out "$shard_dir/shard-$task.json" --shard "$task/$shards" "${threads[@]}" "$@"
    ;;
  merge)
    out=$2 shard_dir=$3
    shift 4
    files=()
    for ((i = 0; i < shards; ++i)); do
      [ -f "$shard_dir/shard-$i.json" ] || { echo "grid-slurm: $shard_dir/shard-$i.json is missing" >&2; exit 1; }
      files+=("$shard_dir/shard-$i.json")
    done
    mapfile -t certify < <(certify_args "$@")
    exec "$cli" merge "${files[@]}" --out "$out" "${certify[@]}"
    ;;
  *) echo "grid-slurm: $usage" >&2; exit 2 ;;
esac
