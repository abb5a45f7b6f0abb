# Benchmarks: every bench/*_bench.cpp becomes an executable in build/bin (plain programs that
# time with std::chrono and print their own tables; no benchmark framework needed).
file(GLOB ALMMPC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source ${ALMMPC_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE almmpc::offline almmpc::sim almmpc::generated)
  target_compile_definitions(${name} PRIVATE ALMMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endforeach()
