#include "offline/scenario/json_reader.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "offline/scenario/input_error.h"

namespace almmpc {
namespace {

std::string Shown(const nlohmann::json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

}  // namespace

std::string ReadInputFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, not a " + what + " file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open " + what + " file (" + std::strerror(errno) + ")");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read " + what + " file");
  return bytes.str();
}

nlohmann::json ParseJsonText(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 1e400
    throw InputError(source + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

JsonReader::JsonReader(const nlohmann::json& object, std::string source, std::string path)
    : object_(object), source_(std::move(source)), path_(std::move(path)) {
  if (!object_.is_object()) {
    throw InputError(source_ + ": " + (path_.empty() ? std::string("top level") : path_) +
                     ": expected a JSON object, got " + Shown(object_));
  }
}

std::string JsonReader::KeyPath(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

void JsonReader::Fail(const std::string& key, const std::string& reason) const {
  throw InputError(source_ + ": " + KeyPath(key) + ": " + reason);
}

bool JsonReader::Has(const std::string& key) const {
  asked_.insert(key);
  return object_.contains(key);
}

namespace {

// Whether `key` looks like a misspelling of `name`: at most two edits, or one contains the other
// (a name with a suffix, "horizon_steps" for "horizon").
bool LooksLike(const std::string& key, const std::string& name) {
  if (EditDistance(key, name) < 3) return true;
  const bool long_enough = std::min(key.size(), name.size()) >= 4;
  return long_enough && (key.find(name) != std::string::npos || name.find(key) != std::string::npos);
}

// The name in `names` closest to `key`: the nearest by edit distance among those that look like
// a misspelling of it, else the nearest of all (empty when `names` holds no other name).
template <typename Names>
std::string Closest(const std::string& key, const Names& names) {
  std::string best;
  bool best_looks = false;
  std::size_t best_distance = 0;
  for (const std::string& name : names) {
    if (name == key) continue;
    const bool looks = LooksLike(key, name);
    const std::size_t d = EditDistance(key, name);
    if (best.empty() || (looks && !best_looks) || (looks == best_looks && d < best_distance)) {
      best = name, best_looks = looks, best_distance = d;
    }
  }
  return best;
}

std::string Quote(const std::string& text) { return "\"" + text + "\""; }

}  // namespace

void JsonReader::Expect(std::vector<std::string> keys) { expected_ = std::move(keys); }

const nlohmann::json& JsonReader::Get(const std::string& key) {
  read_.insert(key);
  auto it = object_.find(key);
  if (it == object_.end()) Fail(key, "missing required key" + MisspellingHint(key));
  return *it;
}

// For a missing required key: the file's unknown key that looks like a misspelling of it, else
// (when Expect gave the object's keys) the file's unknown keys, whatever their spelling. Without
// Expect, every key not read yet counts as unknown.
std::string JsonReader::MisspellingHint(const std::string& key) const {
  std::vector<std::string> unknown;
  for (const auto& item : object_.items()) {
    const bool expected = std::find(expected_.begin(), expected_.end(), item.key()) != expected_.end();
    if (!read_.count(item.key()) && !expected) unknown.push_back(item.key());
  }
  const std::string near = Closest(key, unknown);
  if (!near.empty() && LooksLike(key, near))
    return " (the file has the unknown key " + Quote(near) + ": a misspelling?)";
  if (unknown.empty() || expected_.empty()) return "";
  std::string list;
  for (const std::string& name : unknown) list += (list.empty() ? "" : ", ") + Quote(name);
  return " (the file has the unknown key" + std::string(unknown.size() > 1 ? "s " : " ") + list + ")";
}

const nlohmann::json& JsonReader::Raw(const std::string& key) { return Get(key); }

JsonReader JsonReader::Object(const std::string& key) { return JsonReader(Get(key), source_, KeyPath(key)); }

std::string JsonReader::String(const std::string& key) {
  const auto& value = Get(key);
  if (!value.is_string()) Fail(key, "expected a string, got " + Shown(value));
  return value.get<std::string>();
}

std::string JsonReader::String(const std::string& key, const std::string& default_value) {
  if (!Has(key)) {
    read_.insert(key);
    return default_value;
  }
  return String(key);
}

std::string JsonReader::Enum(const std::string& key, const std::vector<std::string>& allowed) {
  const std::string value = String(key);
  if (std::find(allowed.begin(), allowed.end(), value) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + ("\"" + a + "\"");
    Fail(key, "\"" + value + "\" is not one of " + list);
  }
  return value;
}

std::string JsonReader::Enum(const std::string& key, const std::vector<std::string>& allowed,
                             const std::string& default_value) {
  if (!Has(key)) {
    read_.insert(key);
    return default_value;
  }
  return Enum(key, allowed);
}

double JsonReader::Number(const std::string& key, const std::function<bool(double)>& rule,
                          const std::string& rule_text) {
  const auto& value = Get(key);
  if (!value.is_number()) Fail(key, "expected a number, got " + Shown(value));
  const double number = value.get<double>();
  if (!std::isfinite(number)) Fail(key, "must be finite, got " + Shown(value));
  if (!rule(number)) Fail(key, Shown(value) + " violates the rule: " + rule_text);
  return number;
}

double JsonReader::Number(const std::string& key, const std::function<bool(double)>& rule, const std::string& rule_text,
                          double default_value) {
  if (!Has(key)) {
    read_.insert(key);
    return default_value;
  }
  return Number(key, rule, rule_text);
}

std::optional<double> JsonReader::OptionalNumber(const std::string& key, const std::function<bool(double)>& rule,
                                                 const std::string& rule_text) {
  if (!Has(key)) {
    read_.insert(key);
    return std::nullopt;
  }
  return Number(key, rule, rule_text);
}

bool JsonReader::Boolean(const std::string& key) {
  const auto& value = Get(key);
  if (!value.is_boolean()) Fail(key, "expected true or false, got " + Shown(value));
  return value.get<bool>();
}

std::int64_t JsonReader::Integer(const std::string& key, std::int64_t min, std::int64_t max) {
  const auto& value = Get(key);
  if (!value.is_number_integer()) Fail(key, "expected an integer, got " + Shown(value));
  const std::int64_t number = value.get<std::int64_t>();
  if (value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(max)) {
    Fail(key, Shown(value) + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  if (number < min || number > max) {
    Fail(key, Shown(value) + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return number;
}

std::int64_t JsonReader::Integer(const std::string& key, std::int64_t min, std::int64_t max,
                                 std::int64_t default_value) {
  if (!Has(key)) {
    read_.insert(key);
    return default_value;
  }
  return Integer(key, min, max);
}

std::vector<double> JsonReader::Numbers(const std::string& key, std::size_t size,
                                        const std::function<bool(double)>& rule, const std::string& rule_text) {
  const auto& value = Get(key);
  if (!value.is_array() || value.size() != size) {
    Fail(key, "expected an array of " + std::to_string(size) + " numbers, got " + Shown(value));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < size; ++i) {
    const auto& item = value[i];
    const std::string item_key = key + "[" + std::to_string(i) + "]";
    if (!item.is_number()) Fail(item_key, "expected a number, got " + Shown(item));
    const double number = item.get<double>();
    if (!std::isfinite(number)) Fail(item_key, "must be finite");
    if (!rule(number)) Fail(item_key, Shown(item) + " violates the rule: " + rule_text);
    out.push_back(number);
  }
  return out;
}

void JsonReader::RejectUnknownKeys() const {
  std::set<std::string> known = read_;
  known.insert(asked_.begin(), asked_.end());
  known.insert(expected_.begin(), expected_.end());
  // A key read but missing from Expect's list is still known (read_): it only misses from the
  // suggestions on the branches that do not read it. No exception for it: a parser's input must
  // never end in anything but an InputError (the fuzz targets hold that).
  for (const auto& [key, value] : object_.items()) {
    if (read_.count(key)) continue;
    const std::string best = Closest(key, known);
    if (best.empty()) Fail(key, "unknown key");
    Fail(key,
         "unknown key (" +
             (LooksLike(key, best) ? "did you mean " + Quote(best) + "?" : "the closest known key is " + Quote(best)) +
             ")");
  }
}

}  // namespace almmpc
