#!/usr/bin/env bash
# The whole test suite: installs dependencies, builds, runs every test with ctest; then the
# suite again under AddressSanitizer and UndefinedBehaviorSanitizer (build-asan/), and each
# libFuzzer target for a bounded time (build-fuzz/; ALMMPC_FUZZ_SECONDS per target, default 20).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh"
cd "$root/build"
# Figures the tests measure and print (gaps, errors, timings) are in the log of each test:
# ctest -V shows them; the summary below is ctest's.
ctest --output-on-failure -j"$(nproc)" --timeout 900
bash "$root/scripts/test-sanitizers.sh"
bash "$root/scripts/fuzz.sh" "${ALMMPC_FUZZ_SECONDS:-20}"
