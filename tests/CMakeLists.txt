# A discovered test whose filter matches no test case (a name that CTest splits at ";", say) fails:
# Catch2 v2 exits 0 when nothing ran.
include(Catch)
# One Catch2 executable per module; the test of foo is foo_test.cpp. Catch2's main is compiled
# once for all of them (about 25 s a copy).
add_library(almmpc_test_main OBJECT main_test.cpp)
target_link_libraries(almmpc_test_main PUBLIC Catch2::Catch2)
# ALMMPC_UNITY_TESTS (default ON): each test executable compiled four files to a
# translation unit, so that the templates they share (Controller<P>, the solvers, Catch2) are
# instantiated once per batch rather than once per file.
option(ALMMPC_UNITY_TESTS "Compile the test executables as unity builds" ON)
function(almmpc_test_executable name)
  add_executable(${name} $<TARGET_OBJECTS:almmpc_test_main> ${ARGN})
  if(ALMMPC_UNITY_TESTS)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  endif()
endfunction()
file(GLOB ALMMPC_ONLINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/online/*_test.cpp)
almmpc_test_executable(almmpc_online_tests ${ALMMPC_ONLINE_TESTS})
target_link_libraries(almmpc_online_tests PRIVATE almmpc::online Catch2::Catch2)
target_compile_options(almmpc_online_tests PRIVATE -Wall -Wextra)
catch_discover_tests(almmpc_online_tests TEST_PREFIX "online/" PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran")
# Runtime-horizon controller (dense and sparse paths); its own executable because the allocation
# test replaces malloc for the whole process.
file(GLOB ALMMPC_HORIZON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/horizon/*_test.cpp)
almmpc_test_executable(almmpc_horizon_tests ${ALMMPC_HORIZON_TESTS})
target_link_libraries(almmpc_horizon_tests PRIVATE almmpc::horizon almmpc::generated Catch2::Catch2)
target_compile_options(almmpc_horizon_tests PRIVATE -Wall -Wextra)
catch_discover_tests(almmpc_horizon_tests TEST_PREFIX "horizon/" PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran")
if(TARGET almmpc_tables)
  file(GLOB ALMMPC_OFFLINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/offline/*_test.cpp)
  almmpc_test_executable(almmpc_offline_tests ${ALMMPC_OFFLINE_TESTS} ${PROJECT_SOURCE_DIR}/cli/tune.cpp)
  # almmpc tune's pass (tests/offline/tune_test.cpp); a translation unit of its own, apart from the
  # tests' unity batches.
  set_source_files_properties(${PROJECT_SOURCE_DIR}/cli/tune.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  target_link_libraries(almmpc_offline_tests PRIVATE almmpc::tables almmpc::csdp almmpc::codegen almmpc::sim almmpc::generated Catch2::Catch2)
  target_compile_definitions(almmpc_offline_tests PRIVATE
    ALMMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ALMMPC_CLI="$<TARGET_FILE:almmpc>")
  add_dependencies(almmpc_offline_tests almmpc)
  target_compile_options(almmpc_offline_tests PRIVATE -Wall -Wextra)
  # The [slow] cases (the whole-pipeline runs, the Monte Carlo) carry a COST, so that ctest starts
  # them first: on a fresh build directory it has no timings of its own and would start them in
  # the order they are defined, last, where they form the tail of the run (the sanitized run:
  # 154 s and 125 s started at 224th and 146th of 262).
  catch_discover_tests(almmpc_offline_tests TEST_PREFIX "offline/" TEST_SPEC "~[slow]"
                       PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran")
  catch_discover_tests(almmpc_offline_tests TEST_PREFIX "offline/" TEST_SPEC "[slow]"
                       PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran" COST 100)
endif()

# --- online: the step path built with -fno-exceptions -fno-rtti (one small translation unit) ---
add_executable(almmpc_online_step_no_exceptions online/step_no_exceptions.cpp)
target_link_libraries(almmpc_online_step_no_exceptions PRIVATE almmpc::online)
target_compile_options(almmpc_online_step_no_exceptions PRIVATE -fno-exceptions -fno-rtti -Wall -Wextra)
add_test(NAME online/step_no_exceptions COMMAND almmpc_online_step_no_exceptions)
# --- end online block ---

# --- embedding and packaging: shell checks driven by ctest ---
if(TARGET almmpc)
  add_test(NAME embedding/native_and_cortex_m4
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/embedding/run.sh $<TARGET_FILE:almmpc> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/embedding-work)
  # COST: the longest test of the suite (213 s of a 265 s ctest run), started first.
  set_tests_properties(embedding/native_and_cortex_m4 PROPERTIES TIMEOUT 900 COST 200)
endif()
# The firmware loop of examples/embedded/ on the headers codegen emits from configs/car-loop.json
# (time index) and configs/car-join.json (arc index; grid and codegen at build time, under a
# second each), against simulate --scalar float; car-join at p = 5 with preview against simulate in double and float.
if(TARGET almmpc_tables AND TARGET almmpc)
  set(ALMMPC_FW_DIR ${CMAKE_CURRENT_BINARY_DIR}/firmware-headers)
  set(ALMMPC_FW_HEADERS)
  foreach(pair "car-loop;CarLoopFw;car-loop.csv" "car-join;CarJoinFw;pythonrobotics-course.csv")
    list(GET pair 0 config)
    list(GET pair 1 fw)
    list(GET pair 2 csv)
    add_custom_command(
      OUTPUT ${ALMMPC_FW_DIR}/${config}.json ${ALMMPC_FW_DIR}/${fw}.hpp ${ALMMPC_FW_DIR}/${fw}Controller.hpp
             ${ALMMPC_FW_DIR}/${fw}Path.hpp
      COMMAND ${CMAKE_COMMAND} -E make_directory ${ALMMPC_FW_DIR}
      COMMAND $<TARGET_FILE:almmpc> grid --config ${PROJECT_SOURCE_DIR}/configs/${config}.json --out
              ${ALMMPC_FW_DIR}/${config}.json > ${ALMMPC_FW_DIR}/${config}-grid.log
      COMMAND $<TARGET_FILE:almmpc> codegen --table ${ALMMPC_FW_DIR}/${config}.json --config
              ${PROJECT_SOURCE_DIR}/configs/${config}.json --path --name ${fw} --scalar float --out-dir ${ALMMPC_FW_DIR}
      DEPENDS almmpc ${PROJECT_SOURCE_DIR}/configs/${config}.json ${PROJECT_SOURCE_DIR}/configs/paths/${csv}
      COMMENT "Generating the ${config} firmware headers")
    list(APPEND ALMMPC_FW_HEADERS ${ALMMPC_FW_DIR}/${fw}.hpp ${ALMMPC_FW_DIR}/${fw}Controller.hpp
         ${ALMMPC_FW_DIR}/${fw}Path.hpp)
  endforeach()
  # car-join at p = 5 with preview on car-join's table, in double and in float (simulate runs p = 5 in both).
  foreach(pair "double;CarJoinP5Fw" "float;CarJoinP5FloatFw")
    list(GET pair 0 scalar)
    list(GET pair 1 fw)
    add_custom_command(
      OUTPUT ${ALMMPC_FW_DIR}/${fw}.hpp ${ALMMPC_FW_DIR}/${fw}Controller.hpp ${ALMMPC_FW_DIR}/${fw}Path.hpp
      COMMAND $<TARGET_FILE:almmpc> codegen --table ${ALMMPC_FW_DIR}/car-join.json --config
              ${PROJECT_SOURCE_DIR}/configs/car-join.json --path --name ${fw} --scalar ${scalar} --horizon 5
              --preview on --out-dir ${ALMMPC_FW_DIR}
      DEPENDS almmpc ${ALMMPC_FW_DIR}/car-join.json ${PROJECT_SOURCE_DIR}/configs/car-join.json
      COMMENT "Generating the car-join firmware headers at p = 5 with preview in ${scalar}")
    list(APPEND ALMMPC_FW_HEADERS ${ALMMPC_FW_DIR}/${fw}.hpp ${ALMMPC_FW_DIR}/${fw}Controller.hpp
         ${ALMMPC_FW_DIR}/${fw}Path.hpp)
  endforeach()
  # tests/embedding/car-loop-identify.json: car-loop told d = 0.25 s and the range [0.125, 0.375] s, its
  # plant at 0.375 s; in double, the identifier's switches as simulate's.
  add_custom_command(
    OUTPUT ${ALMMPC_FW_DIR}/car-loop-identify.json ${ALMMPC_FW_DIR}/CarLoopIdFw.hpp
           ${ALMMPC_FW_DIR}/CarLoopIdFwController.hpp ${ALMMPC_FW_DIR}/CarLoopIdFwPath.hpp
    COMMAND ${CMAKE_COMMAND} -E make_directory ${ALMMPC_FW_DIR}
    COMMAND $<TARGET_FILE:almmpc> grid --config ${CMAKE_CURRENT_SOURCE_DIR}/embedding/car-loop-identify.json --out
            ${ALMMPC_FW_DIR}/car-loop-identify.json > ${ALMMPC_FW_DIR}/car-loop-identify-grid.log
    COMMAND $<TARGET_FILE:almmpc> codegen --table ${ALMMPC_FW_DIR}/car-loop-identify.json --config
            ${CMAKE_CURRENT_SOURCE_DIR}/embedding/car-loop-identify.json --path --name CarLoopIdFw --scalar double
            --out-dir ${ALMMPC_FW_DIR}
    DEPENDS almmpc ${CMAKE_CURRENT_SOURCE_DIR}/embedding/car-loop-identify.json
            ${PROJECT_SOURCE_DIR}/configs/paths/car-loop.csv
    COMMENT "Generating the car-loop-identify firmware headers")
  list(APPEND ALMMPC_FW_HEADERS ${ALMMPC_FW_DIR}/CarLoopIdFw.hpp ${ALMMPC_FW_DIR}/CarLoopIdFwController.hpp
       ${ALMMPC_FW_DIR}/CarLoopIdFwPath.hpp)
  almmpc_test_executable(almmpc_firmware_loop_test ${CMAKE_CURRENT_SOURCE_DIR}/embedding/firmware_loop_test.cpp
                         ${ALMMPC_FW_HEADERS})
  target_include_directories(almmpc_firmware_loop_test PRIVATE ${ALMMPC_FW_DIR})
  target_link_libraries(almmpc_firmware_loop_test PRIVATE almmpc::tables almmpc::sim Catch2::Catch2)
  target_compile_definitions(almmpc_firmware_loop_test PRIVATE ALMMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             ALMMPC_FIRMWARE_DIR="${ALMMPC_FW_DIR}")
  target_compile_options(almmpc_firmware_loop_test PRIVATE -Wall -Wextra)
  add_test(NAME embedding/firmware_loop_in_simulate COMMAND almmpc_firmware_loop_test)
endif()
add_test(NAME package/install_and_find_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/consumer-work)
set_tests_properties(package/install_and_find_package PROPERTIES TIMEOUT 900 COST 30)

# --- layering: each layer includes only the layers below it (docs/design.md §3), and the check can fail ---
add_test(NAME style/layers COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh ${PROJECT_SOURCE_DIR})
add_test(NAME style/layers_refuses_breaches
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layers/run.sh ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/layers-work)

# --- house style: every tracked source matches .clang-format (needs a git checkout) ---
if(EXISTS ${PROJECT_SOURCE_DIR}/.git)
  add_test(NAME style/clang_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
endif()

# --- batch: the sharded grid over GNU parallel and the Slurm script's modes, against the unsharded run ---
if(TARGET almmpc)
  add_test(NAME batch/grid_parallel_and_slurm
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/batch/run.sh $<TARGET_FILE:almmpc> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/batch-work)
  set_tests_properties(batch/grid_parallel_and_slurm PROPERTIES TIMEOUT 900)
endif()
