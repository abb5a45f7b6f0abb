# The offline layers, each its own library (docs/design.md §3 draws the graph; the layering test
# scripts/check-layers.sh enforces which headers each may include):
#   almmpc::scenario — scenario files, path references, JSON reading and writing (nlohmann-json);
#   almmpc::lmi      — LMI (19), the Ipopt barrier solver, the online-LMI schedule, cell proofs;
#   almmpc::tables   — the grid, table files, table schedules, certification (scenario + LMI);
#   almmpc::csdp     — CSDP, an independent SDP backend: linked by tests and bench, never by the program.
find_package(Threads REQUIRED)

add_library(almmpc_scenario STATIC scenario/json_output.cpp scenario/json_reader.cpp scenario/path_reference.cpp
  scenario/scenario.cpp)
add_library(almmpc::scenario ALIAS almmpc_scenario)
target_link_libraries(almmpc_scenario PUBLIC almmpc::online nlohmann_json::nlohmann_json)
target_compile_options(almmpc_scenario PRIVATE -Wall -Wextra)

add_library(almmpc_lmi STATIC lmi/barrier_solver.cpp lmi/cell_proof.cpp lmi/lmi_problem.cpp lmi/lmi_solver.cpp
  lmi/online_lmi_schedule.cpp)
add_library(almmpc::lmi ALIAS almmpc_lmi)
target_link_libraries(almmpc_lmi PUBLIC almmpc::online PRIVATE PkgConfig::IPOPT)
target_compile_options(almmpc_lmi PRIVATE -Wall -Wextra)

add_library(almmpc_tables STATIC tables/certify.cpp tables/grid_driver.cpp tables/scenario_lmi.cpp tables/table.cpp
  tables/table_schedule.cpp)
add_library(almmpc::tables ALIAS almmpc_tables)
target_link_libraries(almmpc_tables PUBLIC almmpc::scenario almmpc::lmi Threads::Threads)
target_compile_options(almmpc_tables PRIVATE -Wall -Wextra)

# CSDP (Debian libsdp-dev) calls LAPACK/BLAS and libm.
find_path(ALMMPC_CSDP_INCLUDE_DIR csdp/declarations.h REQUIRED)
find_library(ALMMPC_CSDP_LIBRARY NAMES sdp REQUIRED)
find_library(ALMMPC_LAPACK_LIBRARY NAMES lapack REQUIRED)
find_library(ALMMPC_BLAS_LIBRARY NAMES blas REQUIRED)
find_library(ALMMPC_M_LIBRARY NAMES m REQUIRED)
add_library(almmpc_csdp STATIC csdp/csdp_backend.cpp)
add_library(almmpc::csdp ALIAS almmpc_csdp)
target_include_directories(almmpc_csdp PRIVATE ${ALMMPC_CSDP_INCLUDE_DIR})
target_link_libraries(almmpc_csdp PUBLIC almmpc::lmi PRIVATE ${ALMMPC_CSDP_LIBRARY} ${ALMMPC_LAPACK_LIBRARY}
  ${ALMMPC_BLAS_LIBRARY} ${ALMMPC_M_LIBRARY})
target_compile_options(almmpc_csdp PRIVATE -Wall -Wextra)
