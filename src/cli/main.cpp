// Entry point of the `helica` program: one binary, one subcommand per job.
// Each subsystem registers its subcommands; errors reach the user as one clear line.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "cli/commands.hpp"
#include "core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Helica: screw-propelled and wheeled vehicles in granular media (DEM, RFT, scaling laws)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "helica 0.1.0");
  helica::cli::CommandSet commands;
  helica::cli::register_dem_commands(app, commands);
  helica::cli::register_geometry_commands(app, commands);
  helica::cli::register_scale_commands(app, commands);
  helica::cli::register_rft_commands(app, commands);
  helica::cli::register_study_commands(app, commands);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return commands.run_parsed();
  } catch (const helica::Error& e) {
    std::fprintf(stderr, "helica: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "helica: internal error: %s\n", e.what());
    return 3;
  }
}
