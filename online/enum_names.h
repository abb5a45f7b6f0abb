// almmpc — the names of the online enums, as traces, summaries and `almmpc step` print them:
// one table per enum, beside its enum, read by one function.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace almmpc {

/// names[value] for an enum numbered 0, 1, …, N−1 (each table's static_assert pins N to the enum's
/// last enumerator); `unknown` for a value outside the table.
template <typename Enum, std::size_t N>
constexpr const char* EnumName(Enum value, const std::array<const char*, N>& names, const char* unknown = "?") {
  const auto index = static_cast<std::size_t>(value);
  return index < N ? names[index] : unknown;
}

/// Whether `names` has exactly one entry per enumerator, `last` being the last one.
template <typename Enum, std::size_t N>
constexpr bool NamesEveryValue(const std::array<const char*, N>& /*names*/, Enum last) {
  return static_cast<std::size_t>(last) + 1 == N;
}

/// Whether `value` is one of the enumerators `names` names (a value read from memory, e.g. a fuzzed one).
template <typename Enum, std::size_t N>
constexpr bool NamesValue(Enum value, const std::array<const char*, N>& /*names*/) {
  return static_cast<std::size_t>(value) < N;
}

/// The enumerator named `text` in `names`: true and *value set, or false (value untouched).
template <typename Enum, std::size_t N>
constexpr bool EnumFromName(std::string_view text, const std::array<const char*, N>& names, Enum* value) {
  for (std::size_t i = 0; i < N; ++i) {
    if (text == names[i]) {
      *value = static_cast<Enum>(i);
      return true;
    }
  }
  return false;
}

}  // namespace almmpc
