// YAML configuration into plain options structs (docs/config.md).
//
// An options struct has in-class defaults, a `Check()` that throws std::invalid_argument naming the
// key and the allowed range, and a field list for loading, saving and comparing:
//
//   struct RefinerOptions {
//     double loss_scale_px = 2.0;
//     template <typename Visitor> void VisitFields(Visitor& v) { v("loss_scale_px", loss_scale_px);
//     } void Check() const;
//   };
//
// A config file is a YAML map of sections (`refiner: {loss_scale_px: 3}`); a section may be nested
// (`sim.lidar`). An absent key keeps the default, an unknown key or section is an error naming the
// file, line and key, and `--set section.key=value` overrides are applied to the YAML tree first.
// A file may start from others (`include: base.yaml` or a list, relative to the including file):
// their sections are merged key by key, later files and the including file's own keys winning.
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "lhmap/core/enum_names.h"

namespace lhmap {

/// Bad configuration: an unknown key, a value of the wrong type or out of range.
class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

namespace config_internal {

template <typename T>
struct IsVector : std::false_type {};
template <typename T>
struct IsVector<std::vector<T>> : std::true_type {};

template <typename T>
std::string TypeName() {
  if constexpr (std::is_same_v<T, bool>)
    return "true or false";
  else if constexpr (std::is_enum_v<T>)
    return EnumChoices<T>();
  else if constexpr (std::is_integral_v<T>)
    return "an integer";
  else if constexpr (std::is_floating_point_v<T>)
    return "a number";
  else if constexpr (std::is_same_v<T, std::string>)
    return "a string";
  else
    return "a list (each item " + TypeName<typename T::value_type>() + ")";
}

template <typename T>
bool Decode(const YAML::Node& node, T* value) {
  if constexpr (IsVector<T>::value) {
    if (!node.IsSequence()) return false;
    T out;
    for (const auto& item : node) {
      typename T::value_type v;
      if (!Decode(item, &v)) return false;
      out.push_back(v);
    }
    *value = out;
    return true;
  } else {
    if (!node.IsScalar()) return false;
    if constexpr (std::is_enum_v<T>) {  // by name (lhmap/core/enum_names.h)
      return EnumFromString(node.Scalar(), value);
    } else if constexpr (std::is_floating_point_v<T>) {
      // yaml-cpp accepts .nan and .inf; a config value is never meant to be either.
      T v;
      if (!YAML::convert<T>::decode(node, v) || !(v == v) || v - v != 0) return false;
      *value = v;
      return true;
    } else {
      return YAML::convert<T>::decode(node, *value);
    }
  }
}

template <typename T>
std::string Describe(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "nothing";
}

std::string Location(const std::string& file, const YAML::Node& node);
/// A mapping key's text; throws ConfigError at the key's line for a list, map or empty key.
std::string KeyName(const std::string& file, const YAML::Node& key);

/// Which file each key (a dotted path: "localizer.models") came from, where files include others.
using KeyOrigins = std::map<std::string, std::string>;

/// Reads the fields of one section and records which keys were used.
class FieldReader {
 public:
  /// `file`: the config's name; `origins` (optional): the file of each key where it differs.
  FieldReader(const YAML::Node& section, std::string prefix, std::string file,
              const KeyOrigins* origins = nullptr)
      : section_(section), prefix_(std::move(prefix)), file_(std::move(file)), origins_(origins) {}

  template <typename T>
  void operator()(const char* key, T& value) {
    known_.insert(key);
    const YAML::Node node = section_[key];
    if (!node.IsDefined() || node.IsNull()) return;
    if (!Decode(node, &value)) {
      throw ConfigError(Location(FileOf(key), node) + "key '" + prefix_ + key + "': expected " +
                        TypeName<T>() + ", got " + Describe<T>(node));
    }
  }

  /// Throws for a key of the section that no field has. A key whose value is a map is a nested
  /// section, left to Config::RejectUnusedSections.
  void RejectUnknownKeys() const;
  const std::set<std::string>& known() const { return known_; }

 private:
  std::string FileOf(const std::string& key) const;
  YAML::Node section_;
  std::string prefix_, file_;
  const KeyOrigins* origins_;
  std::set<std::string> known_;
};

/// The shortest decimal text that reads back as exactly `value`.
std::string FormatDouble(double value);

class FieldWriter {
 public:
  explicit FieldWriter(YAML::Node node) : node_(node) {}
  template <typename T>
  void operator()(const char* key, const T& value) {
    node_[key] = Encode(value);
  }

 private:
  template <typename T>
  static YAML::Node Encode(const T& value) {
    if constexpr (IsVector<T>::value) {
      YAML::Node list(YAML::NodeType::Sequence);
      for (const auto& item : value) list.push_back(Encode(item));
      list.SetStyle(YAML::EmitterStyle::Flow);
      return list;
    } else if constexpr (std::is_enum_v<T>) {
      return YAML::Node(EnumToString(value));
    } else if constexpr (std::is_floating_point_v<T>) {
      return YAML::Node(FormatDouble(value));
    } else {
      return YAML::Node(value);
    }
  }

