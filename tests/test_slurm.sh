#!/usr/bin/env bash
# tests/test_slurm.sh SOURCE_DIR TOOL_DIR — the cluster pipeline of pipelines/slurm/ on a real
# one-node Slurm cluster started on localhost for the test (issue 14, docs/cluster.md).
#
# A library of 24 files (two bundled meshes in six formats, under four folders, four of them the
# 82k-face blob) is marked as an array of 4 tasks:
#   A  run-local.sh without Slurm: the reference outputs (all cores);
#   B  the array under Slurm (1 cpu per task), with one library file damaged before the run, so
#      that one task fails; the merge lists exactly that shard; the file is repaired and only
#      that shard is resubmitted (--array=INDEX); the merged report is then complete (one ok
#      line per file) and the outputs equal A's byte for byte (results do not depend on the
#      thread count);
#   C  the array again, with one task cancelled by scancel in the middle of its shard: the
#      outputs already there are whole (equal to A's), the rest are missing; the shard is
#      resubmitted, and outputs and merged report equal A's byte for byte;
#   verify: wm-detect as an array on B's outputs finds every mark (on the unmarked library, none);
#   re-runs: a second run of complete shards changes nothing (same modification times);
#   key file readable by others: refused by the task and by the submission.
# Exit 0 passed, 1 failed, 77 skipped (slurm-wlm or munge not installed).
set -uo pipefail
export LC_ALL=C
SRC=$(cd "${1:?usage: test_slurm.sh SOURCE_DIR TOOL_DIR}" && pwd)
BIN=$(cd "${2:?usage: test_slurm.sh SOURCE_DIR TOOL_DIR}" && pwd)
P=$SRC/pipelines/slurm

for p in slurmctld slurmd munged sbatch; do
  if ! command -v "$p" >/dev/null && ! PATH=$PATH:/usr/sbin command -v "$p" >/dev/null; then
    echo "SKIPPED: $p not found: the Slurm test needs Debian's slurm-wlm and munge (scripts/setup.sh installs them)"
    exit 77
  fi
done
export PATH=$PATH:/usr/sbin

