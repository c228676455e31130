// Registration of CLI subcommands. Each subsystem adds its subcommands to the app together
// with the action to run; main() runs the action of the parsed subcommand.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <utility>
#include <vector>

namespace helica::cli {

using Action = std::function<int()>;

// Owned by main(): pairs each subcommand with its action (options are bound to storage the
// action captures by shared_ptr, so nothing here is global).
class CommandSet {
 public:
  void add(CLI::App* sub, Action action) { entries_.emplace_back(sub, std::move(action)); }
  // Runs the action of the first parsed subcommand; returns its exit code.
  int run_parsed() const {
    for (const auto& [sub, action] : entries_) {
      if (sub->parsed()) return action();
    }
    return 1;
  }

 private:
  std::vector<std::pair<CLI::App*, Action>> entries_;
};

void register_dem_commands(CLI::App& app, CommandSet& commands);  // info, bed, run
void register_geometry_commands(CLI::App& app, CommandSet& commands);  // geometry
void register_scale_commands(CLI::App& app, CommandSet& commands);  // scale design|check|predict|compare
void register_rft_commands(CLI::App& app, CommandSet& commands);  // rft
void register_study_commands(CLI::App& app, CommandSet& commands);  // study (vehicle speeds x gravities)

}  // namespace helica::cli
