#!/usr/bin/env bash
# scripts/check-layers.sh can fail: on a copy of the tree it passes, then refuses each injected
# breach of the layering (online/ including offline/, the scenario including the tables, the
# program linking CSDP, a library the layer may not use), naming the file and line.
# Usage: tests/layers/run.sh <source dir> <work dir>
set -euo pipefail
source_dir=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
copy() {
  rm -rf "$work/tree"
  mkdir -p "$work/tree"
  (cd "$source_dir" && cp -r online generated horizon offline codegen sim cli scripts "$work/tree/")
}
check() {  # expect: 0 or 1; pattern: what the message must name
  local expect=$1 pattern=$2 rc=0
  bash "$work/tree/scripts/check-layers.sh" "$work/tree" >"$work/out" 2>&1 || rc=$?
  if [ "$rc" != "$expect" ]; then
    echo "layers test: expected exit $expect, got $rc:"; cat "$work/out"; exit 1
  fi
  if [ -n "$pattern" ] && ! grep -q -- "$pattern" "$work/out"; then
    echo "layers test: the message does not name '$pattern':"; cat "$work/out"; exit 1
  fi
}
copy
check 0 "every include within its layer's rules"
sed -i '0,/^#include "online\//s//#include "offline\/tables\/table.h"\n#include "online\//' "$work/tree/online/model.h"
check 1 'online/model.h:[0-9]*: layer online may not include "offline/tables/table.h"'
copy
printf '#include "offline/tables/table.h"\n' >>"$work/tree/offline/scenario/scenario.h"
check 1 'offline/scenario/scenario.h:[0-9]*: layer offline/scenario may not include "offline/tables/table.h"'
copy
printf '#include <nlohmann/json.hpp>\n' >>"$work/tree/online/constants.h"
check 1 'layer online may not use the library <nlohmann/...>'
copy
printf 'target_link_libraries(almmpc PRIVATE almmpc::csdp)\n' >>"$work/tree/cli/CMakeLists.txt"
check 1 'cli/CMakeLists.txt: links CSDP'
echo "layers test: the tree passes; 4 injected breaches are refused with file and line"
