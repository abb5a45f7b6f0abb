# almmpc fuzzing: libFuzzer targets for the scenario parser, the table parser and the online
# controller step. A standalone project (built with clang++ by scripts/fuzz.sh), so that the
# instrumentation never touches the normal build. Only the sources the targets need are
# compiled: the parsers of offline/ and what they call (LMI data, path references, the table
# schedule). The LMI solver's status names live beside its Ipopt backend, so Ipopt is linked (uninstrumented).
cmake_minimum_required(VERSION 3.20)
project(almmpc_fuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang++ (configure with -DCMAKE_CXX_COMPILER=clang++)")
endif()

get_filename_component(ALMMPC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt>=3.11)

set(ALMMPC_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# Coverage that is not the same from process to process is left out (coverage-ignore.txt).
set(ALMMPC_FUZZ_COVERAGE -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/coverage-ignore.txt)

add_library(almmpc_fuzz_offline STATIC
  ${ALMMPC_ROOT}/offline/scenario/json_output.cpp
  ${ALMMPC_ROOT}/offline/scenario/json_reader.cpp
  ${ALMMPC_ROOT}/offline/scenario/path_reference.cpp
  ${ALMMPC_ROOT}/offline/scenario/scenario.cpp
  ${ALMMPC_ROOT}/offline/lmi/barrier_solver.cpp
  ${ALMMPC_ROOT}/offline/lmi/lmi_problem.cpp
  ${ALMMPC_ROOT}/offline/lmi/lmi_solver.cpp
  ${ALMMPC_ROOT}/offline/tables/scenario_lmi.cpp
  ${ALMMPC_ROOT}/offline/tables/table.cpp
  ${ALMMPC_ROOT}/offline/tables/table_schedule.cpp)
target_include_directories(almmpc_fuzz_offline PUBLIC ${ALMMPC_ROOT})
target_link_libraries(almmpc_fuzz_offline PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE PkgConfig::IPOPT)
target_compile_options(almmpc_fuzz_offline PUBLIC -g -O1 -Wall -Wextra ${ALMMPC_FUZZ_SANITIZERS}
  PRIVATE -fsanitize=fuzzer-no-link ${ALMMPC_FUZZ_COVERAGE})

foreach(target fuzz_scenario fuzz_table fuzz_step)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE almmpc_fuzz_offline)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer ${ALMMPC_FUZZ_COVERAGE})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer ${ALMMPC_FUZZ_SANITIZERS})
endforeach()
target_include_directories(fuzz_step PRIVATE ${ALMMPC_ROOT}/generated)
