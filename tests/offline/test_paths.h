// Paths of the source tree's files, for the offline tests.
#pragma once

#include <string>

namespace almmpc::test {

inline std::string SourcePath(const std::string& relative) { return std::string(ALMMPC_SOURCE_DIR) + "/" + relative; }
inline std::string Example1() { return SourcePath("configs/example1-circle.json"); }
inline std::string Example2() { return SourcePath("configs/example2-figure-eight.json"); }

}  // namespace almmpc::test
