cmake_minimum_required(VERSION 3.20)
project(almmpc VERSION 0.1.0 DESCRIPTION "ALM-based robust MPC for trajectory tracking with dropouts and dynamic quantization" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ALMMPC_BUILD_TESTS "Build the Catch2 test suite" ON)
option(ALMMPC_BUILD_BENCH "Build the benchmarks" ON)
option(ALMMPC_BUILD_OFFLINE "Build the offline engine and the almmpc program (needs Ipopt)" ON)

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(online)
add_subdirectory(generated)
add_subdirectory(horizon)
if(ALMMPC_BUILD_OFFLINE)
  find_package(nlohmann_json 3.10 REQUIRED)
  find_package(CLI11 2.0 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt>=3.11)
  add_subdirectory(offline)
  add_subdirectory(codegen)
  add_subdirectory(sim)
  add_subdirectory(cli)
endif()
if(ALMMPC_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ALMMPC_BUILD_BENCH AND ALMMPC_BUILD_OFFLINE)
  add_subdirectory(bench)
endif()

# Package config so that another project can find_package(almmpc) and link almmpc::online.
install(EXPORT almmpcTargets NAMESPACE almmpc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/almmpc)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/almmpcConfig.cmake.in ${CMAKE_BINARY_DIR}/almmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/almmpc)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/almmpcConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/almmpcConfig.cmake ${CMAKE_BINARY_DIR}/almmpcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/almmpc)
