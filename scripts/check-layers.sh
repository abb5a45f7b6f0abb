#!/usr/bin/env bash
# The layering of docs/design.md §3, enforced: every quoted include of a layer's sources names a
# header of a layer below it (or its own), every library header (<dir/...>) is one the layer may
# use, and the program never links CSDP. All of online/ shares one include root with the rest of
# the tree (the project root, so that "online/x.h" reads the same everywhere); this check, run by
# ctest as style/layers, is what keeps online/ from including offline/ or anything else.
# Usage: scripts/check-layers.sh [root]   (exit 1 and one line per offending include)
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root"

# layer directory | allowed quoted-include prefixes | allowed <dir/...> library prefixes
rules=(
  "online|online/|Eigen/"
  "generated||"
  "horizon|online/ horizon/|Eigen/"
  "offline/lmi|online/ offline/lmi/|Eigen/ coin/"
  "offline/scenario|online/ offline/scenario/ offline/lmi/lmi_settings.h|Eigen/ nlohmann/"
  "offline/tables|online/ offline/scenario/ offline/lmi/ offline/tables/|Eigen/ nlohmann/ sys/"
  "offline/csdp|online/ offline/lmi/ offline/csdp/|Eigen/ csdp/"
  "codegen|online/ offline/scenario/ offline/lmi/ offline/tables/ codegen/|Eigen/ nlohmann/"
  "sim|online/ offline/scenario/ horizon/ sim/|Eigen/ nlohmann/"
  "cli|online/ offline/scenario/ offline/lmi/ offline/tables/ codegen/ sim/ cli/ Example1CircleTable.hpp Example2FigureEightTable.hpp|Eigen/ nlohmann/ CLI/"
)

failures=0
checked=0
for rule in "${rules[@]}"; do
  IFS='|' read -r dir quoted libraries <<<"$rule"
  [ -d "$dir" ] || { echo "check-layers: layer directory $dir is missing"; failures=$((failures + 1)); continue; }
  # Only the layer's own files: a sub-layer (offline/lmi inside offline) is its own rule.
  while IFS= read -r file; do
    checked=$((checked + 1))
    while IFS= read -r line; do
      number=${line%%:*}
      text=${line#*:}
      if [[ $text =~ ^#include\ \"([^\"]+)\" ]]; then
        target=${BASH_REMATCH[1]}
        allowed=0
        for prefix in $quoted; do [[ $target == "$prefix"* ]] && allowed=1; done
        if [ $allowed = 0 ]; then
          echo "$file:$number: layer $dir may not include \"$target\" (allowed: ${quoted:-nothing})"
          failures=$((failures + 1))
        fi
      elif [[ $text =~ ^#include\ \<([A-Za-z0-9_]+)/ ]]; then
        target=${BASH_REMATCH[1]}/
        allowed=0
        for prefix in $libraries; do [ "$target" = "$prefix" ] && allowed=1; done
        if [ $allowed = 0 ]; then
          echo "$file:$number: layer $dir may not use the library <$target...> (allowed: ${libraries:-none})"
          failures=$((failures + 1))
        fi
      fi
    done < <(grep -n '^#include' "$file" || true)
  done < <(find "$dir" -maxdepth 1 -type f \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.in' \) | sort)
done

# The program links neither CSDP nor the tests' libraries; CSDP is linked by tests and bench only.
for cmake in cli/CMakeLists.txt codegen/CMakeLists.txt sim/CMakeLists.txt; do
  if grep -n 'almmpc::csdp\|almmpc_csdp' "$cmake"; then
    echo "$cmake: links CSDP, which only the tests and the bench may link"
    failures=$((failures + 1))
  fi
done

if [ "$checked" -lt 50 ]; then
  echo "check-layers: only $checked files found under the layers; is $root the project root?"
  failures=$((failures + 1))
fi
if [ "$failures" -gt 0 ]; then
  echo "check-layers: $failures violation(s) in $checked files"
  exit 1
fi
echo "check-layers: $checked files, every include within its layer's rules"
