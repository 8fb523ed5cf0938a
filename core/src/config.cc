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

std::string FieldReader::FileOf(const std::string& key) const {
  if (origins_ == nullptr) return file_;
  const auto it = origins_->find(prefix_ + key);
  return it == origins_->end() ? file_ : it->second;
}

void FieldReader::RejectUnknownKeys() const {
  for (const auto& item : section_) {
    const std::string key = KeyName(file_, item.first);
    if (known_.count(key) || item.second.IsMap()) continue;
    std::string known;
    for (const auto& k : known_) known += (known.empty() ? "" : ", ") + k;
    throw ConfigError(Location(FileOf(key), item.first) + "unknown key '" + prefix_ + key +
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

constexpr int kMaxIncludeDepth = 16;

// A file's tree with its includes merged in, and the file of every key that an include gave.
struct MergedTree {
  YAML::Node root = YAML::Node(YAML::NodeType::Map);
  config_internal::KeyOrigins origins;
};

// Whether dotted `key` is `path` or lies below it ("a.b" is under "a", "ab" is not).
bool IsUnder(const std::string& key, const std::string& path) {
  return key.compare(0, path.size(), path) == 0 &&
         (key.size() == path.size() || key[path.size()] == '.');
}

void EraseOrigins(const std::string& path, config_internal::KeyOrigins* origins) {
  for (auto it = origins->lower_bound(path); it != origins->end();) {
    if (it->first.compare(0, path.size(), path) != 0) break;  // sorted: past path's keys
    it = IsUnder(it->first, path) ? origins->erase(it) : std::next(it);
  }
}

// Every key path of `node` (sections and their keys) as coming from `file`.
void RecordOrigins(const YAML::Node& node, const std::string& prefix, const std::string& file,
                   config_internal::KeyOrigins* origins) {
  if (!node.IsMap()) return;
  for (const auto& item : node) {
    if (!item.first.IsScalar()) continue;  // a bad key is reported when loaded
    const std::string path =
        prefix.empty() ? item.first.Scalar() : prefix + "." + item.first.Scalar();
    (*origins)[path] = file;
    RecordOrigins(item.second, path, file, origins);
  }
}

// `src` over `dst`: maps merge key by key, anything else replaces. `src_origins` are the files of
// src's keys (those absent came from `src_file`).
void MergeInto(YAML::Node dst, const YAML::Node& src, const std::string& prefix,
               const config_internal::KeyOrigins& src_origins, const std::string& src_file,
               config_internal::KeyOrigins* dst_origins) {
  for (const auto& item : src) {
    if (!item.first.IsScalar()) {
      dst[item.first] = item.second;  // kept for the loader to report at its line
      continue;
    }
    const std::string key = item.first.Scalar();
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    const YAML::Node& const_dst = dst;
    const YAML::Node existing = const_dst[key];
    if (existing.IsDefined() && existing.IsMap() && item.second.IsMap()) {
      MergeInto(dst[key], item.second, path, src_origins, src_file, dst_origins);
      continue;
    }
    // The key node itself moves over, so that messages give its own line.
    if (existing.IsDefined()) dst.remove(key);
    dst[item.first] = item.second;
    // Its keys now come from src: src_file, unless src had them from a file of its own.
    EraseOrigins(path, dst_origins);
    (*dst_origins)[path] = src_file;
    RecordOrigins(item.second, path, src_file, dst_origins);
    for (auto it = src_origins.lower_bound(path); it != src_origins.end(); ++it) {
      if (it->first.compare(0, path.size(), path) != 0) break;
      if (IsUnder(it->first, path)) (*dst_origins)[it->first] = it->second;
    }
  }
}

YAML::Node ParseConfigText(const std::string& yaml, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) {
    throw ConfigError(name + ": a config file must be a map of sections (section: {key: value})");
  }
  return root;
}

// The files named by `root`'s top-level `include` (removed from it), resolved against `dir`.
std::vector<std::string> TakeIncludes(YAML::Node root, const std::string& name,
                                      const std::filesystem::path& dir) {
  const YAML::Node& const_root = root;
  const YAML::Node include = const_root["include"];
  if (!include.IsDefined()) return {};
  std::vector<YAML::Node> items;
  if (include.IsScalar()) {
    items.push_back(include);
  } else if (include.IsSequence()) {
    for (const auto& item : include) items.push_back(item);
  }
  if (items.empty() && !include.IsNull()) {
    throw ConfigError(config_internal::Location(name, include) +
                      "include: expected a config file's name or a list of them");
  }
  std::vector<std::string> files;
  for (const YAML::Node& item : items) {
    if (!item.IsScalar() || item.Scalar().empty()) {
      throw ConfigError(config_internal::Location(name, item) +
                        "include: expected a config file's name, got " +
                        (item.IsMap()        ? "a map"
                         : item.IsSequence() ? "a list"
                                             : "nothing"));
    }
    const std::filesystem::path file(item.Scalar());
    files.push_back((file.is_absolute() ? file : dir / file).lexically_normal().string());
  }
  root.remove("include");
  return files;
}

MergedTree LoadMerged(const std::string& path, std::vector<std::string>* chain) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw ConfigError(path + ": config file not found" +
                      (chain->empty() ? "" : " (included by " + chain->back() + ")"));
  }
  constexpr std::uintmax_t kMaxConfigBytes = 16u << 20;  // far beyond any config, short of a hang
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (!ec && bytes > kMaxConfigBytes) {
    throw ConfigError(path + ": " + std::to_string(bytes) +
                      " bytes is not a config file (at most 16 MiB)");
  }
  const std::string canonical = std::filesystem::weakly_canonical(path, ec).string();
  for (const std::string& open : *chain) {
    if (std::filesystem::weakly_canonical(open, ec).string() == canonical) {
      std::string cycle;
      for (const std::string& file : *chain) cycle += file + " -> ";
      throw ConfigError(path + ": config files include each other: " + cycle + path);
    }
  }
  if (static_cast<int>(chain->size()) >= kMaxIncludeDepth) {
    throw ConfigError(path + ": includes nested deeper than " + std::to_string(kMaxIncludeDepth));
  }
  const YAML::Node own = ParseConfigText(ReadTextFile(path), path);
  const std::vector<std::string> includes =
      TakeIncludes(own, path, std::filesystem::path(path).parent_path());
  MergedTree merged;
  chain->push_back(path);
  for (const std::string& file : includes) {
    const MergedTree base = LoadMerged(file, chain);
    MergeInto(merged.root, base.root, "", base.origins, file, &merged.origins);
  }
  chain->pop_back();
  // The file's own keys over its includes'; a key of its own names no other file.
  MergeInto(merged.root, own, "", {}, path, &merged.origins);
  for (auto it = merged.origins.begin(); it != merged.origins.end();) {
    it = it->second == path ? merged.origins.erase(it) : std::next(it);
  }
  return merged;
}

}  // namespace

Config Config::FromFile(const std::string& path) {
  std::vector<std::string> chain;
  MergedTree merged = LoadMerged(path, &chain);
  Config config;
  config.name_ = path;
  config.root_ = merged.root;
  config.origins_ = std::move(merged.origins);
  return config;
}

Config Config::FromString(const std::string& yaml, const std::string& name) {
  Config config;
  config.name_ = name;
  config.root_ = ParseConfigText(yaml, name);
  const YAML::Node& const_root = config.root_;
  if (const_root["include"].IsDefined()) {
    throw ConfigError(config_internal::Location(name, const_root["include"]) +
                      "include: only a config file (Config::FromFile) may include others");
  }
  return config;
}

std::string Config::FileOf(const std::string& key) const {
  const auto it = origins_.find(key);
  return it == origins_.end() ? name_ : it->second;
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
  EraseOrigins(section + "." + path.back(), &origins_);  // now the command line's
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
        throw ConfigError(config_internal::Location(FileOf(key), item.first) + "unknown section '" +
                          key + "' (this command reads: " + known + ")");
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
