# almmpc::online — header-only, Eigen only. Never depends on offline/ or codegen/.
add_library(almmpc_online INTERFACE)
add_library(almmpc::online ALIAS almmpc_online)
set_target_properties(almmpc_online PROPERTIES EXPORT_NAME online)
target_include_directories(almmpc_online INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/almmpc>)
target_link_libraries(almmpc_online INTERFACE Eigen3::Eigen)
target_compile_features(almmpc_online INTERFACE cxx_std_17)
file(GLOB ALMMPC_ONLINE_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
install(FILES ${ALMMPC_ONLINE_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/almmpc/online)
install(TARGETS almmpc_online EXPORT almmpcTargets)
