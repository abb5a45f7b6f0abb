// almmpc — validated reading of JSON input: every value is fetched through a key path, checked,
// and every key that was never read is reported as unknown (with a did-you-mean).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace almmpc {

/// A view of one JSON object of an input file. Errors are `InputError`s of the form
/// "<file>: <key.path>: <reason>".
class JsonReader {
 public:
  JsonReader(const nlohmann::json& object, std::string source, std::string path);

  bool Has(const std::string& key) const;
  JsonReader Object(const std::string& key);
  std::string String(const std::string& key);
  std::string String(const std::string& key, const std::string& default_value);
  std::string Enum(const std::string& key, const std::vector<std::string>& allowed);
  std::string Enum(const std::string& key, const std::vector<std::string>& allowed, const std::string& default_value);
  /// A finite number; `rule` is checked and named in the message when it fails.
  double Number(const std::string& key, const std::function<bool(double)>& rule, const std::string& rule_text);
  double Number(const std::string& key, const std::function<bool(double)>& rule, const std::string& rule_text,
                double default_value);
  /// A finite number satisfying `rule`, or none when the key is absent (the key still counts
  /// as known for the did-you-mean of RejectUnknownKeys).
  std::optional<double> OptionalNumber(const std::string& key, const std::function<bool(double)>& rule,
                                       const std::string& rule_text);
  /// A JSON boolean.
  bool Boolean(const std::string& key);
  /// An integer in [min, max].
  std::int64_t Integer(const std::string& key, std::int64_t min, std::int64_t max);
  std::int64_t Integer(const std::string& key, std::int64_t min, std::int64_t max, std::int64_t default_value);
  /// An array of exactly `size` finite numbers, each satisfying `rule`.
  std::vector<double> Numbers(const std::string& key, std::size_t size, const std::function<bool(double)>& rule,
                              const std::string& rule_text);
  const nlohmann::json& Raw(const std::string& key);

  /// Declares every key this object may hold, read or not on this input's branch: an unknown key
  /// is then matched against all of them, and a missing required key names the file's keys that
  /// are none of them (a misspelling far from the name).
  void Expect(std::vector<std::string> keys);

  /// Throws for the first key of this object that was never read, naming the closest key that
  /// was read, asked about (Has) or expected: "did you mean" when it looks like a misspelling.
  void RejectUnknownKeys() const;

  [[noreturn]] void Fail(const std::string& key, const std::string& reason) const;
  std::string KeyPath(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  const nlohmann::json& Get(const std::string& key);
  std::string MisspellingHint(const std::string& key) const;

  const nlohmann::json& object_;
  std::string source_;
  std::string path_;
  std::set<std::string> read_;
  mutable std::set<std::string> asked_;  ///< keys asked about with Has: known names for the did-you-mean
  std::vector<std::string> expected_;    ///< Expect's keys: known names as well
};

/// The bytes of an input file (`what`: "scenario", "table"). Throws InputError naming the path
/// when it is missing, a directory or unreadable.
std::string ReadInputFile(const std::string& path, const std::string& what);
/// Parses JSON text; any syntax error or number overflow (1e400) is an InputError
/// "<source>: not valid JSON (...)".
nlohmann::json ParseJsonText(const std::string& text, const std::string& source);

/// Levenshtein distance, for did-you-mean suggestions.
std::size_t EditDistance(const std::string& a, const std::string& b);

}  // namespace almmpc
