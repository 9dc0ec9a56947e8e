#!/usr/bin/env bash
# wm-merge.sh WORK — join the shard reports of a job folder into one report and a summary
# (docs/cluster.md). Run by Slurm after the array (wm-submit.sh: dependency afterany), or by
# run-local.sh, or by hand at any time (it only reads the shards' reports).
#
# Writes, each renamed into place:
#   WORK/report.jsonl      one JSON line per library file, in shard then path order: the tool's
#                          line (plus "shard" and "stamp"), or an error record for a file whose
#                          shard has not run it ("not run: ...")
#   WORK/summary.txt       a table per shard (files, done, failed, run time, files/s, faces/s of
#                          its last run), the totals, the step's figures, the shards to resubmit
#   WORK/failed-shards.txt the indices of the shards with a failed or missing file, comma-separated
#                          (empty when none): sbatch --array=$(cat WORK/failed-shards.txt)
# The summary is printed too. Exit: 0 every file done, 1 some shard failed, 2 usage.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

# The records of shard $1, then an error record for each of its files without one.
shard_records() {
  local name=$1 index=$((10#$1))
  { [[ -f $WORK/reports/$name.jsonl ]] && json_records < "$WORK/reports/$name.jsonl"; } |
    jq -c --rawfile files "$WORK/shards/$name.txt" --arg lib "$LIBRARY/" --argjson shard "$index" -s '
      (map({key: .file, value: .}) | from_entries) as $got
      | $files | split("\n") | map(select(length > 0)) | .[]
      | ($lib + .) as $f
      | $got[$f] // {file: $f, status: "error", error: ($f + ": not run (the task failed before it, was killed, or is still running)"), shard: $shard}'
}

# "shard<TAB>files<TAB>done<TAB>failed<TAB>seconds<TAB>processed<TAB>faces<TAB>cpu" per shard (one
# streaming pass over the report, then the shards' last-run figures).
shard_table() {
  local i name
  for ((i = 0; i < SHARDS; i++)); do
    name=$(shard_name "$i")
    printf '%d\t' "$i"
    if [[ -f $WORK/reports/$name.run ]]; then
      awk '{ for (i = 1; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
             printf "%s\t%d\t%d\t%s\n", v["seconds"] + 0, v["files"], v["faces"], ("cpu" in v ? v["cpu"] : "-") }' \
        "$WORK/reports/$name.run"
    else
      printf -- '-\t0\t0\t-\n'
    fi
  done > "$TMP_RUNS"
  jq -r "[.shard, (if $JQ_OK then 1 else 0 end)] | @tsv" "$TMP_REPORT" |
    awk -F'\t' 'NR == FNR { n[$1]++; ok[$1] += $2; next }
                 { printf "%04d\t%d\t%d\t%d\t%s\t%s\t%s\t%s\n", $1, n[$1], ok[$1], n[$1] - ok[$1], $2, $3, $4, $5 }' - "$TMP_RUNS"
}

# The step's own figures from the successful records: verdicts and z (verify), or the z at
# embedding and the largest MRMS (mark).
step_figures() {
  jq -r "select($JQ_OK) | [(if .detected then 1 else 0 end), (.z // \"\"), (.mrms_percent // \"\")] | @tsv" "$TMP_REPORT" |
    awk -F'\t' -v step="$STEP" '
      { n++; p += $1; if ($2 != "") { z = $2 + 0; if (!nz++ || z < zmin) zmin = z; if (nz == 1 || z > zmax) zmax = z }
        if ($3 != "" && $3 + 0 > mr) mr = $3 + 0 }
      END { if (step == "verify") printf "verdicts: %d present, %d absent", p, n - p
            else printf "marked: %d files", n
            if (nz) printf ", z%s from %.3f to %.3f", step == "verify" ? "" : " at embedding", zmin, zmax
            if (step != "verify" && n) printf ", MRMS at most %.5f %% of the diagonal", mr
            printf "\n" }'
}

print_summary() {
  local failed=$1
  # files/s and faces/s: the files processed by the shard's last run over its wall time.
  printf '%-6s %7s %7s %7s %9s %8s %9s %10s\n' shard files done failed seconds cpu-s files/s faces/s
  awk -F'\t' '{ fs = "-"; ff = "-"
                if ($5 != "-" && $5 + 0 > 0 && $6 > 0) { fs = sprintf("%.2f", $6 / $5); ff = ($7 > 0 ? sprintf("%.0f", $7 / $5) : "-")
                  tw += $5; tf += $6; tfa += $7; if ($8 != "-") { tc += $8; tfc += $6; tfac += $7 } }
                printf "%-6s %7d %7d %7d %9s %8s %9s %10s\n", $1, $2, $3, $4, $5 == "-" ? "-" : sprintf("%.2f", $5), $8, fs, ff
                f += $2; d += $3; x += $4 }
         END { printf "%-6s %7d %7d %7d\n", "all", f, d, x
               if (tw > 0) printf "per task: %.2f files/s, %.0f faces/s of wall time; %.2f files and %.0f faces per CPU second\n",
                                  tf / tw, tfa / tw, (tc > 0 ? tfc / tc : 0), (tc > 0 ? tfac / tc : 0) }' "$TMP_TABLE"
  step_figures
  jq -r "select(($JQ_OK) | not) | \"failed: [shard \(.shard)] \(.error // .status)\"" "$TMP_REPORT" | head -n 20
  if [[ -n $failed ]]; then
    echo "shards to resubmit: $failed"
    echo "  $WM_SLURM_DIR/wm-submit.sh $WORK --array=$failed    (or: $WM_SLURM_DIR/run-local.sh $WORK --tasks $failed)"
  else
    echo "every file done"
  fi
}

main() {
  [[ $# -eq 1 ]] || die 2 "usage: wm-merge.sh WORK"
  WORK=$(cd "$1" 2>/dev/null && pwd) || die 2 "$1: no such job folder"
  [[ -f $WORK/job.conf ]] || die 2 "$WORK/job.conf: not a job folder"
  # shellcheck source=/dev/null
  source "$WORK/job.conf"
  SHARDS=$(cat "$WORK/shards/count")
  TMP_REPORT=$WORK/.report.jsonl.tmp TMP_TABLE=$WORK/.table.tmp TMP_RUNS=$WORK/.runs.tmp
  local i failed
  for ((i = 0; i < SHARDS; i++)); do shard_records "$(shard_name "$i")"; done > "$TMP_REPORT"
  shard_table > "$TMP_TABLE"
  failed=$(awk -F'\t' '$4 > 0 { printf "%s%d", n++ ? "," : "", $1 }' "$TMP_TABLE")
  print_summary "$failed" > "$WORK/.summary.tmp"
  echo "$failed" > "$WORK/.failed.tmp"
  mv -f "$TMP_REPORT" "$WORK/report.jsonl"
  mv -f "$WORK/.summary.tmp" "$WORK/summary.txt"
  mv -f "$WORK/.failed.tmp" "$WORK/failed-shards.txt"
  rm -f "$TMP_TABLE" "$TMP_RUNS"
  cat "$WORK/summary.txt"
  [[ -z $failed ]]
}

main "$@"
