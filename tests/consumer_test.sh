#!/usr/bin/env bash
# Installs the build into a temporary prefix, builds examples/consumer against it with only
# find_package(wm CONFIG REQUIRED) and wm::wm, and runs it on the bundled sample: it must mark
# the mesh and detect the mark. Usage: consumer_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$src/examples/consumer" -B "$tmp/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/build" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; exit 1; }
out=$("$tmp/build/mark_and_detect" "$src/data/blob.obj" "consumer key")
echo "$out"
[[ $out == *"detected yes"* ]]
