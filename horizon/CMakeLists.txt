# almmpc::horizon — the controller with a horizon chosen at run time: the dense condensed path
# (horizon/horizon_dense.h) for short horizons and the sparse KKT path (SuiteSparse LDL + AMD) for
# long ones. Depends on almmpc::online and SuiteSparse.
find_path(ALMMPC_LDL_INCLUDE_DIR ldl.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(ALMMPC_LDL_LIBRARY NAMES ldl REQUIRED)
find_library(ALMMPC_AMD_LIBRARY NAMES amd REQUIRED)
file(GLOB ALMMPC_HORIZON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(almmpc_horizon STATIC ${ALMMPC_HORIZON_SOURCES})
add_library(almmpc::horizon ALIAS almmpc_horizon)
target_include_directories(almmpc_horizon PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_include_directories(almmpc_horizon PRIVATE ${ALMMPC_LDL_INCLUDE_DIR})
target_link_libraries(almmpc_horizon PUBLIC almmpc::online PRIVATE ${ALMMPC_LDL_LIBRARY} ${ALMMPC_AMD_LIBRARY})
target_compile_options(almmpc_horizon PRIVATE -Wall -Wextra)