T=$(mktemp -d "${TMPDIR:-/tmp}/wm-slurm-test.XXXXXX")
PASSED=0 FAILED=0
# The pids of the processes whose command line names the test's folder (its daemons, its jobs).
leftovers() {
  local f pid
  for f in /proc/[0-9]*/cmdline; do
    pid=${f#/proc/}; pid=${pid%/cmdline}
    [[ $pid != "$$" ]] && tr '\0' ' ' < "$f" 2>/dev/null | grep -qF -- "$T/" && echo "$pid"
  done
  return 0
}
cleanup() {
  "$P/localhost-cluster.sh" stop "$T/cluster" || true
  local pid
  for pid in $(leftovers); do kill -KILL "$pid" 2>/dev/null; done
  if ((FAILED)); then
    echo "--- logs (kept in $T) ---"
    tail -n 5 "$T"/job*/logs/* "$T"/cluster/log/*.log 2>/dev/null | tail -n 80
  else
    rm -rf "$T"
  fi
}
trap cleanup EXIT
trap 'exit 1' INT TERM

START=$SECONDS
check() {  # check DESCRIPTION COMMAND...
  local what=$1; shift
  if "$@"; then PASSED=$((PASSED + 1)); echo "ok: $what [$((SECONDS - START)) s]"; else FAILED=$((FAILED + 1)); echo "FAILED: $what [$((SECONDS - START)) s]"; fi
}
fatal() { echo "FATAL: $*"; FAILED=$((FAILED + 1)); echo "$PASSED passed, $FAILED failed"; exit 1; }

# ---- the library --------------------------------------------------------------------------
make_library() {
  local lib=$T/library d f
  mkdir -p "$lib"
  for d in a b c d; do
    mkdir -p "$lib/$d"
    for f in obj ply off stl glb; do
      "$BIN/wm-attack" --quiet --format "$f" -o "$lib/$d/cube.$f" "$SRC/data/cube_subd.obj" translate --by 0,0,0 || return 1
    done
  done
  "$BIN/wm-attack" --quiet --format ply -o "$lib/a/blob.ply" "$SRC/data/blob.obj" translate --by 0,0,0 &&
    "$BIN/wm-attack" --quiet --format glb -o "$lib/b/blob.glb" "$SRC/data/blob.obj" translate --by 0,0,0 &&
    cp "$SRC/data/blob.obj" "$lib/c/blob.obj" && cp "$SRC/data/blob.obj" "$lib/blob.obj"
}
make_library || fatal "cannot make the library"
printf 'cluster-test-key\n' > "$T/key" && chmod 600 "$T/key"
NFILES=$(find "$T/library" -type f | wc -l)
check "library of $NFILES files (>= 20)" test "$NFILES" -ge 20

manifest() {  # manifest NAME OUT [more options]
  local name=$1 out=$2; shift 2
  "$P/wm-manifest.sh" --step mark --library "$T/library" --out "$out" --key-file "$T/key" --work "$T/$name" \
    --shards 4 --balance faces --wm-bin "$BIN" "$@"
}

# ---- A: the same shards without Slurm -------------------------------------------------------
manifest jobA "$T/outA" || fatal "manifest failed"
check "4 shard files" test "$(ls "$T/jobA/shards/"*.txt | wc -l)" -eq 4
check "every file in exactly one shard" \
  test "$(cat "$T"/jobA/shards/*.txt | sort | uniq | wc -l)" -eq "$NFILES" -a "$(cat "$T"/jobA/shards/*.txt | wc -l)" -eq "$NFILES"
check "shards balanced by faces: one blob each" \
  test "$(grep -l blob "$T"/jobA/shards/*.txt | wc -l)" -eq 4
"$P/run-local.sh" "$T/jobA" --jobs 2 > "$T/A.summary" 2> "$T/A.err"
check "run-local.sh: every file done" grep -q "^every file done" "$T/A.summary"
check "run-local.sh: $NFILES outputs" test "$(find "$T/outA" -type f | wc -l)" -eq "$NFILES"

snapshot() { (cd "$1" && find . -type f -printf '%p %T@ %s\n' | sort); }
snapshot "$T/outA" > "$T/A.before"
"$P/run-local.sh" "$T/jobA" > /dev/null 2> "$T/A2.err"
snapshot "$T/outA" > "$T/A.after"
check "a second run does nothing (outputs untouched)" cmp -s "$T/A.before" "$T/A.after"
check "a second run processes no file" test "$(grep -c '(0 processed now)' "$T/A2.err")" -eq 4

# ---- the cluster ----------------------------------------------------------------------------
eval "$("$P/localhost-cluster.sh" start "$T/cluster")" || fatal "the localhost cluster did not start"
check "cluster up: one idle node" test "$(sinfo -h -o %t)" = idle

# Waits until none of the given jobs is queued or running (120 s at most).
wait_jobs() {
  local i
  for ((i = 0; i < 240; i++)); do
    [[ -z $(squeue -h -j "$1" -o %i 2>/dev/null) ]] && return 0
    sleep 0.5
  done
  echo "jobs $1 still queued after 120 s:"; squeue
  return 1
}
submit() { "$P/wm-submit.sh" "$@" --cpus-per-task=1 2>> "$T/submit.err"; }
same_outputs() { diff -r -q "$1" "$2" > /dev/null; }
# The reports of two runs, outputs folder renamed and the input stamps (modification times) left out.
reports_equal() {
  cmp -s <(jq -c 'del(.stamp)' "$T/$1/report.jsonl" | sed "s|$T/$2/|OUT/|g") \
         <(jq -c 'del(.stamp)' "$T/$3/report.jsonl" | sed "s|$T/$4/|OUT/|g")
}

# ---- B: a failing task, resubmitted alone ---------------------------------------------------
manifest jobB "$T/outB" || fatal "manifest B failed"
victim=$(head -n 1 "$T/jobB/shards/0002.txt")
cp -p "$T/library/$victim" "$T/victim.orig"
printf 'not a mesh\n' > "$T/library/$victim"
read -r job merge < <(submit "$T/jobB") || fatal "sbatch failed"
check "array B submitted" test -n "$job" -a -n "$merge"
wait_jobs "$job,$merge" || fatal "array B did not finish"
check "merge ran after the array (afterany) and wrote the summary" test -s "$T/jobB/summary.txt"
check "the merge lists exactly the failed shard 2" test "$(cat "$T/jobB/failed-shards.txt")" = 2
check "the failed file's error is in the report" \
  test "$(jq -r 'select(.status == "error") | .file' "$T/jobB/report.jsonl")" = "$T/library/$victim"
check "task 2's log names the damaged file" grep -q "$victim" "$T/jobB/logs/${job}_2.out"
cp "$T/victim.orig" "$T/library/$victim" && touch "$T/library/$victim"
read -r job2 merge2 < <(submit "$T/jobB" --array=2) || fatal "resubmission failed"
wait_jobs "$job2,$merge2" || fatal "resubmission of shard 2 did not finish"
check "after resubmitting --array=2: no failed shard" test -z "$(cat "$T/jobB/failed-shards.txt")"
check "merged report complete: one ok line per file" \
  test "$(jq -c 'select(.status == "ok")' "$T/jobB/report.jsonl" | wc -l)" -eq "$NFILES" -a "$(wc -l < "$T/jobB/report.jsonl")" -eq "$NFILES"
check "the resubmitted task redid only the repaired file" grep -q '(1 processed now)' "$T/jobB/logs/${job2}_2.out"
check "cluster outputs (1 thread) equal run-local's (all cores) byte for byte" same_outputs "$T/outA" "$T/outB"
check "no staging folder left" test ! -e "$T/outB/.wm-stage"

# ---- C: a task cancelled in the middle, resubmitted ----------------------------------------
# One file per chunk, so that the task has finished files and files to do for a while.
manifest jobC "$T/outC" --chunk 1 || fatal "manifest C failed"
read -r job merge < <(submit "$T/jobC") || fatal "sbatch C failed"
killed="" i=0
while ((i++ < 1200)) && [[ -z $killed ]]; do
  for k in 0 1 2 3; do
    # The first task with at least one finished file and more to do is cancelled (the files are
    # counted with builtins: this loop polls every 0.1 s).
    r=$T/jobC/reports/000$k.jsonl
    [[ -s $r ]] || continue
    mapfile -t lines < "$r"; mapfile -t files < "$T/jobC/shards/000$k.txt"
    if ((${#lines[@]} < ${#files[@]})); then scancel "${job}_$k" && killed=$k; break; fi
  done
  sleep 0.1
done
check "a task was cancelled in the middle of its shard" test -n "$killed"
wait_jobs "$job,$merge" || fatal "array C did not finish"
done_c=$(wc -l < "$T/jobC/reports/000$killed.jsonl")
check "the cancelled shard is incomplete ($done_c of $(wc -l < "$T/jobC/shards/000$killed.txt") files)" \
  test "$done_c" -lt "$(wc -l < "$T/jobC/shards/000$killed.txt")"
check "the merge lists the cancelled shard" test "$(cat "$T/jobC/failed-shards.txt")" = "$killed"
whole=1
while IFS= read -r f; do cmp -s "$T/outC/$f" "$T/outA/$f" || whole=0; done < <(cd "$T/outC" && find . -path ./.wm-stage -prune -o -type f -print)
check "after the kill every output present is whole (equal to A's)" test "$whole" = 1
read -r job2 merge2 < <(submit "$T/jobC" --array="$killed") || fatal "resubmission C failed"
wait_jobs "$job2,$merge2" || fatal "resubmission C did not finish"
check "after resubmission: no failed shard" test -z "$(cat "$T/jobC/failed-shards.txt")"
check "killed and resubmitted: outputs equal the uninterrupted run byte for byte" same_outputs "$T/outA" "$T/outC"
check "killed and resubmitted: merged report equals the uninterrupted run's" reports_equal jobA outA jobC outC

# ---- verify: wm-detect as an array ----------------------------------------------------------
# The tools may end their --json output with a summary object: a wm-detect that does so.
mkdir -p "$T/bin"
ln -s "$BIN"/wm-* "$T/bin/" && rm "$T/bin/wm-detect"
printf '#!/bin/sh\n"%s/wm-detect" "$@"; rc=$?; echo '"'"'{"summary":{"files":0}}'"'"'; exit $rc\n' "$BIN" > "$T/bin/wm-detect"
chmod +x "$T/bin/wm-detect"
"$P/wm-manifest.sh" --step verify --library "$T/outB" --key-file "$T/key" --work "$T/jobV" --shards 4 --wm-bin "$T/bin" 2> /dev/null ||
  fatal "verify manifest failed"
read -r job merge < <(submit "$T/jobV") || fatal "sbatch verify failed"
wait_jobs "$job,$merge" || fatal "verify array did not finish"
check "verify: one line per marked file" test "$(wc -l < "$T/jobV/report.jsonl")" -eq "$NFILES"
check "verify: every output detected" \
  test "$(jq -c 'select(.detected == true)' "$T/jobV/report.jsonl" | wc -l)" -eq "$NFILES"
check "verify: the tools' trailing summary objects are left out" bash -c "! grep -q summary '$T/jobV/report.jsonl'"
# A file the tool reports on stderr only: its record is made from that message.
mkdir -p "$T/suspects"
cp "$T/outB/a/cube.ply" "$T/suspects/" && printf 'solid x\n' > "$T/suspects/broken.stl"
"$P/wm-manifest.sh" --step verify --library "$T/suspects" --key-file "$T/key" --work "$T/jobS" --shards 1 --wm-bin "$BIN" 2> /dev/null &&
  "$P/run-local.sh" "$T/jobS" > /dev/null 2>&1
check "verify: a broken suspect is an error record with the tool's message, the other detected" \
  test "$(jq -r '"\(.file | sub(".*/"; "")) \(.status // "ok") \(.detected // "-") \(.error // "" | startswith("'"$T"'/suspects/broken.stl:"))"' "$T/jobS/report.jsonl" | tr '\n' ' ')" \
       = "broken.stl error - true cube.ply ok true false "
mapfile -t unmarked < <(find "$T/library" -type f | sort)
"$BIN/wm-detect" --quiet --json --key-file "$T/key" "${unmarked[@]}" > "$T/unmarked.jsonl" 2> /dev/null
check "verify: no mark found in the unmarked library" \
  test "$(jq -c 'select(.detected == false)' "$T/unmarked.jsonl" | wc -l)" -eq "$NFILES"

# ---- the key file ---------------------------------------------------------------------------
chmod 644 "$T/key"
"$P/wm-task.sh" "$T/jobA" 0 2> "$T/key.err"; code=$?
check "a key file readable by others is refused by the task (exit 2)" test "$code" -eq 2
check "... with a message naming it" grep -q "$T/key: key file has mode 644" "$T/key.err"
"$P/wm-submit.sh" "$T/jobA" > /dev/null 2>&1; code=$?
check "... and by the submission" test "$code" -eq 2
chmod 600 "$T/key"
check "no key on any command line of the jobs" bash -c "! grep -rq cluster-test-key '$T'/job*/job.conf '$T'/job*/logs"

# ---- the end: the cluster stopped, nothing left running ------------------------------------
"$P/localhost-cluster.sh" stop "$T/cluster"
check "the cluster stops: no daemon or job of the test left running" test -z "$(leftovers)"

echo "$PASSED passed, $FAILED failed"
((FAILED == 0))
