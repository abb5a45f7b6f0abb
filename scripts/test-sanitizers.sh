#!/usr/bin/env bash
# The test suite under AddressSanitizer and UndefinedBehaviorSanitizer, in its own build
# directory (build-asan/; the normal Release build in build/ is untouched).
# Usage: scripts/test-sanitizers.sh   (env ALMMPC_JOBS: parallel build/test jobs, default nproc)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="$root/build-asan"
jobs=${ALMMPC_JOBS:-$(nproc)}
# clang++ rather than g++: it compiles the Eigen-heavy online tests more than twice as fast
# (measured on tests/online/controller_test.cpp, 100 s against 234 s), and its
# -fsanitize=undefined includes float-cast-overflow (an out-of-range double → int conversion;
# fuzz_step found one in the generated lookup), which GCC's does not. -O1 and line tables only
# keep the stack traces readable and the build and the suite fast enough; no -DNDEBUG, so
# Eigen's dimension and index assertions are checked too.
sanitize="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
TIMEFORMAT="sanitizers: %0R s wall, %0U s user + %0S s system"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_CXX_FLAGS="$sanitize" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitize" -DALMMPC_BUILD_BENCH=OFF >/dev/null
# The test executables and the program they run; not the -fno-exceptions step check
# (online/step_no_exceptions, a compile-time property that the normal suite runs: 100 s of clang
# under the sanitizers for no code path of its own). The test executables are unity builds
# (tests/CMakeLists.txt, ALMMPC_UNITY_TESTS): 12 min here for the whole build, against 18 min
# (1,107 s) file by file (docs/reliability.md).
echo "sanitizers: building $build"
time cmake --build "$build" -j"$jobs" --target almmpc_online_tests almmpc_horizon_tests almmpc_offline_tests almmpc
# Every finding stops the test that made it, with a stack trace. LeakSanitizer is on and needs
# no suppression: it reported no leak, neither ours nor Ipopt's, MUMPS's or libgfortran's.
export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
cd "$build"
# Excluded: embedding/* and package/* re-invoke the compilers (native, arm-none-eabi, a fresh
# CMake consumer project) on the generated sources; they test no code of ours under the
# sanitizers, and an instrumented arm build is impossible. online/step_no_exceptions is not built.
exclude='^(embedding|package)/|^online/step_no_exceptions$'
# Also excluded unless ALMMPC_SANITIZE_ALL=1, for the CI time limit: two tests whose time goes to
# Ipopt/MUMPS and CSDP under ASan's allocator (MUMPS maps and clears a large workspace at every
# factorization): the CSDP cross-check (803 s here, 43 s unsanitized) and the regeneration of
# generated/ (485 s, 31 s). Grid, LMI solve and codegen run under the sanitizers in table_test,
# lmi_solver_test and codegen_test; csdp_backend.cpp only in the cross-check.
if [ "${ALMMPC_SANITIZE_ALL:-0}" != 1 ]; then
  exclude="$exclude|CSDP and Ipopt agree|generated/ is byte-identical"
fi
echo "sanitizers: ctest"
time ctest --output-on-failure -j"$jobs" --timeout 1800 -E "$exclude"