 private:
  YAML::Node node_;
};

template <typename Options>
class FieldComparer {
 public:
  explicit FieldComparer(const Options& other) : other_(other) {}
  template <typename T>
  void operator()(const char* key, const T& value) {
    // Find the same field in `other_` by visiting it with a matching key.
    bool found = false;
    auto match = [&](const char* other_key, const auto& other_value) {
      using U = std::decay_t<decltype(other_value)>;
      if constexpr (std::is_same_v<U, T>) {
        if (std::string(other_key) == key) {
          found = true;
          if (!(other_value == value)) equal_ = false;
        }
      }
    };
    const_cast<Options&>(other_).VisitFields(match);
    if (!found) equal_ = false;
  }
  bool equal() const { return equal_; }

 private:
  const Options& other_;
  bool equal_ = true;
};

}  // namespace config_internal

/// A parsed YAML config file (or an empty one), with `--set` overrides applied.
class Config {
 public:
  /// An empty config: every section keeps its defaults.
  Config() : root_(YAML::NodeType::Map) {}
  /// Parses `path` and the files it includes (top-level key `include`: a file name or a list of
  /// them, relative to the including file's folder, each merged over the one before and the file's
  /// own keys over them all; includes may nest). Throws ConfigError naming the file (and line) if
  /// one is missing or not YAML, an include that is not a name, or an include cycle.
  static Config FromFile(const std::string& path);
  /// Parses YAML text; `name` stands for the file in messages.
  static Config FromString(const std::string& yaml, const std::string& name = "<config>");

  /// Applies `section.key=value` (value in YAML syntax: 3, true, text, [1, 2]). Throws ConfigError
  /// for a malformed override.
  void ApplyOverride(const std::string& assignment);
  void ApplyOverrides(const std::vector<std::string>& assignments);

  /// Fills `options` from `section` (dotted for nested sections), then calls Check(). Errors name
  /// the file, the line and the full key; on error `options` is left unchanged.
  template <typename Options>
  void Load(const std::string& section, Options* options) {
    std::set<std::string>& fields = used_sections_[section];
    Options loaded = *options;  // `options` changes only if the whole section is valid
    const YAML::Node node = Find(section);
    if (node.IsDefined() && !node.IsNull()) {
      if (!node.IsMap()) {
        throw ConfigError(config_internal::Location(name_, node) + "section '" + section +
                          "' must be a map of keys");
      }
      config_internal::FieldReader reader(node, section + ".", name_, &origins_);
      loaded.VisitFields(reader);
      reader.RejectUnknownKeys();
      fields = reader.known();
    }
    try {
      loaded.Check();
    } catch (const std::invalid_argument& e) {
      // Check() names keys bare ("passes") or with their section ("localizer.passes").
      const std::string what = e.what();
      const bool named = what.rfind(section + ".", 0) == 0;
      const std::string key = what.substr(0, what.find(' '));  // the key it names, if any
      throw ConfigError(FileOf(named ? key : section + "." + key) + ": " +
                        (named ? what : section + "." + what));
    }
    *options = loaded;
  }

  /// The value of section.key if present, else `fallback` (for options that choose the defaults
  /// of the others, like a network preset). Throws ConfigError for a value of the wrong type.
  template <typename T>
  T Peek(const std::string& section, const std::string& key, const T& fallback) const {
    const YAML::Node node = Find(section);
    if (!node.IsDefined() || !node.IsMap()) return fallback;
    const YAML::Node& const_node = node;
    const YAML::Node value = const_node[key];
    if (!value.IsDefined() || value.IsNull()) return fallback;
    T out;
    if (!config_internal::Decode(value, &out)) {
      throw ConfigError(config_internal::Location(name_, value) + "key '" + section + "." + key +
                        "': expected " + config_internal::TypeName<T>());
    }
    return out;
  }

  /// Throws ConfigError for a section (top-level or nested) that no Load() asked for.
  void RejectUnusedSections() const;

  /// Writes `options` into `section` of this config.
  template <typename Options>
  void Store(const std::string& section, const Options& options) {
    YAML::Node node = FindOrCreate(section);
    config_internal::FieldWriter writer(node);
    const_cast<Options&>(options).VisitFields(writer);
  }

  std::string ToYaml() const;
  /// Writes ToYaml() atomically.
  void Save(const std::string& path) const;
  const std::string& name() const { return name_; }
  /// The file that key (dotted: "localizer.models") or section came from: name() unless an
  /// included file gave it.
  std::string FileOf(const std::string& key) const;

 private:
  YAML::Node Find(const std::string& section) const;
  YAML::Node FindOrCreate(const std::string& section);

  YAML::Node root_;
  std::string name_ = "(defaults and --set)";
  std::map<std::string, std::set<std::string>> used_sections_;  // section -> its field names
  config_internal::KeyOrigins origins_;  // keys from included files (FromFile)
};

/// True when every field of `a` equals that of `b`.
template <typename Options>
bool OptionsEqual(const Options& a, const Options& b) {
  config_internal::FieldComparer<Options> comparer(b);
  const_cast<Options&>(a).VisitFields(comparer);
  return comparer.equal();
}

/// Range checks for Check(): throw std::invalid_argument("key must be in [lo, hi], got v").
void CheckInRange(const char* key, double value, double lo, double hi);
void CheckPositive(const char* key, double value);
void CheckOneOf(const char* key, const std::string& value, const std::vector<std::string>& allowed);

}  // namespace lhmap
