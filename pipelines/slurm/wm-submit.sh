#!/usr/bin/env bash
# wm-submit.sh WORK [--array LIST] [--merge-after any|ok] [SBATCH OPTIONS...] — submit the shards
# of a job folder as one Slurm job array, and the merge as a job that depends on it
# (docs/cluster.md). Prints "ARRAY_JOB_ID MERGE_JOB_ID" on stdout.
#
#   wm-submit.sh job --partition=cpu --cpus-per-task=4 --time=01:00:00
#   wm-submit.sh job --array=3,17          # resubmit the failed shards (WORK/failed-shards.txt)
#
# --array: the tasks (default: every shard, 0 to count-1); a "%N" suffix limits how many run at
#   once. --merge-after any (default): the merge runs whatever the tasks' exit (afterany) and
#   lists failed shards; ok: only when every task succeeded (afterok; if one fails the merge job
#   never starts: cancel it). Other options go to both sbatch calls (partition, account, time,
#   cpus-per-task, mem...). Task logs: WORK/logs/ARRAYID_TASK.out; merge log: WORK/logs/merge-ID.out.
# Exit: 0 submitted, 2 usage (or a key file readable by others, or more shards than the cluster's
#   MaxArraySize allows), 5 sbatch failed.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

main() {
  [[ $# -ge 1 ]] || die 2 "usage: wm-submit.sh WORK [--array LIST] [--merge-after any|ok] [sbatch options]"
  local work=$1 array="" after=any sbatch_opts=()
  shift
  while (($#)); do
    case $1 in
      --array=*) array=${1#--array=} ;;
      --array|-a) array=${2:?--array needs a value}; shift ;;
      --merge-after=*) after=${1#--merge-after=} ;;
      --merge-after) after=${2:?--merge-after needs a value}; shift ;;
      *) sbatch_opts+=("$1") ;;
    esac
    shift
  done
  [[ $after == any || $after == ok ]] || die 2 "--merge-after must be any or ok"
  command -v sbatch >/dev/null || die 2 "sbatch not found: run on a Slurm submit host, or use run-local.sh"
  load_job "$work"
  [[ -n $array ]] || array=0-$((SHARDS - 1))
  check_array_size "$array"
  mkdir -p "$WORK/logs"
  local job merge
  job=$(sbatch --parsable --array="$array" --job-name="wm-$STEP" --output="$WORK/logs/%A_%a.out" \
          ${sbatch_opts[@]+"${sbatch_opts[@]}"} "$WM_SLURM_DIR/wm-array.sbatch" "$WORK") || die 5 "sbatch of the array failed"
  job=${job%%;*}
  merge=$(sbatch --parsable --dependency="after$after:$job" --job-name="wm-merge" --output="$WORK/logs/merge-%j.out" \
            ${sbatch_opts[@]+"${sbatch_opts[@]}"} --wrap="$(printf '%q %q' "$WM_SLURM_DIR/wm-merge.sh" "$WORK")") ||
    die 5 "sbatch of the merge failed (the array $job is submitted: merge later with wm-merge.sh $WORK)"
  merge=${merge%%;*}
  note "array job $job (tasks $array of $SHARDS shards, step $STEP), merge job $merge (after$after)"
  echo "$job $merge"
}

# The highest index must name a shard and stay below the cluster's MaxArraySize (1001 unless
# configured).
check_array_size() {
  local max top
  max=$(scontrol show config 2>/dev/null | awk '$1 == "MaxArraySize" { print $3 }')
  top=$(tr ',-' '\n\n' <<< "${1%\%*}" | sed 's/:.*//' | sort -n | tail -n 1)
  [[ $top =~ ^[0-9]+$ && $top -lt $SHARDS ]] || die 2 "--array $1: the shards are 0 to $((SHARDS - 1))"
  [[ -z $max || $top -lt $max ]] ||
    die 2 "task index $top is not below the cluster's MaxArraySize ($max): make fewer shards (wm-manifest.sh --shards) or ask for a larger MaxArraySize"
}

main "$@"
