#!/usr/bin/env bash
# wm-task.sh WORK INDEX — run shard INDEX of the job folder WORK (docs/cluster.md). This is what
# each array task runs (wm-array.sbatch), and what run-local.sh runs without Slurm.
#
# Resumable and idempotent:
# - a file is skipped when the shard report already holds its success for the same input and
#   key (same modification times and size) and, for a step that writes, its output exists and is
#   not older than the input or the key file: a task whose files are all done does nothing;
# - the files are processed in chunks of CHUNK files of one library folder; each chunk is written
#   into the staging folder OUT/.wm-stage/INDEX/ (same filesystem as OUT), then renamed into
#   place file by file, and only then is the shard report (renamed too) updated. A task killed at
#   any moment leaves whole outputs or none, and a report that lists only finished files; the
#   next run clears the staging folder and does the rest, with the same bytes (the tools are
#   deterministic);
# - a shard is run by one task at a time (a lock beside its report).
# Threads: SLURM_CPUS_PER_TASK under Slurm (1 when not set), else WM_THREADS (default 0 = all).
# Exit: 0 every file of the shard done; 1 some file failed (its error is in the report); 2 usage
# or a key file readable by others; 4 cannot write; 5 the shard is already being run.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

setup() {
  [[ $# -eq 2 ]] || die 2 "usage: wm-task.sh WORK INDEX"
  load_job "$1"
  [[ $2 =~ ^[0-9]+$ ]] && ((10#$2 < SHARDS)) || die 2 "shard $2 does not exist (0 to $((SHARDS - 1)))"
  INDEX=$((10#$2)) NAME=$(shard_name "$2")
  if [[ -n ${SLURM_JOB_ID:-} ]]; then THREADS=${SLURM_CPUS_PER_TASK:-1}; else THREADS=${WM_THREADS:-0}; fi
  REPORT=$WORK/reports/$NAME.jsonl
  exec 9> "$WORK/reports/$NAME.lock" || die 4 "$WORK/reports: cannot write"
  # flock works on local disks and NFSv4; a filesystem without locks (some Lustre mounts) is
  # told apart from a lock held by another task by flock's exit code.
  local rc=0
  flock -n -E 75 9 || rc=$?
  ((rc != 75)) || die 5 "shard $NAME is being run by another task"
  ((rc == 0)) || note "warning: $WORK/reports cannot be locked (flock exit $rc): do not run shard $NAME twice at once"
  if [[ $STEP_WRITES == yes ]]; then STAGE=$OUT/.wm-stage/$NAME; else STAGE=$WORK/stage/$NAME; fi
  rm -rf "$STAGE" && mkdir -p "$STAGE" || die 4 "$STAGE: cannot create the staging folder"
  TMP=$STAGE/.task
  mkdir -p "$TMP"
  KEY_MTIME=$(stat -c '%.9Y' "$KEY_FILE")
}

# TMP/stamps: "rel<TAB>stamp" for each file of the shard (stamp "missing" when it is gone).
compute_stamps() {
  local rel
  while IFS= read -r rel; do printf '%s\0' "$LIBRARY/$rel"; done < "$WORK/shards/$NAME.txt" |
    xargs -0 -r stat -c '%n	%.9Y	%s' 2>/dev/null > "$TMP/stat" || true
  awk -F'\t' -v lib="$LIBRARY/" -v key="$KEY_MTIME" '
    NR == FNR { s[substr($1, length(lib) + 1)] = $2 "-" $3 "-" key; next }
    { print $0 "\t" ($0 in s ? s[$0] : "missing") }' "$TMP/stat" "$WORK/shards/$NAME.txt" > "$TMP/stamps"
}

# Splits the shard into TMP/kept ("rel<TAB>record" still valid) and TMP/todo ("rel<TAB>stamp").
sort_out_done() {
  : > "$TMP/prev"
  [[ -f $REPORT ]] && jq -r --arg lib "$LIBRARY/" "select(($JQ_OK) and .stamp) |
      \"\\(.file | ltrimstr(\$lib))\\t\\(.stamp)\\t\\(tojson)\"" "$REPORT" > "$TMP/prev" 2>/dev/null
  : > "$TMP/kept"; : > "$TMP/todo"
  local rel stamp pstamp line
  declare -A prev_stamp prev_line
  while IFS=$'\t' read -r rel pstamp line; do prev_stamp[$rel]=$pstamp prev_line[$rel]=$line; done < "$TMP/prev"
  while IFS=$'\t' read -r rel stamp; do
    if [[ -n ${prev_stamp[$rel]:-} && ${prev_stamp[$rel]} == "$stamp" ]] && output_fresh "$rel"; then
      printf '%s\t%s\n' "$rel" "${prev_line[$rel]}" >> "$TMP/kept"
    else
      printf '%s\t%s\n' "$rel" "$stamp" >> "$TMP/todo"
    fi
  done < "$TMP/stamps"
}

output_fresh() {
  [[ $STEP_WRITES == no ]] && return 0
  local out=$OUT/$1
  [[ -f $out && ! $LIBRARY/$1 -nt $out && ! $KEY_FILE -nt $out ]]
}

# Writes the shard report from TMP/kept (+ TMP/new): one line per file done, in path order.
write_report() {
  cat "$TMP/kept" "$TMP/new" 2>/dev/null | sort -t$'\t' -k1,1 -s | cut -f2- > "$TMP/report"
  mv -f "$TMP/report" "$REPORT" || die 4 "$REPORT: cannot write"
}

# Turns the tool's JSON lines of one chunk into records ("rel<TAB>record", one jq run): each gets
# the shard, the input stamp and its final output path; an input without a line gets an error
# record made from the tool's message about it.
chunk_records() {
  local dir=$1 stage=$2
  json_records < "$TMP/chunk.json" 2>/dev/null > "$TMP/chunk.lines" || true
  jq -rn --arg lib "$LIBRARY/" --arg stage "$stage/" --arg out "$OUT/${dir:+$dir/}" --argjson shard "$INDEX" \
     --rawfile stamps "$TMP/chunk.stamps" --rawfile err "$TMP/chunk.err" --slurpfile lines "$TMP/chunk.lines" '
    ($lines | map(select(.file) | {key: .file, value: .}) | from_entries) as $got
    | ($err | split("\n")) as $msgs
    | $stamps | split("\n")[] | select(length > 0) | split("\t") | .[0] as $rel | .[1] as $stamp
    | ($lib + $rel) as $f
    | ($got[$f] // {file: $f, status: "error",
                    error: (($msgs | map(select(contains($f))) | first // null | values | sub("^[a-z-]+: error: "; ""))
                            // ($f + ": no result from the tool (crashed or killed?)"))})
    | if (.output | type) == "string" and (.output | startswith($stage)) then .output = $out + (.output | ltrimstr($stage)) else . end
    | . + {shard: $shard, stamp: $stamp}
    | "\($rel)\t\(tojson)"'
}

# Renames the chunk's outputs into OUT: sidecars first, each main output last; a failed file's
# old output is removed (its input changed or it would not have been redone).
install_outputs() {
  local dir=$1 stage=$2 dest=$OUT/${1:+$1/} rel out f
  [[ $STEP_WRITES == yes ]] || return 0
  mkdir -p "$dest" || die 4 "$dest: cannot create"
  declare -A main=()
  while IFS= read -r out; do main[$out]=1; done < <(cut -f2- "$TMP/chunk.records" | jq -r "select($JQ_OK) | .output // empty")
  for f in "$stage"/* "$stage"/.[!.]*; do
    [[ -f $f && $f != */.*.tmp.* && -z ${main[$dest${f##*/}]:-} ]] || continue
    mv -f -- "$f" "$dest" || die 4 "$dest: cannot write"
  done
  for out in "${!main[@]}"; do mv -f -- "$stage/${out##*/}" "$out" || die 4 "$out: cannot write"; done
  while IFS=$'\t' read -r rel _; do
    [[ -n ${main[$OUT/$rel]:-} ]] || rm -f -- "$OUT/$rel"
  done < "$TMP/chunk.records"
}

# Runs the step on one chunk (TMP/chunk.stamps: files of one folder) and records the results.
run_chunk() {
  local dir=$1 stage=$STAGE/chunk files=() rel
  rm -rf "$stage" && mkdir -p "$stage"
  while IFS=$'\t' read -r rel _; do files+=("$LIBRARY/$rel"); done < "$TMP/chunk.stamps"
  step_run "$stage" "${files[@]}" > "$TMP/chunk.json" 2> "$TMP/chunk.err"
  [[ -s $TMP/chunk.err ]] && sed "s/^/[shard $NAME] /" "$TMP/chunk.err" >&2
  chunk_records "$dir" "$stage" > "$TMP/chunk.records"
  install_outputs "$dir" "$stage"
  cat "$TMP/chunk.records" >> "$TMP/new"
  write_report
  rm -rf "$stage"
}

# Cuts TMP/todo into chunks of at most CHUNK files of one folder and runs them in order.
run_todo() {
  local rel dir cur="" n=0
  : > "$TMP/new"; : > "$TMP/chunk.stamps"
  local stamp
  while IFS=$'\t' read -r rel stamp; do
    dir=$(dirname "$rel"); [[ $dir == . ]] && dir=""
    if ((n == CHUNK)) || { ((n > 0)) && [[ $dir != "$cur" ]]; }; then
      run_chunk "$cur"; : > "$TMP/chunk.stamps"; n=0
    fi
    cur=$dir; n=$((n + 1))
    printf '%s\t%s\n' "$rel" "$stamp" >> "$TMP/chunk.stamps"
  done < "$TMP/todo"
  ((n == 0)) || run_chunk "$cur"
}

finish() {
  local started=$1 total done_n failed faces processed
  local lines
  mapfile -t lines < "$WORK/shards/$NAME.txt"; total=${#lines[@]}
  mapfile -t lines < "$TMP/todo"; processed=${#lines[@]}
  faces=$(awk -F'\t' 'NR == FNR { t[$1] = 1; next } ($1 in t) { s += $3 } END { print s + 0 }' "$TMP/todo" "$WORK/manifest.tsv")
  # CPU seconds of the tools and helpers this task ran (user + system), beside the wall time.
  local cpu
  times > "$TMP/times"
  cpu=$(awk 'NR == 2 { split($1, u, /[ms]/); split($2, s, /[ms]/); printf "%.2f", u[1] * 60 + u[2] + s[1] * 60 + s[2] }' "$TMP/times")
  printf 'seconds=%s files=%s faces=%s threads=%s host=%s cpu=%s\n' "$(( ${EPOCHREALTIME/./} / 1000 - started ))e-3" \
    "$processed" "$faces" "$THREADS" "${HOSTNAME%%.*}" "$cpu" > "$WORK/reports/$NAME.run"
  done_n=$(jq -c "select($JQ_OK)" "$REPORT" 2>/dev/null | wc -l)
  failed=$((total - done_n))
  rm -rf "$STAGE"
  [[ $STEP_WRITES == no ]] || rmdir "$OUT/.wm-stage" 2>/dev/null || true
  if ((failed)); then note "shard $NAME: $done_n of $total files done, $failed failed (see $REPORT)"; exit 1; fi
  note "shard $NAME: $total files done ($processed processed now)"
}

main() {
  local started
  started=$(( ${EPOCHREALTIME/./} / 1000 ))
  setup "$@"
  compute_stamps
  sort_out_done
  if [[ -s $TMP/todo ]]; then run_todo; else : > "$TMP/new"; [[ -f $REPORT ]] || write_report; fi
  finish "$started"
}

main "$@"
