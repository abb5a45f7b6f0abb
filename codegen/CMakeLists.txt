# almmpc::codegen — table file → dependency-free C++ header. Depends on almmpc::offline.
add_library(almmpc_codegen STATIC codegen.cpp)
add_library(almmpc::codegen ALIAS almmpc_codegen)
target_link_libraries(almmpc_codegen PUBLIC almmpc::offline)
target_compile_options(almmpc_codegen PRIVATE -Wall -Wextra)
