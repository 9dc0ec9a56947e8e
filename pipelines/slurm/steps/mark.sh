# steps/mark.sh — mark each file with wm-embed (paper §4.3): the output keeps the input's format
# and relative path under OUT. Sourced by wm-task.sh (docs/cluster.md, "Steps").
#
# A step defines:
#   STEP_TOOLS   the tools of WM_BIN it runs (checked before anything starts)
#   STEP_WRITES  yes when it writes one output per input (OUT/<relative path>), no for a report only
#   step_run STAGE FILE...   runs on FILEs (absolute paths, all in one library folder) with the key
#                of KEY_FILE, THREADS worker threads and the extra TOOL_FLAGS; writes its outputs
#                (and their sidecars) into the empty folder STAGE, one JSON line per input on
#                stdout ("file" = the path given), messages on stderr. Its exit code is ignored:
#                each file's success is read from its JSON line.
STEP_TOOLS="wm-embed"
STEP_WRITES=yes

step_run() {
  local stage=$1; shift
  "$WM_BIN/wm-embed" --key-file "$KEY_FILE" --threads "$THREADS" --quiet --json --out-dir "$stage" \
    ${TOOL_FLAGS[@]+"${TOOL_FLAGS[@]}"} -- "$@" || true
}
