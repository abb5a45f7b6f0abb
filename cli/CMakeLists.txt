file(GLOB ALMMPC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(almmpc ${ALMMPC_CLI_SOURCES})
target_link_libraries(almmpc PRIVATE almmpc::tables almmpc::codegen almmpc::sim CLI11::CLI11)
target_compile_options(almmpc PRIVATE -Wall -Wextra)
