#!/usr/bin/env bash
# Installs the Debian packages and npm packages wm needs (run as root on Debian 12, or with sudo).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libtbb-dev libcli11-dev nlohmann-json3-dev libstb-dev libtinygltf-dev
  libdraco-dev libopenmesh-dev libboost-math-dev libsodium-dev doctest-dev
  # The experiments of pipelines/ (docs/results.md): JSON in shell, plots, headless renders.
  jq gnuplot-nox fonts-dejavu-core f3d xvfb xauth libgl1-mesa-dri
  # The fuzz targets of fuzz/ (.ci/run, docs/reliability.md): clang with libFuzzer's runtime.
  clang libclang-rt-14-dev
)
# Node.js runs the glTF validator; a machine may already have it from elsewhere (with its own npm).
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [[ $(id -u) -eq 0 ]] || SUDO=sudo
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The Khronos glTF validator, used by the tests (versions pinned in package-lock.json).
if [[ -f package-lock.json ]]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
