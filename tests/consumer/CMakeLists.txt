# A separate project that uses an installed almmpc: find_package(almmpc) and almmpc::online.
cmake_minimum_required(VERSION 3.20)
project(almmpc_consumer LANGUAGES CXX)
find_package(almmpc 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE almmpc::online)
target_compile_features(consumer PRIVATE cxx_std_17)
