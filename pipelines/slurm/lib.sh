# pipelines/slurm/lib.sh — sourced by the scripts of pipelines/slurm/ (docs/cluster.md).
#
# A job folder (WORK) holds everything one library run needs and produces:
#   WORK/job.conf            the run's settings (step, library, outputs, key file, tools, flags)
#   WORK/manifest.tsv        every library file: relative path, bytes, faces, shard
#   WORK/shards/NNNN.txt     the files of shard NNNN, one relative path a line (plain text)
#   WORK/reports/NNNN.jsonl  the tool's JSON line for each file of the shard done so far
#   WORK/reports/NNNN.run    the last run of the shard: seconds, files processed, faces processed
#   WORK/logs/               the Slurm output of each task and of the merge
#   WORK/report.jsonl, WORK/summary.txt, WORK/failed-shards.txt   written by wm-merge.sh
# Shard NNNN is array task NNNN (0-based, the SLURM_ARRAY_TASK_ID).

set -euo pipefail
export LC_ALL=C

WM_SLURM_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
WM_PROG=${0##*/}

# Exit codes, as the tools: 2 usage, 3 bad input, 4 cannot write, 5 internal.
die() { local code=$1; shift; echo "$WM_PROG: error: $*" >&2; exit "$code"; }
note() { echo "$WM_PROG: $*" >&2; }

shard_name() { printf '%04d' "$((10#$1))"; }

# The key file must be a regular file readable by its owner only (a key on a command line would
# be visible to every user of the node in ps; a key file readable by others is no better).
check_key_file() {
  local f=$1 mode owner
  [[ -f $f ]] || die 2 "$f: key file not found"
  [[ -r $f ]] || die 2 "$f: key file not readable"
  read -r mode owner < <(stat -c '%a %u' "$f")
  [[ $owner == "$EUID" ]] || die 2 "$f: key file belongs to uid $owner, not to this user ($EUID)"
  (( (8#$mode & 8#077) == 0 )) || die 2 "$f: key file has mode $mode: others can read it (chmod 600 $f)"
}

# Loads WORK/job.conf (written by wm-manifest.sh with printf %q) and checks the run can start.
load_job() {
  WORK=$(cd "$1" 2>/dev/null && pwd) || die 2 "$1: no such job folder"
  [[ -f $WORK/job.conf ]] || die 2 "$WORK/job.conf: not a job folder (run wm-manifest.sh first)"
  # shellcheck source=/dev/null
  source "$WORK/job.conf"
  [[ -f $WM_SLURM_DIR/steps/$STEP.sh ]] || die 2 "$WORK/job.conf: unknown step '$STEP' (see $WM_SLURM_DIR/steps/)"
  # shellcheck source=/dev/null
  source "$WM_SLURM_DIR/steps/$STEP.sh"
  check_key_file "$KEY_FILE"
  read -r SHARDS < "$WORK/shards/count"
}

# Joins JSON lines: drops blank lines and a trailing summary object of the tools.
json_records() { jq -c 'select(type == "object" and (has("summary") | not))'; }

# A record is a success when it carries no error: wm-embed's "status":"ok", wm-detect's verdict
# (any status but "error", so that a verdict written as a status still counts as a result).
JQ_OK='((.status // "ok") != "error") and ((.error // null) == null)'
