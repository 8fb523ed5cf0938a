// Shared by the subcommands of the `lhmap` CLI: config loading with --config/--set, errors.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "lhmap/core/config.h"

namespace lhmap::cli {

/// The --config, --set and --print-config options of a subcommand that takes a config.
struct ConfigArgs {
  std::string path;
  std::vector<std::string> overrides;
  bool print = false;

  void Register(CLI::App* app, const std::string& default_hint);
  /// The config file (or an empty one) with the overrides applied.
  Config Load() const;
};

/// Prints the effective config (after Load calls) and returns true when --print-config was given.
bool MaybePrintConfig(const ConfigArgs& args, const Config& effective);

/// Fails before any work (FileError naming the folder) when `path`'s folder cannot be written.
void CheckWritableFolder(const std::string& path);

void RegisterDatasetInfo(CLI::App& app);
void RegisterPoseGraphDemo(CLI::App& app);
void RegisterSimulate(CLI::App& app);
void RegisterOverlay(CLI::App& app);
void RegisterBuildMap(CLI::App& app);
void RegisterRefinePoses(CLI::App& app);
void RegisterCalibrateGround(CLI::App& app);
void RegisterTrain(CLI::App& app);
void RegisterMakeLHMap(CLI::App& app);
void RegisterLocalize(CLI::App& app);
void RegisterEvaluate(CLI::App& app);

}  // namespace lhmap::cli
