#!/usr/bin/env bash
# Configures and builds almmpc (Release) into build/.
# Usage: scripts/build.sh [--target T ...]   (default: everything, tests included)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j"$(nproc)" "$@"
