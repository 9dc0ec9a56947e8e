#!/usr/bin/env bash
# The reference programs of bench/run.py (docs/benchmarks.md), for the machines that run the
# benchmark only (not every user's or the test suite's): MeshLab's meshlabserver (Debian 12:
# meshlab 2020.09) and the X server it needs for its OpenGL context (Xvfb), and GNU time (the
# peak memory of each command). gltf-transform comes from the project's npm packages
# (scripts/setup.sh --tests). Debian 12, as root or with sudo. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/apt_install.sh
source scripts/apt_install.sh
apt_install meshlab xvfb xauth time python3
