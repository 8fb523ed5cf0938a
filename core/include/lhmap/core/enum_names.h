// Enums that cross a config file or a report as text, in the spirit of COLMAP's enum_utils: each
// such enum has a free function `EnumNames(E)` (found by argument-dependent lookup) that returns
// its (value, name) pairs; config files and reports then read and write the names.
#pragma once

#include <string>
#include <utility>

namespace lhmap {

/// The name of `value` ("?" for a value without one).
template <typename E>
std::string EnumToString(E value) {
  for (const auto& [v, name] : EnumNames(E{})) {
    if (v == value) return name;
  }
  return "?";
}

/// Parses a name; false (and `value` unchanged) for text that names no value.
template <typename E>
bool EnumFromString(const std::string& text, E* value) {
  for (const auto& [v, name] : EnumNames(E{})) {
    if (text == name) {
      *value = v;
      return true;
    }
  }
  return false;
}

/// "a, b or c": the names, for error messages.
template <typename E>
std::string EnumChoices() {
  std::string out;
  const auto& names = EnumNames(E{});
  for (size_t i = 0; i < names.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + std::string(names[i].second);
  }
  return out;
}

}  // namespace lhmap
