#!/usr/bin/env bash
# bench.sh [--copies N] [--threads T] [--wm-bin DIR] MESH... — the throughput of one array task
# on this machine (docs/cluster.md, "Throughput"): for each MESH, a shard of N copies (default 8)
# is marked, then verified, by wm-task.sh with T threads (default 1, what --cpus-per-task=1
# gives), exactly as an array task would. Prints one row per mesh and step: faces per file,
# files, wall seconds, CPU seconds, files/s and faces/s of wall time. Run it on a compute node
# (srun --cpus-per-task=T bench.sh ...) to size an array there. Exit: 0, 2 usage, 1 a step failed.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

main() {
  local copies=8 threads=1 bin meshes=()
  bin=$(cd "$WM_SLURM_DIR/../.." && pwd)/build
  while (($#)); do
    case $1 in
      --copies) copies=${2:?}; shift ;; --threads) threads=${2:?}; shift ;; --wm-bin) bin=${2:?}; shift ;;
      -*) die 2 "unknown option $1" ;; *) meshes+=("$1") ;;
    esac
    shift
  done
  ((${#meshes[@]})) || die 2 "usage: bench.sh [--copies N] [--threads T] [--wm-bin DIR] MESH..."
  local m name i ext step work rc=0
  t=$(mktemp -d "${TMPDIR:-/tmp}/wm-bench.XXXXXX")
  trap 'rm -rf "$t"' EXIT  # t is global: the trap runs after main has returned
  printf 'bench\n' > "$t/key" && chmod 600 "$t/key"
  printf '%-28s %-7s %9s %6s %8s %8s %8s %10s\n' mesh step faces files seconds cpu-s files/s faces/s
  for m in "${meshes[@]}"; do
    [[ -f $m ]] || die 2 "$m: not found"
    name=$(basename "${m%.*}") ext=${m##*.}
    mkdir -p "$t/lib/$name"
    for ((i = 0; i < copies; i++)); do cp "$m" "$t/lib/$name/$i.$ext"; done
    for step in mark verify; do
      work=$t/job-$name-$step
      if [[ $step == mark ]]; then
        "$WM_SLURM_DIR/wm-manifest.sh" --step mark --library "$t/lib/$name" --out "$t/out/$name" --key-file "$t/key" \
          --work "$work" --shards 1 --balance faces --wm-bin "$bin" 2> /dev/null || die 1 "$m: manifest failed"
      else
        "$WM_SLURM_DIR/wm-manifest.sh" --step verify --library "$t/out/$name" --key-file "$t/key" \
          --work "$work" --shards 1 --balance faces --wm-bin "$bin" 2> /dev/null || die 1 "$m: manifest failed"
      fi
      WM_THREADS=$threads "$WM_SLURM_DIR/wm-task.sh" "$work" 0 2> /dev/null || rc=1
      awk -v m="$name" -v s="$step" '{ for (i = 1; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
        w = v["seconds"] + 0; printf "%-28s %-7s %9d %6d %8.2f %8.2f %8.2f %10.0f\n", m, s, v["faces"] / v["files"], v["files"], w, v["cpu"], v["files"] / w, v["faces"] / w }' \
        "$work/reports/0000.run"
    done
  done
  return "$rc"
}

main "$@"
