#!/usr/bin/env bash
# Paper §6.2, Table 2: the actual false-alarm rate of the detector over many random keys on
# unmarked meshes, at target P_f = 1e-2 and 1e-3, for levels 1-3, with our exact threshold
# (cells shared by several coefficients accounted for) and the paper's eq. 19 side by side, for
# both features (modulus: the paper's |w|; residual: the default, docs/detection.md). Also the
# blob's finest level, where many coefficients share cells and eq. 19 goes wrong, and the test
# of all levels combined (level "all", --level-test combined, exact threshold).
# Output: results/table2.csv (column feature last), results/table2.png.
source "$(dirname "$0")/common.sh"

keys=10000
[[ $QUICK == 1 ]] && keys=500

# The paper's Table 2 (bunny and Venus; we put its bunny column beside our bunny).
paper_rate() {
  case "$1:$2:$3" in
    bunny:3:0.01) echo 0.0343 ;; bunny:2:0.01) echo 0.0135 ;; bunny:1:0.01) echo 0.0111 ;;
    bunny:3:0.001) echo 0.0084 ;; bunny:2:0.001) echo 0.0018 ;; bunny:1:0.001) echo 0.0011 ;;
    *) echo "" ;;
  esac
}

csv_begin table2.csv "mesh,level,n,cells,keys,pf,threshold,over,rate,rate_low95,rate_high95,paper_rate,feature"

# 95 % binomial band of the rate a calibrated detector would show with this many keys.
band_of() { awk -v p="$1" -v k="$keys" 'BEGIN { s = sqrt(p * (1 - p) / k); lo = p - 1.96 * s; if (lo < 0) lo = 0; printf "%.6g,%.6g", lo, p + 1.96 * s }'; }
while IFS=$'\t' read -r name path; do
  j=$(levels_of "$path")
  levels=""
  for l in 1 2 3; do ((l <= j - 1)) && levels+=" $l"; done
  [[ $name == blob && $QUICK != 1 ]] && levels+=" $((j - 1))"
  for l in $levels; do
    one=$(detect "$path" "exp:table2" "$l" 1e-2)
    n=$(field "$one" n)
    cells=$(field "$one" cells)
    for pf in 0.01 0.001; do
      for feature in modulus residual; do
        for mode in exact paper; do
          r=$(wm detect --json --random-keys "$keys" --seed 1 --pf "$pf" --level "$l" --threshold "$mode" --feature "$feature" "$path")
          over=$(field "$r" over_threshold)
          csv_row table2.csv "$name" "$l" "$n" "$cells" "$keys" "$pf" "$mode" "$over" "$(field "$r" rate)" "$(band_of "$pf")" \
            "$(paper_rate "$name" "$l" "$pf")" "$feature"
          echo "table2: $name l=$l pf=$pf $feature $mode: $over of $keys over the threshold" >&2
        done
      done
    done
  done
  # Every level in one test (exact threshold): n summed over the levels, cells their union.
  all=$(wm detect --json --key exp:table2 --level-test combined "$path" || true)
  for pf in 0.01 0.001; do
    for feature in modulus residual; do
      r=$(wm detect --json --random-keys "$keys" --seed 1 --pf "$pf" --level-test combined --feature "$feature" "$path")
      over=$(field "$r" over_threshold)
      csv_row table2.csv "$name" all "$(field "$all" n)" "$(field "$all" cells)" "$keys" "$pf" exact "$over" "$(field "$r" rate)" \
        "$(band_of "$pf")" "" "$feature"
      echo "table2: $name all levels combined pf=$pf $feature: $over of $keys over the threshold" >&2
    done
  done
done < <(mesh_list)
csv_end table2.csv
plot table2.gp
