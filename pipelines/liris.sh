#!/usr/bin/env bash
# Experiment 8: the attack grid of the LIRIS 3D mesh watermarking benchmark (Wang, Lavoué,
# Denis, Baskurt, "A benchmark for 3D mesh watermarking", SMI 2010) applied to our method with
# the tools' defaults: wm-embed --key K (γ chosen for MRMS 0.02 % of the diagonal, the
# benchmark's geometric budget; its default level), wm-detect --key K (P_f 1e-8, residual
# feature, every level tried, Bonferroni). 10 keys per mesh (QUICK=1: 3 keys, bundled meshes,
# 12 of the 22 cells: every family, fewer of its parameters), one marked copy
# per key, every attack cell applied to every copy; a result the detector cannot read (an
# attack that destroyed the semi-regular structure, exit 3) counts as not detected and its
# error text is kept. Control: each key detected on the unmarked original (rate must be 0).
#
# Grid (benchmark definitions, docs/attacks.md):
#   none                  the marked file itself
#   noise 0.05…0.50 %     uniform, A relative to the mean vertex distance to the centroid,
#                         seed = key index
#   laplacian 5…50        Laplacian smoothing, λ = 0.03 (wm-attack's default, the benchmark's)
#   quantize 11…7 bits    coordinates snapped to 2^R values over the bounding box
#   similarity, reorder   seeded (seed = key index)
#   subdivide             1 level, midpoint and Loop
#   simplify 10…70 %      E_sim = percentage of the edges removed: --ratio = 1 − E_sim
#                         (wm-attack's ratio is the fraction of edges that remains)
#
# Output: results/liris.csv (one row per mesh and cell), results/liris_marked.csv (level,
# coefficients, γ, MRMS of each mesh's marked copy of key 0, from wm-embed and wm-compare),
# results/liris_keys.csv (one row per mesh, cell and key, with the detector's error text),
# results/liris.png (heatmap of the detection rate).
source "$(dirname "$0")/common.sh"

nkeys=10
[[ $QUICK == 1 ]] && nkeys=3
jobs=2 # independent (key, attack) jobs at once; the tools are multithreaded anyway

# attack|parameter|in the QUICK form (q)|wm-attack arguments (empty: the marked file itself), in
# the benchmark's order. QUICK=1 keeps every family but fewer of its parameters.
all_cells=(
  "none|-|q|"
  "noise|0.05|q|noise --amplitude 0.0005 --relative-to centroid"
  "noise|0.10|-|noise --amplitude 0.001 --relative-to centroid"
  "noise|0.30|q|noise --amplitude 0.003 --relative-to centroid"
  "noise|0.50|-|noise --amplitude 0.005 --relative-to centroid"
  "laplacian|5|q|laplacian --lambda 0.03 --iterations 5"
  "laplacian|10|-|laplacian --lambda 0.03 --iterations 10"
  "laplacian|30|-|laplacian --lambda 0.03 --iterations 30"
  "laplacian|50|q|laplacian --lambda 0.03 --iterations 50"
  "quantize|11|q|quantize --bits 11"
  "quantize|10|-|quantize --bits 10"
  "quantize|9|-|quantize --bits 9"
  "quantize|8|q|quantize --bits 8"
  "quantize|7|-|quantize --bits 7"
  "similarity|-|q|similarity"
  "reorder|-|q|reorder"
  "subdivide_midpoint|1|q|subdivide --scheme midpoint --levels 1"
  "subdivide_loop|1|q|subdivide --scheme loop --levels 1"
  "simplify|10|q|simplify --ratio 0.9"
  "simplify|30|-|simplify --ratio 0.7"
  "simplify|50|-|simplify --ratio 0.5"
  "simplify|70|-|simplify --ratio 0.3"
)
grid=()
for c in "${all_cells[@]}"; do
  IFS='|' read -r _ _ q _ <<<"$c"
  [[ $QUICK == 1 && $q != q ]] || grid+=("$c")
done

