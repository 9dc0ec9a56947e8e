#!/usr/bin/env bash
# wm-manifest.sh — list a library and split it into shards of balanced size: the first step of a
# cluster run (docs/cluster.md). Writes the job folder WORK (see lib.sh); nothing is marked yet.
#
#   wm-manifest.sh --step mark --library assets --out marked --key-file key.txt --work job \
#                  [--shards N | --files-per-shard N] [--balance bytes|faces] [--chunk N]
#                  [--wm-bin DIR] [--extensions "glb gltf obj ply off stl"] [--flags "--gamma 0.001"]
#                  [--prepare-levels N]
#
# --step: a file of steps/ (mark: wm-embed; verify: wm-detect, no --out; prepare-mark: midpoint
#   subdivision by wm-attack, then wm-embed). --balance bytes (default) weighs each file by its
#   size (a stat, cheap); faces by its face count (wm-analyze --info reads every file once).
#   Shards are filled largest file first into the lightest shard (longest-processing-time rule),
#   so no shard is heavier than the average by more than its largest file. --chunk: files per
#   tool run inside a task (default 16): a task killed halfway loses at most one chunk of work.
# Exit: 0 written, 2 usage (or key file readable by others), 3 library unreadable, 4 cannot write.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

usage() { sed -n '2,/^# Exit/p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 2; }

parse_args() {
  STEP=mark LIBRARY="" OUT="" KEY_FILE="" WORK="" SHARD_COUNT="" PER_SHARD=100 BALANCE=bytes
  CHUNK=16 WM_BIN=$(cd "$WM_SLURM_DIR/../.." && pwd)/build FLAGS="" PREPARE_LEVELS=3
  EXTENSIONS="glb gltf obj ply off stl"
  while (($#)); do
    [[ $1 == -h || $1 == --help ]] && usage
    [[ $# -ge 2 ]] || die 2 "$1 needs a value"
    case $1 in
      --step) STEP=$2 ;; --library) LIBRARY=$2 ;; --out) OUT=$2 ;; --key-file) KEY_FILE=$2 ;;
      --work) WORK=$2 ;; --shards) SHARD_COUNT=$2 ;; --files-per-shard) PER_SHARD=$2 ;;
      --balance) BALANCE=$2 ;; --chunk) CHUNK=$2 ;; --wm-bin) WM_BIN=$2 ;; --flags) FLAGS=$2 ;;
      --extensions) EXTENSIONS=$2 ;; --prepare-levels) PREPARE_LEVELS=$2 ;;
      *) die 2 "unknown option $1 (--help lists them)" ;;
    esac
    shift 2
  done
}

