#!/usr/bin/env bash
# Regenerates generated/ from configs/: grid + certify each example, then codegen.
# Usage: scripts/regenerate.sh [build-dir] [out-dir]   (defaults: build, generated)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
out=${2:-$root/generated}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
while read -r config name; do
  "$build/bin/almmpc" grid --config "$root/configs/$config.json" --out "$tmp/$config.json" --threads 2 >/dev/null
  "$build/bin/almmpc" codegen --table "$tmp/$config.json" --name "$name" --out-dir "$out" 2>/dev/null
done <<'LIST'
example1-circle Example1CircleTable
example2-figure-eight Example2FigureEightTable
LIST
