// The `lhmap` command-line tool: one subcommand per capability; each parses its arguments and YAML
// config, calls the library and prints or writes the result.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <exception>
#include <iostream>
#include <string>

#include "cli_common.h"

int main(int argc, char** argv) {
  CLI::App app{
      "lhmap: localize a monocular camera in a LiDAR point-cloud map (LHMap-loc with a Ceres "
      "hybrid refinement). Run `lhmap SUBCOMMAND --help` for each subcommand."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("lhmap ") + LHMAP_VERSION);
  lhmap::cli::RegisterDatasetInfo(app);
  lhmap::cli::RegisterPoseGraphDemo(app);
  lhmap::cli::RegisterSimulate(app);
  lhmap::cli::RegisterBuildMap(app);
  lhmap::cli::RegisterRefinePoses(app);
  lhmap::cli::RegisterCalibrateGround(app);
  lhmap::cli::RegisterOverlay(app);
  lhmap::cli::RegisterTrain(app);
  lhmap::cli::RegisterMakeLHMap(app);
  lhmap::cli::RegisterLocalize(app);
  lhmap::cli::RegisterEvaluate(app);
  // --print-config reads no input: a subcommand's required options are not required with it.
  if (std::any_of(argv + 1, argv + argc,
                  [](const char* arg) { return std::string(arg) == "--print-config"; })) {
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
      for (CLI::Option* option : sub->get_options([](CLI::Option*) { return true; })) {
        option->required(false);
      }
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "lhmap: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
