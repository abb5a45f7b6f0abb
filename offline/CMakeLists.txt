# almmpc::offline — LMI (19), Ipopt backend, grid driver, table I/O, certification.
# Depends on almmpc::online, Ipopt and nlohmann-json.
file(GLOB ALMMPC_OFFLINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(almmpc_offline STATIC ${ALMMPC_OFFLINE_SOURCES})
add_library(almmpc::offline ALIAS almmpc_offline)
find_package(Threads REQUIRED)
target_link_libraries(almmpc_offline PUBLIC almmpc::online nlohmann_json::nlohmann_json Threads::Threads PRIVATE PkgConfig::IPOPT)
target_compile_options(almmpc_offline PRIVATE -Wall -Wextra)

# --- CSDP (Debian libsdp-dev): independent SDP backend for tests and bench/ --------------
# Used only by offline/csdp_backend.cpp. libsdp calls LAPACK/BLAS and libm.
find_path(ALMMPC_CSDP_INCLUDE_DIR csdp/declarations.h REQUIRED)
find_library(ALMMPC_CSDP_LIBRARY NAMES sdp REQUIRED)
find_library(ALMMPC_LAPACK_LIBRARY NAMES lapack REQUIRED)
find_library(ALMMPC_BLAS_LIBRARY NAMES blas REQUIRED)
find_library(ALMMPC_M_LIBRARY NAMES m REQUIRED)
target_include_directories(almmpc_offline PRIVATE ${ALMMPC_CSDP_INCLUDE_DIR})
target_link_libraries(almmpc_offline PRIVATE ${ALMMPC_CSDP_LIBRARY} ${ALMMPC_LAPACK_LIBRARY} ${ALMMPC_BLAS_LIBRARY}
  ${ALMMPC_M_LIBRARY})
# --- end CSDP ------------------------------------------------------------------------------
