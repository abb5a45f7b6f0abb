# almmpc::generated — the emitted tables of the example scenarios (plain data + lookup).
# Regenerated and drift-checked by tests/offline/generated_drift_test.cpp (scripts/regenerate.sh).
add_library(almmpc_generated INTERFACE)
add_library(almmpc::generated ALIAS almmpc_generated)
target_include_directories(almmpc_generated INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
