# almmpc::codegen — table file → dependency-free C++ header. Depends on almmpc::tables.
# The generated headers contain online headers verbatim: each is embedded as a raw string, whose
# delimiter it must not contain. HEADER: the online header; DELIMITER: the raw string's; VARIABLE:
# the template's @VARIABLE@; TEMPLATE → include/codegen/OUTPUT.
function(almmpc_embed_source header delimiter variable template output)
  set(path ${PROJECT_SOURCE_DIR}/${header})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${path})
  file(READ ${path} ${variable})
  string(FIND "${${variable}}" ")${delimiter}" delimiter_at)
  if(NOT delimiter_at EQUAL -1)
    message(FATAL_ERROR "${header} contains the raw-string delimiter )${delimiter}")
  endif()
  configure_file(${template} ${CMAKE_CURRENT_BINARY_DIR}/include/codegen/${output} @ONLY)
endfunction()
# The table lookup (every generated table) and the route lookup (codegen --path).
almmpc_embed_source(online/table_interpolation.h ALMMPCLOOKUP ALMMPC_LOOKUP_SOURCE lookup_source.h.in lookup_source.h)
almmpc_embed_source(online/path_table.h ALMMPCPATH ALMMPC_PATH_SOURCE path_source.h.in path_source.h)
add_library(almmpc_codegen STATIC codegen.cpp)
add_library(almmpc::codegen ALIAS almmpc_codegen)
target_include_directories(almmpc_codegen PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(almmpc_codegen PUBLIC almmpc::tables)
target_compile_options(almmpc_codegen PRIVATE -Wall -Wextra)
