// almmpc fuzzing — helpers shared by the libFuzzer targets: the finding check and a reader that
// turns the fuzzer's bytes into values (including NaN, ±Inf, denormals and huge numbers).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "offline/scenario/input_error.h"

namespace almmpc::fuzz {

/// A violated invariant is a finding: print it and abort, so that libFuzzer keeps the input.
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "almmpc fuzz finding: %s\n", what);
    std::abort();
  }
}

/// The project's rule for InputError messages: one line, starting with the source it names.
inline void RequireOneLineMessage(const std::string& message, const std::string& source) {
  Require(message.find('\n') == std::string::npos && message.find('\r') == std::string::npos,
          "InputError message spans several lines");
  Require(message.compare(0, source.size(), source) == 0, "InputError message does not start with the file name");
}

/// The parser targets' rule: `parse(text)` returns, or throws InputError with a one-line message
/// naming `source`. Any other exception escapes to libFuzzer, which reports it (a finding).
template <typename Parse>
int ParseOrRefuse(const std::uint8_t* data, std::size_t size, const std::string& source, Parse parse) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    parse(text);
  } catch (const InputError& e) {
    RequireOneLineMessage(e.what(), source);
  }
  return 0;
}

/// Consumes the input front to back; once it is exhausted every read returns its default.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::uint8_t Byte(std::uint8_t default_value = 0) { return at_ < size_ ? data_[at_++] : default_value; }
  bool Bool(bool default_value) { return at_ < size_ ? (Byte() & 1) != 0 : default_value; }

  /// A selector byte picks: the default, a special value (0, ±0, NaN, ±Inf, ±1e300, denormal,
  /// max, lowest, epsilon), the default scaled by a power of ten, or eight raw bytes.
  double Double(double default_value) {
    if (at_ >= size_) return default_value;
    const std::uint8_t selector = Byte();
    switch (selector % 4) {
      case 0:
        return default_value;
      case 1: {
        static constexpr double kSpecial[] = {0.0,
                                              -0.0,
                                              std::numeric_limits<double>::quiet_NaN(),
                                              std::numeric_limits<double>::infinity(),
                                              -std::numeric_limits<double>::infinity(),
                                              1e300,
                                              -1e300,
                                              std::numeric_limits<double>::denorm_min(),
                                              std::numeric_limits<double>::max(),
                                              std::numeric_limits<double>::lowest(),
                                              std::numeric_limits<double>::epsilon(),
                                              -1.0,
                                              1.0,
                                              1.5707963267948966};
        return kSpecial[Byte() % (sizeof kSpecial / sizeof kSpecial[0])];
      }
      case 2:
        return default_value * std::pow(10.0, static_cast<int>(Byte() % 41) - 20) * ((Byte() & 1) ? -1 : 1);
      default: {
        std::uint8_t raw[8] = {};
        for (std::uint8_t& b : raw) b = Byte();
        double value;
        std::memcpy(&value, raw, sizeof value);
        return value;
      }
    }
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

}  // namespace almmpc::fuzz