check_args() {
  [[ -f $WM_SLURM_DIR/steps/$STEP.sh ]] || die 2 "--step $STEP: no such step in $WM_SLURM_DIR/steps/"
  # shellcheck source=/dev/null
  source "$WM_SLURM_DIR/steps/$STEP.sh"
  [[ -n $LIBRARY && -n $KEY_FILE && -n $WORK ]] || die 2 "--library, --key-file and --work are needed"
  [[ -d $LIBRARY ]] || die 3 "$LIBRARY: library folder not found"
  LIBRARY=$(cd "$LIBRARY" && pwd)
  check_key_file "$KEY_FILE"
  KEY_FILE=$(cd "$(dirname "$KEY_FILE")" && pwd)/$(basename "$KEY_FILE")
  if [[ $STEP_WRITES == yes ]]; then
    [[ -n $OUT ]] || die 2 "--step $STEP writes files: --out is needed"
    mkdir -p "$OUT" || die 4 "$OUT: cannot create the output folder"
    OUT=$(cd "$OUT" && pwd)
    [[ $OUT != "$LIBRARY" && $OUT != "$LIBRARY"/* ]] || die 2 "--out $OUT must not be the library or inside it"
  fi
  [[ $BALANCE == bytes || $BALANCE == faces ]] || die 2 "--balance must be bytes or faces"
  [[ $CHUNK =~ ^[1-9][0-9]*$ ]] || die 2 "--chunk must be a positive number"
  [[ $PER_SHARD =~ ^[1-9][0-9]*$ ]] || die 2 "--files-per-shard must be a positive number"
  [[ -z $SHARD_COUNT || $SHARD_COUNT =~ ^[1-9][0-9]*$ ]] || die 2 "--shards must be a positive number"
  [[ $PREPARE_LEVELS =~ ^[1-8]$ ]] || die 2 "--prepare-levels must be 1 to 8"
  [[ ! -e $WORK/job.conf ]] || die 2 "$WORK already holds a job (remove it or choose another --work)"
  for tool in $STEP_TOOLS; do [[ -x $WM_BIN/$tool ]] || die 2 "$WM_BIN/$tool not found (build first, or give --wm-bin)"; done
  # The pipeline sets these itself; given twice they would make outputs land elsewhere.
  for f in $FLAGS; do
    case $f in -o|--output|--out-dir|--json|--threads|--key|--key-file|--format|-q|--quiet)
      die 2 "--flags: $f is set by the pipeline" ;; esac
  done
  return 0
}

# The library's files (relative paths, sorted); names with a tab or a newline are skipped.
list_library() {
  local expr=() e
  for e in $EXTENSIONS; do expr+=(${expr[@]:+-o} -iname "*.$e"); done
  (cd "$LIBRARY" && find . -type f \( "${expr[@]}" \) -print0) |
    tr '\0' '\n' | sed 's|^\./||' | sort > "$WORK/.files" || die 3 "$LIBRARY: cannot list"
  local bad
  bad=$(grep -c '	' "$WORK/.files" || true)
  [[ $bad == 0 ]] || { note "skipped $bad file names with a tab"; grep -v '	' "$WORK/.files" > "$WORK/.files2"; mv "$WORK/.files2" "$WORK/.files"; }
  [[ -s $WORK/.files ]] || die 3 "$LIBRARY: no file with extension $EXTENSIONS"
}

# "path<TAB>bytes<TAB>faces" for every file; faces is 0 when not counted (or unreadable).
measure_files() {
  (cd "$LIBRARY" && tr '\n' '\0' < "$WORK/.files" | xargs -0 stat -c '%n	%s') > "$WORK/.bytes"
  if [[ $BALANCE == faces ]]; then
    # wm-analyze reports each file's levels; the last one is the input itself.
    (cd "$LIBRARY" && tr '\n' '\0' < "$WORK/.files" |
       xargs -0 -n 64 "$WM_BIN/wm-analyze" --info --json --quiet -- 2>/dev/null || true) |
      jq -r 'select(.file) | [.file, (.per_level[-1].faces // 0)] | @tsv' > "$WORK/.faces"
    awk -F'\t' 'NR==FNR { f[$1] = $2; next } { print $1 "\t" $2 "\t" ($1 in f ? f[$1] : 0) }' \
      "$WORK/.faces" "$WORK/.bytes" > "$WORK/.measured"
  else
    awk -F'\t' '{ print $1 "\t" $2 "\t0" }' "$WORK/.bytes" > "$WORK/.measured"
  fi
}

# Longest processing time first: files by decreasing weight, each into the lightest shard
# (a binary heap keyed by load, then index, so the result is deterministic).
assign_shards() {
  local n=$1 col=2
  [[ $BALANCE == faces ]] && col=3
  sort -t$'\t' -k"$col,$col"nr -k1,1 "$WORK/.measured" |
    awk -F'\t' -v n="$n" -v col="$col" '
      function less(a, b) { return load[a] < load[b] || (load[a] == load[b] && a < b) }
      function down(i,   l, r, m, t) {
        while (1) { l = 2*i; r = l+1; m = i
          if (l <= n && less(h[l], h[m])) m = l
          if (r <= n && less(h[r], h[m])) m = r
          if (m == i) return
          t = h[i]; h[i] = h[m]; h[m] = t; i = m }
      }
      BEGIN { for (i = 1; i <= n; i++) { h[i] = i - 1; load[i - 1] = 0 } }
      { s = h[1]; w = $col + 0; load[s] += (w > 0 ? w : 1); down(1); print $0 "\t" s }' |
    sort -t$'\t' -k1,1 > "$WORK/manifest.tsv"
}

write_shards() {
  local n=$1 i
  mkdir -p "$WORK/shards" "$WORK/reports" "$WORK/logs"
  for ((i = 0; i < n; i++)); do : > "$WORK/shards/$(shard_name "$i").txt"; done
  awk -F'\t' -v dir="$WORK/shards" '{ f = sprintf("%s/%04d.txt", dir, $4); print $1 > f }' "$WORK/manifest.tsv"
  echo "$n" > "$WORK/shards/count"
}

write_conf() {
  local flags
  read -r -a flags <<< "$FLAGS"
  {
    echo "# Written by wm-manifest.sh on $(date -u +%FT%TZ); read by the tasks and the merge."
    printf 'PIPELINE=%q\n' "$WM_SLURM_DIR"
    printf 'STEP=%q\nLIBRARY=%q\nOUT=%q\nKEY_FILE=%q\nWM_BIN=%q\nCHUNK=%q\nBALANCE=%q\nPREPARE_LEVELS=%q\n' \
      "$STEP" "$LIBRARY" "$OUT" "$KEY_FILE" "$WM_BIN" "$CHUNK" "$BALANCE" "$PREPARE_LEVELS"
    printf 'TOOL_FLAGS=(' ; ((${#flags[@]})) && printf '%q ' "${flags[@]}"; printf ')\n'
  } > "$WORK/job.conf.tmp"
  mv "$WORK/job.conf.tmp" "$WORK/job.conf"
}

main() {
  parse_args "$@"
  check_args
  mkdir -p "$WORK" || die 4 "$WORK: cannot create the job folder"
  WORK=$(cd "$WORK" && pwd)
  list_library
  measure_files
  local files n
  files=$(wc -l < "$WORK/.files")
  n=${SHARD_COUNT:-$(( (files + PER_SHARD - 1) / PER_SHARD ))}
  ((n <= files)) || n=$files
  assign_shards "$n"
  write_shards "$n"
  write_conf
  rm -f "$WORK/.files" "$WORK/.bytes" "$WORK/.faces" "$WORK/.measured"
  awk -F'\t' -v n="$n" -v b="$BALANCE" '{ w = (b == "faces" ? $3 : $2); s[$4] += w; c[$4]++; t += w }
    END { mx = 0; for (i in s) if (s[i] > mx) mx = s[i]
          printf "%d files in %d shards (0-%d) by %s: %.0f total, heaviest shard %.0f (%.1f%% above the mean)\n",
                 NR, n, n - 1, b, t, mx, n ? 100 * (mx / (t / n) - 1) : 0 }' "$WORK/manifest.tsv" >&2
}

main "$@"
