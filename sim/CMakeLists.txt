# almmpc::sim — closed-loop simulation, comparison and figures. Depends on almmpc::scenario and
# almmpc::horizon (horizons other than 1 and 2).
file(GLOB ALMMPC_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(almmpc_sim STATIC ${ALMMPC_SIM_SOURCES})
add_library(almmpc::sim ALIAS almmpc_sim)
target_link_libraries(almmpc_sim PUBLIC almmpc::scenario almmpc::generated almmpc::horizon)
target_compile_options(almmpc_sim PRIVATE -Wall -Wextra)
