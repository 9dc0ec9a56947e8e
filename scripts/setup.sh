#!/usr/bin/env bash
# Installs what wm needs on Debian 12 (run as root, or with sudo). Idempotent.
#   scripts/setup.sh           the packages to build and run wm (the library and the tools)
#   scripts/setup.sh --tests   also what the test suite uses: Node.js and the npm glTF tools
#                              (package-lock.json), python3, and the experiments' packages
#                              (pipelines/setup.sh), since the suite runs their quick form
#   bench/setup.sh             the benchmark's reference programs (meshlabserver, Xvfb)
set -euo pipefail
cd "$(dirname "$0")/.."

tests=0
case "${1:-}" in
  "") ;;
  --tests) tests=1 ;;
  *) echo "usage: scripts/setup.sh [--tests]" >&2; exit 2 ;;
esac

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libtbb-dev libcli11-dev nlohmann-json3-dev libtinygltf-dev
  libdraco-dev libmeshoptimizer-dev libopenmesh-dev libboost-math-dev libsodium-dev doctest-dev
)
if ((tests)); then
  # python3 (scripts/function_lengths.py); a one-node Slurm cluster on localhost for the cluster
  # pipeline's test (pipelines/slurm/, docs/cluster.md), started by the test itself.
  packages+=(python3 slurm-wlm munge)
  # GNU time: the peak memory of each command in the benchmark script's quick test (bench/run.py).
  packages+=(time)
  # The tools' tests: man pages rendered (man -l), bash and zsh completions run.
  packages+=(man-db groff-base zsh)
  # The fuzz targets of fuzz/ (docs/reliability.md): clang with libFuzzer's runtime.
  packages+=(clang libclang-rt-14-dev)
  # scripts/check_format.sh (the format test): the clang-format of the same release as clang.
  packages+=(clang-format-14)
  # Node.js runs the glTF validator; a machine may already have it from elsewhere (with its own npm).
  command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
fi

# shellcheck source=scripts/apt_install.sh
source scripts/apt_install.sh
apt_install "${packages[@]}"

if ((tests)); then
  ./pipelines/setup.sh
  # The Khronos glTF validator, glTF-Transform and gltfpack (versions pinned in package-lock.json).
  npm ci --no-audit --no-fund --loglevel=error
fi
