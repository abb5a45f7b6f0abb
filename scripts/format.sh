#!/usr/bin/env bash
# Formats the project's C++ sources with clang-format and the repository's .clang-format.
# Usage: scripts/format.sh           rewrite every tracked .h/.cpp outside generated/ in place
#        scripts/format.sh --check   change nothing; list each file that differs, exit 1 if any
# generated/ is the codegen's output and is checked against the generator instead (drift test).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
command -v clang-format >/dev/null || { echo "format: clang-format not found (scripts/install-deps.sh installs it)" >&2; exit 2; }
mapfile -t files < <(git ls-files -- '*.h' '*.cpp' | grep -v '^generated/')
if [ ${#files[@]} -eq 0 ]; then echo "format: no tracked sources under $root" >&2; exit 2; fi
if [ "${1:-}" = "--check" ]; then
  bad=0
  for f in "${files[@]}"; do
    if ! clang-format --style=file "$f" | cmp -s - "$f"; then echo "format: $f differs from clang-format (run scripts/format.sh)"; bad=1; fi
  done
  [ $bad -eq 0 ] && echo "format: ${#files[@]} files match .clang-format"
  exit $bad
fi
clang-format --style=file -i "${files[@]}"
