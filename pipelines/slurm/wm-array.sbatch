#!/usr/bin/env bash
# wm-array.sbatch WORK — the batch script of the array: task N runs shard N of the job folder
# WORK (docs/cluster.md). wm-submit.sh submits it with the array, the log folder and the merge;
# by hand:
#   sbatch --array=0-$(( $(cat WORK/shards/count) - 1 ))%50 --cpus-per-task=4 wm-array.sbatch WORK
# The tools run SLURM_CPUS_PER_TASK threads (1 when --cpus-per-task is not given). Slurm copies
# this script to the node, so it finds the pipeline through WORK/job.conf (PIPELINE), which must
# be on a filesystem every node sees, like the library, the outputs and the key file.
#SBATCH --job-name=wm-shard
#SBATCH --open-mode=append
set -euo pipefail
WORK=${1:?usage: sbatch --array=LIST wm-array.sbatch WORK}
[[ -n ${SLURM_ARRAY_TASK_ID:-} ]] || { echo "wm-array.sbatch: error: not an array task (submit with --array)" >&2; exit 2; }
[[ -f $WORK/job.conf ]] || { echo "wm-array.sbatch: error: $WORK/job.conf: not a job folder (or not visible on $(hostname -s))" >&2; exit 2; }
PIPELINE=$(bash -c 'source "$1" && printf %s "$PIPELINE"' _ "$WORK/job.conf")
echo "wm-array.sbatch: job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} on $(hostname -s), ${SLURM_CPUS_PER_TASK:-1} cpus, started $(date -u +%FT%TZ)" >&2
exec "$PIPELINE/wm-task.sh" "$WORK" "$SLURM_ARRAY_TASK_ID"
