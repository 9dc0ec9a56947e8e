#!/usr/bin/env bash
# Runs the libFuzzer targets of fuzz/ (docs/reliability.md).
#
#   fuzz/run.sh [-t SECONDS] [-j JOBS] [-b BUILD_DIR] [-x "LIBFUZZER ARGS"] [TARGET...]
#
# Each target first replays its seed corpus (fuzz/corpus/<target>/) and its regression inputs
# (fuzz/regressions/<target>/), then fuzzes for SECONDS (default 30: the smoke run of .ci/run;
# give -t 600 for the 10-minute runs of docs/reliability.md) with its dictionary. New inputs go
# to a scratch folder (BUILD_DIR/fuzz-work/<target>), never into the repository's corpus; a crash,
# leak, timeout (25 s for one input) or out-of-memory (2 GB) is saved to
# BUILD_DIR/fuzz-work/<target>/artifacts/ and makes the script exit 1. JOBS targets run at once
# (default 1). Without TARGET: every target. Prints one line per target: executions, coverage.
# -x passes more libFuzzer arguments, e.g. -x "-fork=1 -ignore_crashes=1 -ignore_timeouts=1" to
# go on after a finding (to measure a target that has an open one, fuzz/regressions/open/).
# Build first: CC=clang CXX=clang++ cmake -S . -B build-fuzz -DWM_FUZZ=ON -DWM_BUILD_TESTS=OFF
#   -DWM_BUILD_BENCH=OFF && cmake --build build-fuzz --target fuzz
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=30 jobs=1 build=build-fuzz extra=""
while getopts "t:j:b:x:" opt; do
  case $opt in
    t) seconds=$OPTARG ;;
    j) jobs=$OPTARG ;;
    b) build=$OPTARG ;;
    x) extra=$OPTARG ;;
    *) echo "usage: fuzz/run.sh [-t SECONDS] [-j JOBS] [-b BUILD_DIR] [TARGET...]" >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(obj ply off stl gltf glb draco meshopt wmc chain_ply chain_glb)

dict_of() {
  case $1 in
    obj) echo fuzz/dict/obj.dict ;;
    ply|chain_ply) echo fuzz/dict/ply.dict ;;
    off) echo fuzz/dict/off.dict ;;
    stl) echo fuzz/dict/stl.dict ;;
    gltf|glb|chain_glb) echo fuzz/dict/json.dict ;;
    *) echo "" ;;
  esac
}

run_one() {
  local t=$1 bin="$build/fuzz/fuzz_$1" work="$build/fuzz-work/$1"
  [ -x "$bin" ] || { echo "$t: $bin is not built" >&2; return 1; }
  rm -rf "$work" && mkdir -p "$work/corpus" "$work/artifacts"
  local dict; dict=$(dict_of "$t")
  local seeds=("fuzz/corpus/$t")
  [ -d "fuzz/regressions/$t" ] && seeds+=("fuzz/regressions/$t")
  local args=(-max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 -print_final_stats=1
              -artifact_prefix="$work/artifacts/")
  [ -n "$dict" ] && args+=(-dict="$dict")
  # shellcheck disable=SC2206
  [ -n "$extra" ] && args+=($extra)
  local status=0
  "$bin" "${args[@]}" "$work/corpus" "${seeds[@]}" > "$work/log" 2>&1 || status=$?
  local execs cov
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/log" | tail -1 | grep -o '[0-9]*$' || true)
  cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$work/log" | tail -1 || true)
  # libFuzzer also saves inputs slower than 10 s (slow-unit-*): wall time on a loaded machine, not
  # a finding (a finding is a crash, leak, timeout or out-of-memory artifact); they are reported.
  local slow; slow=$(ls "$work/artifacts/" | grep -c '^slow-unit-' || true)
  if [ $status -ne 0 ] || ls "$work/artifacts/" | grep -qv '^slow-unit-'; then
    echo "$t: FAILED (exit $status) after ${execs:-?} executions; log $work/log; artifacts:" $(ls "$work/artifacts/")
    grep -m3 -E "ERROR|runtime error|wm fuzz finding" "$work/log" || true
    return 1
  fi
  echo "$t: ok, ${execs:-?} executions in ${seconds} s, ${cov:-cov ?}, corpus $(ls "$work/corpus" | wc -l) new inputs, $slow slow (> 10 s) inputs"
}

export -f run_one dict_of
export build seconds extra
failed=0
printf '%s\n' "${targets[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {}' || failed=1
exit $failed
