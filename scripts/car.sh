#!/usr/bin/env bash
# The car configurations end to end: for each of configs/car-*.json grid the table (axes from the
# reference where the config says so), certify it, generate its C++ header, and simulate it on
# the kinematic and the dynamic plant with the alm and exact solvers (γ̄ = 0.9 dropouts, uniform
# quantiser, actuator limits). Writes out/car/<config>/ and prints one table of the results.
# Usage: scripts/car.sh [config-name ...]   (default: car-circle car-double-lane-change car-loop)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" --target almmpc
almmpc="$root/build/bin/almmpc"
configs=("$@")
[ ${#configs[@]} -gt 0 ] || configs=(car-circle car-double-lane-change car-loop)
printf '%-24s %-9s %-6s %9s %9s %9s %9s %9s %5s %5s %5s %9s\n' config plant solver 'lat rms' 'lat max' \
  'head rms' 'steer' 'rate' viol clamp done 'step med'
for name in "${configs[@]}"; do
  cfg="$root/configs/$name.json"
  out="$root/out/car/$name"
  mkdir -p "$out"
  "$almmpc" grid --config "$cfg" --out "$out/table.json" > "$out/grid.json"
  "$almmpc" certify --config "$cfg" --table "$out/table.json" > "$out/certify.json"
  "$almmpc" codegen --table "$out/table.json" --name CarTable --scalar float --out-dir "$out" > /dev/null 2>&1
  for plant in kinematic dynamic; do
    for solver in alm exact; do
      run="$out/$plant-$solver"
      plot=--no-plot
      [ "$solver" = alm ] && plot=
      "$almmpc" simulate --config "$cfg" --table "$out/table.json" --plant "$plant" --solver "$solver" \
        --out-dir "$run" $plot --allow-failure > /dev/null
      python3 - "$run/summary.json" "$name" "$plant" "$solver" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print('%-24s %-9s %-6s %9.4f %9.4f %9.4f %9.3f %9.3f %5d %5d %5s %7.2fus' % (
    sys.argv[2], sys.argv[3], sys.argv[4], d['lateral_error_m']['rms'], d['lateral_error_m']['max'],
    d['heading_error_rad']['rms'], d['steer_rad']['max_abs'], d['steer_rate_radps']['max_abs'],
    d['command_violations'], d['clamped_lookups'], 'yes' if d['completed'] else 'no',
    1e6 * d['step_time_s']['median']))
PY
    done
  done
done
echo "tables, headers, traces and figures (tracking.png, figure.png of the alm runs): $root/out/car/"
