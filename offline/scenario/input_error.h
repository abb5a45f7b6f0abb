// almmpc — the one exception type of the offline boundary: bad user input.
#pragma once

#include <cstdio>
#include <stdexcept>
#include <string>

namespace almmpc {

/// `text` with every control character (newline, tab, …) written as \u00XX, so that a message
/// quoting user input (a key, a string value) stays on one line.
inline std::string OneLine(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out;
}

/// Thrown at the offline boundary for invalid user input (scenario, table, command line).
/// The message is one line that names the file, the key path and the rule; the program maps
/// it to exit code 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(OneLine(message)) {}
};

}  // namespace almmpc
