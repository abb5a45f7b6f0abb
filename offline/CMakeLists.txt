# almmpc::offline — LMI (19), Ipopt backend, grid driver, table I/O, certification.
# Depends on almmpc::online, Ipopt and nlohmann-json.
file(GLOB ALMMPC_OFFLINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(almmpc_offline STATIC ${ALMMPC_OFFLINE_SOURCES})
add_library(almmpc::offline ALIAS almmpc_offline)
target_link_libraries(almmpc_offline PUBLIC almmpc::online nlohmann_json::nlohmann_json PRIVATE PkgConfig::IPOPT)
target_compile_options(almmpc_offline PRIVATE -Wall -Wextra)
