# pipelines/common.sh — sourced by every experiment script of pipelines/ (docs/results.md).
#
# Environment (all optional):
#   WM_BIN       folder of the built tools (default: build/ of this checkout)
#   QUICK=1      the reduced form run by the test suite: bundled meshes only, fewer points and
#                keys; results go to results/quick/ unless RESULTS is set
#   RESULTS      where CSV and PNG files are written (default: results/, or results/quick/)
#   SHARED_DATA  the shared mesh collection (default: ../shared/data beside the checkout); its
#                semi-regular meshes join the bundled ones when it is there
#   MESHES       a space-separated subset of the mesh names (blob cube bunny elephant) to run
#
# Every CSV is written to a temporary file and renamed, so an interrupted run never leaves a
# half-written result; every run is deterministic (fixed keys and seeds).

set -euo pipefail
export LC_ALL=C

WM_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
WM_BIN=${WM_BIN:-$WM_ROOT/build}
QUICK=${QUICK:-0}
if [[ $QUICK == 1 ]]; then RESULTS=${RESULTS:-$WM_ROOT/results/quick}; else RESULTS=${RESULTS:-$WM_ROOT/results}; fi
SHARED_DATA=${SHARED_DATA:-$WM_ROOT/../shared/data}
mkdir -p "$RESULTS"
RESULTS=$(cd "$RESULTS" && pwd)

for tool in wm-embed wm-detect wm-attack wm-compare wm-analyze; do
  [[ -x $WM_BIN/$tool ]] || { echo "${0##*/}: error: $WM_BIN/$tool not found (build first, or set WM_BIN)" >&2; exit 2; }
done
for cmd in jq gnuplot; do
  command -v "$cmd" >/dev/null || { echo "${0##*/}: error: $cmd not found (scripts/setup.sh installs it)" >&2; exit 2; }
done

WORK=$(mktemp -d "${TMPDIR:-/tmp}/wm-exp.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

wm() { local t=$1; shift; "$WM_BIN/wm-$t" --quiet "$@"; }

# The semi-regular meshes of the experiments, one "name<TAB>path" line each. The bundled ones
# always; with QUICK=1 only those. The paper used Caltech's bunny and Venus, which we do not
# have: bunny is a semi-regular remesh of the Stanford bunny (GPL-3.0, used from SHARED_DATA,
# not committed), elephant a Loop-subdivided remesh (MPL-2.0, likewise).
mesh_list() {
  if [[ -n ${MESHES:-} ]]; then
    local name path
    MESHES='' mesh_list | while IFS=$'\t' read -r name path; do
      [[ " $MESHES " == *" $name "* ]] && printf '%s\t%s\n' "$name" "$path"
    done
    return 0
  fi
  printf 'blob\t%s\n' "$WM_ROOT/data/blob.obj"
  printf 'cube\t%s\n' "$WM_ROOT/data/cube_subd.obj"
  [[ $QUICK == 1 ]] && return 0
  local b=$SHARED_DATA/multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj
  local e=$SHARED_DATA/neuralsubdiv-elephant/subd2/001.obj
  [[ -f $b ]] && printf 'bunny\t%s\n' "$b"
  [[ -f $e ]] && printf 'elephant\t%s\n' "$e"
  return 0
}

# wm-analyze --info --json of a mesh, analysed once per run (kept in WORK).
mesh_info() {
  local cache
  cache="$WORK/info.$(printf '%s' "$1" | cksum | cut -d ' ' -f 1)"
  [[ -s $cache ]] || wm analyze --info --json "$1" >"$cache"
  cat "$cache"
}

# J, the number of levels above the base mesh.
levels_of() { mesh_info "$1" | jq -r '.levels'; }

# The robustness cases, "name<TAB>path<TAB>level": every mesh at its paper_level, and the blob
# also at its finer levels up to the one wm-embed picks by default (its level 3 has 1,920
# coefficients only, levels 4 and 5 have 7,680 and 30,720: the paper's level 3 of the Caltech
# meshes must have held thousands). QUICK=1: blob levels 3 and 5 only.
case_list() {
  local name path l j k
  while IFS=$'\t' read -r name path; do
    l=$(paper_level "$path")
    printf '%s\t%s\t%s\n' "$name" "$path" "$l"
    if [[ $name == blob ]]; then
      j=$(levels_of "$path")
      for ((k = l + 1; k <= j - 1; ++k)); do
        [[ $QUICK == 1 && $k != $((j - 1)) ]] && continue
        printf '%s\t%s\t%s\n' "$name" "$path" "$k"
      done
    fi
  done < <(mesh_list)
  return 0
}

# Coefficient count of W^l.
coefficients_of() { mesh_info "$1" | jq -r --argjson l "$2" '.per_level[] | select(.level == $l) | .coefficients'; }

# The paper's level l = 3 (§6.3) where the mesh has it, else its finest coefficient level J-1.
paper_level() {
  local j
  j=$(levels_of "$1")
  if ((j - 1 < 3)); then echo $((j - 1)); else echo 3; fi
}

# mark MESH OUT KEY GAMMA LEVEL [more wm-embed flags]: prints the embed JSON line.
mark() {
  local in=$1 out=$2 key=$3 gamma=$4 level=$5
  shift 5
  wm embed --json --key "$key" --gamma "$gamma" --level "$level" "$@" "$in" -o "$out"
}

# detect FILE KEY LEVEL PF [more wm-detect flags]: prints the detect JSON line whatever the
# verdict (wm-detect exits 1 for absent), or a line with "error" when the file is unreadable
# (an attack that destroyed the semi-regular structure).
detect() {
  local in=$1 key=$2 level=$3 pf=$4
  shift 4
  local out rc=0
  out=$(wm detect --json --key "$key" --level "$level" --pf "$pf" "$@" "$in" 2>"$WORK/detect.err") || rc=$?
  if ((rc <= 1)) && [[ -n $out ]]; then
    echo "$out"
  else
    jq -cn --arg e "$(head -n 1 "$WORK/detect.err")" '{error: $e, detected: false, rho: null, threshold: null, z: null, n: 0}'
  fi
}

# CSV: csv_begin NAME HEADER starts $WORK/NAME; csv_row NAME FIELDS... appends; csv_end NAME
# renames it into RESULTS.
csv_begin() { printf '%s\n' "$2" >"$WORK/$1"; }
csv_row() {
  local name=$1
  shift
  local IFS=,
  printf '%s\n' "$*" >>"$WORK/$name"
}
csv_end() { mv "$WORK/$1" "$RESULTS/$1.tmp" && mv "$RESULTS/$1.tmp" "$RESULTS/$1" && echo "${0##*/}: wrote $RESULTS/$1"; }

# plot SCRIPT.gp [gnuplot -e assignments]: runs a gnuplot script of pipelines/plots with
# `results` set to RESULTS; the script writes its PNG there.
plot() {
  local gp=$1
  shift
  gnuplot -e "results='$RESULTS'" "$@" "$WM_ROOT/pipelines/plots/$gp"
  echo "${0##*/}: plotted $gp"
}

# A JSON field or 'nan' when null/absent.
field() { jq -r --arg f "$2" 'if .[$f] == null then "nan" else .[$f] | tostring end' <<<"$1"; }

# Numeric sequences without seq's locale surprises: fseq FIRST STEP LAST.
fseq() { awk -v a="$1" -v s="$2" -v b="$3" 'BEGIN { for (x = a; x <= b + s / 1e6; x += s) printf "%.6g\n", x }'; }
