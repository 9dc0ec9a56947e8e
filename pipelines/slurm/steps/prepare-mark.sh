# steps/prepare-mark.sh — for assets that are not semi-regular: each file is first subdivided
# PREPARE_LEVELS times at its edge midpoints (wm-attack subdivide --scheme midpoint, the base mesh
# of a semi-regular result), then marked with wm-embed. The prepared, unmarked file lives only in
# the task's staging folder. docs/bulk.md says what this preparation means for security. Sourced
# by wm-task.sh; the step interface is described in steps/mark.sh.
STEP_TOOLS="wm-attack wm-embed"
STEP_WRITES=yes

step_run() {
  local stage=$1; shift
  local prep=$stage/.prepared in out err
  mkdir -p "$prep"
  local prepared=() originals=()
  for in in "$@"; do
    out=$prep/${in##*/}
    if err=$("$WM_BIN/wm-attack" subdivide --scheme midpoint --levels "$PREPARE_LEVELS" \
               --quiet --threads "$THREADS" "$in" -o "$out" 2>&1); then
      prepared+=("$out") originals+=("$in")
    else
      # The tool's message names the library file; one error record, like wm-embed's.
      jq -cn --arg f "$in" --arg e "${err#wm-attack: error: }" \
        '{tool:"wm-attack", file:$f, status:"error", exit_code:3, error:$e}'
    fi
  done
  ((${#prepared[@]})) || return 0
  # wm-embed names the prepared files: map them back to the library's.
  "$WM_BIN/wm-embed" --key-file "$KEY_FILE" --threads "$THREADS" --quiet --json --out-dir "$stage" \
    ${TOOL_FLAGS[@]+"${TOOL_FLAGS[@]}"} -- "${prepared[@]}" 2> >(sed "s|$prep/|[prepared] |g" >&2) |
    jq -c --args '($ARGS.positional as $a | ($a | length / 2) as $n | [range(0; $n) | {key: $a[.], value: $a[. + $n]}] | from_entries) as $m
                  | if has("file") and $m[.file] then .file = $m[.file] else . end' \
       "${prepared[@]}" "${originals[@]}" || true
  rm -rf "$prep"
}
