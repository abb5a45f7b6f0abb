#!/usr/bin/env bash
# The main job: build; grid and certify the Example 1 table; generate its C++ table;
# simulate the closed loop with the generated table; compare against LMI (19) solved online
# at every step; draw the figures; print where everything is.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" --target almmpc
out="$root/out/example1"
mkdir -p "$out"
almmpc="$root/build/bin/almmpc"
cfg="$root/configs/example1-circle.json"

echo "== 1. grid: LMI (19) per (v_d, delta_d) at heading 0 (reduced form, exact in heading by symmetry; Ipopt), certified"
"$almmpc" grid --config "$cfg" --out "$out/table.json" --refine

echo "== 2. certify again, denser: 16 sub-points per cell"
"$almmpc" certify --config "$cfg" --table "$out/table.json" --subdivisions 16

echo "== 3. codegen: dependency-free C++ table (compiled into almmpc as generated/Example1CircleTable.hpp)"
"$almmpc" codegen --table "$out/table.json" --name Example1CircleTable --out-dir "$out"
if cmp -s "$out/Example1CircleTable.hpp" "$root/generated/Example1CircleTable.hpp"; then
  echo "   identical to generated/Example1CircleTable.hpp"
else
  echo "   DIFFERS from generated/Example1CircleTable.hpp: run scripts/regenerate.sh" >&2
  exit 1
fi

echo "== 4. simulate: ALM controller (Algorithm 1) with the generated table, p = 2, dropouts gamma_bar = 0.9"
"$almmpc" simulate --config "$cfg" --generated --solver alm --out-dir "$out/simulate-alm" |
  grep -E '"(settling_time_s|position_m|heading_rad|median|dropouts|steps)"' | sed 's/^/   /'
for solver in exact structured nominal; do
  "$almmpc" simulate --config "$cfg" --generated --solver "$solver" --out-dir "$out/simulate-$solver" --no-plot >/dev/null
done

echo "== 5. compare: table vs LMI (19) solved online at every step, same dropout sequence"
"$almmpc" compare --config "$cfg" --table "$out/table.json" --out-dir "$out/compare" |
  grep -E '"(max_rel_W_error|max_abs_alpha_error|max_abs_u_error|step_time_median_table_s|step_time_median_online_s|speedup)"' |
  sed 's/^/   /'

echo
echo "results in $out:"
echo "   table.json, Example1CircleTable.hpp"
echo "   simulate-alm/figure.png (trajectory, errors, velocities, cost), simulate-*/summary.json, trace.csv"
echo "   compare/comparison.png, compare/comparison.json"