# One job, a tab-separated line: mesh name, input file, cell id, key index, attack arguments.
# Attacks the input (cell "unmarked": the original; empty arguments: the marked file itself),
# detects the key with the default detector and writes one JSON line to
# $WORK/NAME/r.CELL.KEY.json: wm-detect's JSON, or {detected: false, z: null, error} when
# the result is unreadable.
liris_job() {
  local name path cell k args
  IFS=$'\t' read -r name path cell k args <<<"$1"
  local dir=$WORK/$name ext=${path##*.} target out e rc=0
  local err=$dir/e.$cell.$k res=$dir/r.$cell.$k.json
  if [[ $cell == unmarked ]]; then
    target=$path
  elif [[ -z $args ]]; then
    target=$dir/m.$k.$ext
  else
    target=$dir/a.$cell.$k.$ext
    # shellcheck disable=SC2086 # args is a list of words
    if ! "$WM_BIN/wm-attack" --quiet --seed "$k" $args "$dir/m.$k.$ext" -o "$target" >/dev/null 2>"$err"; then
      e=$(head -n 1 "$err")
      jq -cn --arg e "attack: ${e//"$dir/"/}" '{detected: false, z: null, level: null, error: $e}' >"$res"
      rm -f "$target" "$err"
      return 0
    fi
  fi
  out=$("$WM_BIN/wm-detect" --quiet --json --key "exp:liris:$k" "$target" 2>"$err") || rc=$?
  if ((rc <= 1)) && [[ -n $out ]]; then
    printf '%s\n' "$out" >"$res"
  else
    e=$(head -n 1 "$err")
    jq -cn --arg e "${e//"$dir/"/}" '{detected: false, z: null, level: null, error: $e}' >"$res"
  fi
  [[ $target == "$dir/a.$cell.$k.$ext" ]] && rm -f "$target"
  rm -f "$err"
}
export -f liris_job
export WM_BIN WORK

csv_begin liris.csv "mesh,attack,parameter,keys,detected,rate,mean_z,min_z,errors"
csv_begin liris_keys.csv "mesh,attack,parameter,key,detected,z,level,error"
csv_begin liris_marked.csv "mesh,level,coefficients,gamma,mrms_percent_embed,mrms_percent_compare"
while IFS=$'\t' read -r name path; do
  t0=$SECONDS
  dir=$WORK/$name
  mkdir -p "$dir"
  ext=${path##*.}
  echo "liris: $name: marking $nkeys keys" >&2
  for ((k = 0; k < nkeys; k++)); do
    wm embed --json --key "exp:liris:$k" "$path" -o "$dir/m.$k.$ext" >"$dir/embed.$k.json"
  done
  e0=$(<"$dir/embed.0.json")
  cmp=$(wm compare --json "$path" "$dir/m.0.$ext")
  csv_row liris_marked.csv "$name" "$(field "$e0" level)" "$(field "$e0" coefficients_marked)" "$(field "$e0" gamma)" \
    "$(field "$e0" mrms_percent)" "$(field "$cmp" mrms_percent)"

  # The job list: every cell of the grid for every key, then the unmarked control.
  : >"$dir/jobs"
  for ((c = 0; c < ${#grid[@]}; c++)); do
    IFS='|' read -r _ _ _ args <<<"${grid[c]}"
    for ((k = 0; k < nkeys; k++)); do printf '%s\t%s\t%s\t%s\t%s\n' "$name" "$path" "$c" "$k" "$args" >>"$dir/jobs"; done
  done
  for ((k = 0; k < nkeys; k++)); do printf '%s\t%s\tunmarked\t%s\t\n' "$name" "$path" "$k" >>"$dir/jobs"; done
  echo "liris: $name: $(wc -l <"$dir/jobs") attack + detect jobs, $jobs at a time" >&2
  t1=$SECONDS
  # shellcheck disable=SC2016 # $1 is expanded by the child bash
  xargs -d '\n' -n 1 -P "$jobs" bash -c 'liris_job "$1"' _ <"$dir/jobs"
  echo "liris: $name: jobs done in $((SECONDS - t1)) s" >&2

  for c in $(seq 0 $((${#grid[@]} - 1))) unmarked; do
    if [[ $c == unmarked ]]; then attack=unmarked param=-; else IFS='|' read -r attack param _ _ <<<"${grid[c]}"; fi
    for ((k = 0; k < nkeys; k++)); do cat "$dir/r.$c.$k.json"; done >"$dir/cell.$c"
    row=$(jq -rs '
      def num: if . == null then "nan" else (. * 1000 | round / 1000 | tostring) end;
      [.[] | .z | select(. != null)] as $z
      | (map(select(.detected)) | length) as $d
      | [length, $d, ($d / length * 1000 | round / 1000),
         (if $z == [] then null else ($z | add / length) end | num),
         (if $z == [] then null else ($z | min) end | num),
         (map(select(.error != null)) | length)] | map(tostring) | join(",")' "$dir/cell.$c")
    csv_row liris.csv "$name" "$attack" "$param" "$row"
    jq -rs --arg m "$name" --arg a "$attack" --arg p "$param" '
      to_entries[] | [$m, $a, $p, (.key | tostring), (.value.detected | tostring), (.value.z // "nan" | tostring),
        (.value.level // "nan" | tostring), ("\"" + ((.value.error // "") | gsub("\""; "\"\"")) + "\"")] | join(",")' \
      "$dir/cell.$c" >>"$WORK/liris_keys.csv"
    echo "liris: $name: $attack $param: $row" >&2
  done
  rm -f "$dir"/m.*."$ext"
  echo "liris: $name: done in $((SECONDS - t0)) s" >&2
done < <(mesh_list)
csv_end liris_marked.csv
csv_end liris_keys.csv
csv_end liris.csv
plot liris.gp -e "ncells=$((${#grid[@]} + 1))" -e "nkeys=$nkeys"
