# almmpc_bench: every figure of docs/performance.md in one run (bench/run builds and runs it).
# Google Benchmark (Debian libbenchmark-dev) for the micro benchmarks.
find_package(benchmark REQUIRED)
add_executable(almmpc_bench almmpc_bench.cpp)
target_link_libraries(almmpc_bench PRIVATE almmpc::tables almmpc::csdp almmpc::sim almmpc::generated almmpc::horizon
  benchmark::benchmark)
target_compile_definitions(almmpc_bench PRIVATE ALMMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ALMMPC_CLI="$<TARGET_FILE:almmpc>")
add_dependencies(almmpc_bench almmpc)
target_compile_options(almmpc_bench PRIVATE -Wall -Wextra)
