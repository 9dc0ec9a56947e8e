# steps/verify.sh — blind detection with wm-detect (paper §5) on each file: a report only, no
# output file. The verdict of each file is its JSON line ("detected", "z"). Sourced by wm-task.sh;
# the step interface is described in steps/mark.sh.
STEP_TOOLS="wm-detect"
STEP_WRITES=no

step_run() {
  shift  # no stage: nothing is written
  "$WM_BIN/wm-detect" --key-file "$KEY_FILE" --threads "$THREADS" --quiet --json \
    ${TOOL_FLAGS[@]+"${TOOL_FLAGS[@]}"} -- "$@" || true
}
