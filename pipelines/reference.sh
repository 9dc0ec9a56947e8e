#!/usr/bin/env bash
# pipelines/reference.sh — the table of docs/reference.md: reference detection (wm-detect
# --reference) after connectivity attacks, each followed by a random similarity and a 20 % crop.
#
#   pipelines/reference.sh [OUT.csv]      (default results/reference.csv)
#
# Meshes: data/blob.obj and, when ../shared/data is there, the semi-regular bunny remesh
# (multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj). Each is marked (γ default)
# with a fixed key; the marked copy and the unmarked original go through the same attack; both are
# read against the MARKED file as REF: z of the true key (marked: must be detected; unmarked: must
# not be), and for the unmarked copy the rate of 2,000 random keys over the threshold at
# P_f = 1e-2 at the mark's level (one test: expected 0.01, binomial 3σ band [0.0033, 0.0167]).
# Environment: WM_BIN (default build/), RESAMPLE (normal, detail or closest; default normal),
# REF (marked or original: which file is the reference; default marked), ATTACKS (the attacks to
# run, space-separated; default every one: the simplifiers, loop, sqrt3 and remesh).
set -euo pipefail
export LC_ALL=C
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BIN=${WM_BIN:-$ROOT/build}
OUT=${1:-$ROOT/results/reference.csv}
RESAMPLE=${RESAMPLE:-normal}
REF=${REF:-marked}
ATTACKS=${ATTACKS:-simplify10 simplify30 simplify50 simplify70 gltf-transform-simplify gltfpack-si0.5 gltfpack-si0.2 loop sqrt3 remesh}
KEY="reference pipeline key"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$(dirname "$OUT")"

meshes=("blob:$ROOT/data/blob.obj")
bunny=$ROOT/../shared/data/multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj
[[ -f $bunny ]] && meshes+=("bunny:$bunny")

# attack NAME IN OUT: the connectivity attack, then similarity (seed 7) and a 20 % crop.
attack() {
  local name=$1 in=$2 out=$3 mid=$tmp/mid.obj
  case $name in
    simplify10) "$BIN/wm-attack" simplify --ratio 0.9 "$in" -o "$mid" ;;
    simplify30) "$BIN/wm-attack" simplify --ratio 0.7 "$in" -o "$mid" ;;
    simplify50) "$BIN/wm-attack" simplify --ratio 0.5 "$in" -o "$mid" ;;
    simplify70) "$BIN/wm-attack" simplify --ratio 0.3 "$in" -o "$mid" ;;
    loop) "$BIN/wm-attack" subdivide --scheme loop "$in" -o "$mid" ;;
    sqrt3) "$BIN/wm-attack" subdivide --scheme sqrt3 "$in" -o "$mid" ;;
    remesh) "$BIN/wm-remesh" -q "$in" -o "$mid" ;;
    gltf-transform-simplify | gltfpack-si0.5 | gltfpack-si0.2)
      "$BIN/wm-attack" scale --factor 1 "$in" --format glb -o "$tmp/in.glb"
      case $name in
        gltf-transform-simplify) (cd "$ROOT" && npx gltf-transform simplify "$tmp/in.glb" "$tmp/out.glb" --ratio 0.5 --error 0.01) >/dev/null ;;
        gltfpack-si0.5) (cd "$ROOT" && npx gltfpack -i "$tmp/in.glb" -o "$tmp/out.glb" -si 0.5 -noq) >/dev/null ;;
        gltfpack-si0.2) (cd "$ROOT" && npx gltfpack -i "$tmp/in.glb" -o "$tmp/out.glb" -si 0.2 -noq) >/dev/null ;;
      esac
      mid=$tmp/out.glb ;;
  esac
  "$BIN/wm-attack" -q chain "similarity --seed 7" "crop --fraction 0.2" "$mid" --format obj -o "$out"
}

echo "mesh,attack,faces,z_marked,detected,icp_iterations,icp_residual,resampled,z_unmarked_true_key,random_keys,rate_pf_1e-2" >"$tmp/out.csv"
for entry in "${meshes[@]}"; do
  name=${entry%%:*} src=${entry#*:}
  "$BIN/wm-embed" -q --key "$KEY" "$src" -o "$tmp/$name.marked.obj"
  level=$("$BIN/wm-detect" -q --json --key "$KEY" "$tmp/$name.marked.obj" | jq -r .level)
  ref=$tmp/$name.marked.obj
  [[ $REF == original ]] && ref=$src
  for a in $ATTACKS; do
    attack "$a" "$tmp/$name.marked.obj" "$tmp/m.obj"
    attack "$a" "$src" "$tmp/u.obj"
    faces=$(grep -c '^f ' "$tmp/m.obj")
    m=$("$BIN/wm-detect" -q --json --key "$KEY" --resample "$RESAMPLE" --reference "$ref" "$tmp/m.obj" || true)
    u=$("$BIN/wm-detect" -q --json --key "$KEY" --resample "$RESAMPLE" --level "$level" --pf 1e-2 --reference "$ref" "$tmp/u.obj" || true)
    r=$("$BIN/wm-detect" -q --json --random-keys 2000 --resample "$RESAMPLE" --level "$level" --pf 1e-2 --reference "$ref" "$tmp/u.obj")
    echo "$name,$a,$faces,$(jq -r '[.z,.detected,.icp_iterations,.icp_residual,.resampled]|map(tostring)|join(",")' <<<"$m"),$(jq -r .z <<<"$u"),2000,$(jq -r .rate <<<"$r")" | tee -a "$tmp/out.csv"
  done
done
mv "$tmp/out.csv" "$OUT"
