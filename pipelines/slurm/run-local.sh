#!/usr/bin/env bash
# run-local.sh WORK [--tasks LIST] [--jobs J] — run the shards of a job folder on this machine,
# without Slurm, then merge (docs/cluster.md). The same wm-task.sh as the array tasks, so a shard
# can be tried on a laptop before the cluster run, and a cluster run can be finished here.
#
#   --tasks LIST  the shards to run, as sbatch --array takes them: 0-9,12,15 (default: all)
#   --jobs J      shards run at once (default 1); each uses WM_THREADS threads (default 0 = all
#                 cores; with J > 1 set WM_THREADS so that J × WM_THREADS is the core count)
# Exit: that of wm-merge.sh (0 every file done, 1 some shard failed), 2 usage.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

# Expands "0-3,7" to one index per line (a step suffix ":2" and a limit "%4" are accepted).
expand_list() {
  local part a b step
  IFS=, read -r -a parts <<< "${1%\%*}"
  for part in "${parts[@]}"; do
    step=1
    [[ $part == *:* ]] && { step=${part#*:}; part=${part%:*}; }
    [[ $part =~ ^[0-9]+(-[0-9]+)?$ && $step =~ ^[1-9][0-9]*$ ]] || die 2 "--tasks: '$part' is not N or N-M"
    a=${part%-*} b=${part#*-}
    seq "$((10#$a))" "$step" "$((10#$b))"
  done
}

main() {
  [[ $# -ge 1 ]] || die 2 "usage: run-local.sh WORK [--tasks LIST] [--jobs J]"
  local work=$1 tasks="" jobs=1
  shift
  while (($#)); do
    [[ $# -ge 2 ]] || die 2 "$1 needs a value"
    case $1 in --tasks) tasks=$2 ;; --jobs) jobs=$2 ;; *) die 2 "unknown option $1" ;; esac
    shift 2
  done
  [[ $jobs =~ ^[1-9][0-9]*$ ]] || die 2 "--jobs must be a positive number"
  load_job "$work"
  [[ -n $tasks ]] || tasks=0-$((SHARDS - 1))
  expand_list "$tasks" > "$WORK/.local-tasks"
  local i
  while read -r i; do ((i < SHARDS)) || die 2 "--tasks: shard $i does not exist (0 to $((SHARDS - 1)))"; done < "$WORK/.local-tasks"
  # A failing shard does not stop the others: the merge lists it.
  xargs -P "$jobs" -I{} "$WM_SLURM_DIR/wm-task.sh" "$WORK" {} < "$WORK/.local-tasks" || true
  rm -f "$WORK/.local-tasks"
  "$WM_SLURM_DIR/wm-merge.sh" "$WORK"
}

main "$@"
