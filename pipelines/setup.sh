#!/usr/bin/env bash
# Installs the packages of the experiments (docs/results.md): JSON in shell (jq), plots
# (gnuplot and a font), headless renders (f3d under Xvfb). Debian 12, as root or with sudo.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/apt_install.sh
source scripts/apt_install.sh
apt_install jq gnuplot-nox fonts-dejavu-core f3d xvfb xauth libgl1-mesa-dri
