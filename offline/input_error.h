// almmpc — the one exception type of the offline boundary: bad user input.
#pragma once

#include <stdexcept>
#include <string>

namespace almmpc {

/// Thrown at the offline boundary for invalid user input (scenario, table, command line).
/// The message is one line that names the file, the key path and the rule; the program maps
/// it to exit code 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace almmpc
