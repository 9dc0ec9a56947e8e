#!/usr/bin/env bash
# Checks that the C++ sources of libwm/ tools/ tests/ bench/ fuzz/ examples/ are formatted as
# .clang-format says (clang-format-14, the version scripts/setup.sh installs).
#
#   scripts/check_format.sh [--fix]
#
# Prints each file that differs and how many of its lines would change; exit 1 if any does, 0 if
# none, 2 if clang-format-14 is missing. --fix formats the files in place instead.
set -euo pipefail
cd "$(dirname "$0")/.."
fmt=${CLANG_FORMAT:-clang-format-14}
command -v "$fmt" > /dev/null || { echo "check_format: $fmt not found (scripts/setup.sh --tests installs it)" >&2; exit 2; }
mapfile -t files < <(git ls-files -- 'libwm/*.cpp' 'libwm/*.hpp' 'libwm/*.h' 'tools/*.cpp' 'tools/*.hpp' \
  'tests/*.cpp' 'tests/*.hpp' 'bench/*.cpp' 'bench/*.hpp' 'fuzz/*.cpp' 'fuzz/*.hpp' 'examples/*.cpp' 'examples/*.hpp')
if [ "${1:-}" = "--fix" ]; then
  "$fmt" -i --style=file "${files[@]}"
  exit 0
fi
bad=0
for f in "${files[@]}"; do
  n=$("$fmt" --style=file "$f" | diff "$f" - | grep -c '^<' || true)
  if [ "$n" != 0 ]; then
    echo "$f: $n line(s) not formatted as .clang-format says"
    bad=$((bad + 1))
  fi
done
if [ "$bad" != 0 ]; then
  echo "$bad of ${#files[@]} file(s) to format: scripts/check_format.sh --fix"
  exit 1
fi
echo "${#files[@]} files formatted as .clang-format says"
