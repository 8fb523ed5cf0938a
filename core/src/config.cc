#include "lhmap/core/config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>

#include "lhmap/core/io.h"

namespace lhmap {
namespace config_internal {

std::string Location(const std::string& file, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.is_null()) return file + ": ";
  return file + ":" + std::to_string(mark.line + 1) + ": ";
}

std::string KeyName(const std::string& file, const YAML::Node& key) {
  if (!key.IsScalar()) {
    throw ConfigError(Location(file, key) + "expected a plain key name, got " +
                      (key.IsSequence() ? "a list"
                       : key.IsMap()    ? "a map"
                                        : "an empty key"));
  }
  return key.Scalar();
}

std::string FormatDouble(double value) {
  char buf[64];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

void FieldReader::RejectUnknownKeys() const {
  for (const auto& item : section_) {
    const std::string key = KeyName(file_, item.first);
    if (known_.count(key) || item.second.IsMap()) continue;
    std::string known;
    for (const auto& k : known_) known += (known.empty() ? "" : ", ") + k;
    throw ConfigError(Location(file_, item.first) + "unknown key '" + prefix_ + key +
                      "' (known keys: " + known + ")");
  }
}

}  // namespace config_internal

namespace {

std::vector<std::string> SplitDots(const std::string& path) {
  std::vector<std::string> parts;
  std::string::size_type start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    parts.push_back(path.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return parts;
}

}  // namespace

Config Config::FromFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw ConfigError(path + ": config file not found");
  }
  return FromString(ReadTextFile(path), path);
}

Config Config::FromString(const std::string& yaml, const std::string& name) {
  Config config;
  config.name_ = name;
  try {
    config.root_ = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (config.root_.IsNull()) config.root_ = YAML::Node(YAML::NodeType::Map);
  if (!config.root_.IsMap()) {
    throw ConfigError(name + ": a config file must be a map of sections (section: {key: value})");
  }
  return config;
}

void Config::ApplyOverride(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set '" + assignment + "': expected section.key=value");
  }
  const std::vector<std::string> path = SplitDots(assignment.substr(0, eq));
  if (path.size() < 2 ||
      std::any_of(path.begin(), path.end(), [](const std::string& p) { return p.empty(); })) {
    throw ConfigError("--set '" + assignment + "': expected section.key=value");
  }
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set '" + assignment + "': value is not valid YAML: " + e.msg);
  }
  std::string section;
  for (size_t i = 0; i + 1 < path.size(); ++i) section += (i ? "." : "") + path[i];
  YAML::Node node = FindOrCreate(section);
  node[path.back()] = value;
}

void Config::ApplyOverrides(const std::vector<std::string>& assignments) {
  for (const auto& a : assignments) ApplyOverride(a);
}

YAML::Node Config::Find(const std::string& section) const {
  // reset() re-points a handle; plain assignment would overwrite the node in the tree. Lookups go
  // through a const reference so that they never insert keys.
  YAML::Node walk;
  walk.reset(root_);
  for (const auto& part : SplitDots(section)) {
    if (!walk.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& const_walk = walk;
    const YAML::Node next = const_walk[part];
    if (!next.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    walk.reset(next);
  }
  return walk;
}

YAML::Node Config::FindOrCreate(const std::string& section) {
  YAML::Node walk;
  walk.reset(root_);
  for (const auto& part : SplitDots(section)) {
    YAML::Node next = walk[part];
    if (!next.IsMap()) {
      if (next.IsDefined() && !next.IsNull()) {
        throw ConfigError(name_ + ": '" + section + "' must be a map, '" + part + "' is a value");
      }
      walk[part] = YAML::Node(YAML::NodeType::Map);
      next = walk[part];
    }
    walk.reset(next);
  }
  return walk;
}

void Config::RejectUnusedSections() const {
  // A key is fine if it is a field of a loaded section, a loaded section, or on the path to one.
  std::set<std::string> used_prefixes;
  for (const auto& [section, fields] : used_sections_) {
    std::string prefix;
    for (const auto& part : SplitDots(section)) {
      prefix += (prefix.empty() ? "" : ".") + part;
      used_prefixes.insert(prefix);
    }
  }
  std::function<void(const YAML::Node&, const std::string&)> visit = [&](const YAML::Node& map,
                                                                         const std::string& path) {
    const auto section = used_sections_.find(path);
    for (const auto& item : map) {
      const std::string name = config_internal::KeyName(name_, item.first);
      if (section != used_sections_.end() && section->second.count(name)) continue;
      const std::string key = path.empty() ? name : path + "." + name;
      if (!used_prefixes.count(key)) {
        std::string known;
        for (const auto& [s, f] : used_sections_) known += (known.empty() ? "" : ", ") + s;
        throw ConfigError(config_internal::Location(name_, item.first) + "unknown section '" + key +
                          "' (this command reads: " + known + ")");
      }
      if (item.second.IsMap()) visit(item.second, key);
    }
  };
  visit(root_, "");
}

std::string Config::ToYaml() const {
  YAML::Emitter out;
  out.SetDoublePrecision(std::numeric_limits<double>::max_digits10);
  out << root_;
  return std::string(out.c_str()) + "\n";
}

void Config::Save(const std::string& path) const { WriteTextFileAtomically(path, ToYaml()); }

void CheckInRange(const char* key, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream os;
    os << key << " must be in [" << lo << ", " << hi << "], got " << value;
    throw std::invalid_argument(os.str());
  }
}

void CheckPositive(const char* key, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream os;
    os << key << " must be > 0, got " << value;
    throw std::invalid_argument(os.str());
  }
}

void CheckOneOf(const char* key, const std::string& value,
                const std::vector<std::string>& allowed) {
  for (const auto& a : allowed)
    if (a == value) return;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  throw std::invalid_argument(std::string(key) + " must be one of {" + list + "}, got '" + value +
                              "'");
}

}  // namespace lhmap
