#include "cli_common.h"

#include <iostream>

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

}  // namespace lhmap::cli
