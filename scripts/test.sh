#!/usr/bin/env bash
# The whole test suite: installs dependencies, builds, runs every test with ctest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh"
cd "$root/build"
# Figures the tests measure and print (gaps, errors, timings) are in the log of each test:
# ctest -V shows them; the summary below is ctest's.
ctest --output-on-failure -j"$(nproc)" --timeout 900
