#include "cli_common.h"

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "lhmap/core/io.h"

namespace lhmap::cli {

void ConfigArgs::Register(CLI::App* app, const std::string& default_hint) {
  app->add_option("--config", path, "YAML config file (defaults: " + default_hint + ")");
  app->add_option("--set", overrides,
                  "Override a config value, section.key=value (YAML syntax), repeatable")
      ->take_all();
  app->add_flag("--print-config", print, "Print the effective config as YAML and exit");
}

Config ConfigArgs::Load() const {
  Config config = path.empty() ? Config() : Config::FromFile(path);
  config.ApplyOverrides(overrides);
  return config;
}

bool MaybePrintConfig(const ConfigArgs& args, const Config& effective) {
  if (!args.print) return false;
  std::cout << effective.ToYaml();
  return true;
}

// Fails before any work when `path`'s folder cannot be written.
void CheckWritableFolder(const std::string& path) {
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::filesystem::path probe = dir / ".lhmap_write_test";
  FILE* f = std::fopen(probe.c_str(), "w");
  if (!f) throw FileError(dir.string() + ": output folder is not writable");
  std::fclose(f);
  std::filesystem::remove(probe, ec);
}

}  // namespace lhmap::cli
