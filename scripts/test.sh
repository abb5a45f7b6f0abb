#!/usr/bin/env bash
# The whole test suite: installs dependencies, builds, runs every test with ctest; then the
# suite again under AddressSanitizer and UndefinedBehaviorSanitizer (build-asan/), and each
# libFuzzer target reproducibly: past findings replayed, then a fixed seed and a fixed number of
# executions per target (build-fuzz/; scripts/fuzz.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh"
cd "$root/build"
# Figures the tests measure and print (gaps, errors, timings) are in the log of each test:
# ctest -V shows them; the summary below is ctest's.
ctest --output-on-failure -j"$(nproc)" --timeout 900
bash "$root/scripts/test-sanitizers.sh"
bash "$root/scripts/fuzz.sh"
