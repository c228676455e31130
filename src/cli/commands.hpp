// Registration of CLI subcommands. Each subsystem adds its subcommands to the app together
// with the action to run; main() runs the action of the parsed subcommand.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <utility>
#include <vector>

#include "parallel/ranks.hpp"

namespace helica::cli {

using Action = std::function<int()>;

// Owned by main(): pairs each subcommand with its action (options are bound to storage the
// action captures by shared_ptr, so nothing here is global).
class CommandSet {
 public:
  // The processes the commands run on (main's; one rank without it: tests).
  explicit CommandSet(const Ranks* ranks = nullptr) : ranks_(ranks) {}
  const Ranks& ranks() const { return ranks_ ? *ranks_ : single_; }
  // shares_ranks: the action divides its work among the ranks; any other subcommand refuses to
  // start on more than one (each rank would run the whole job again, into the same files).
  void add(CLI::App* sub, Action action, bool shares_ranks = false) {
    entries_.push_back({sub, std::move(action), shares_ranks});
  }
  // Runs the action of the first parsed subcommand; returns its exit code.
  int run_parsed() const {
    for (const Entry& e : entries_) {
      if (!e.sub->parsed()) continue;
      if (ranks().size() > 1 && !e.shares_ranks) {
        if (ranks().root()) {
          std::fprintf(stderr,
                       "helica: error: `helica %s` runs as one process, and was started on %d MPI ranks. Of the "
                       "commands, `helica study` shares its runs among ranks (one run is not divided among them): "
                       "start this one without mpirun/srun, and use --threads for the cores of one node\n",
                       e.sub->get_name().c_str(), ranks().size());
        }
        return 2;
      }
      return e.action();
    }
    return 1;
  }

 private:
  struct Entry {
    CLI::App* sub;
    Action action;
    bool shares_ranks;
  };
  std::vector<Entry> entries_;
  const Ranks* ranks_ = nullptr;
  Ranks single_;
};

void register_dem_commands(CLI::App& app, CommandSet& commands);  // info, bed, run
void register_geometry_commands(CLI::App& app, CommandSet& commands);  // geometry
void register_scale_commands(CLI::App& app, CommandSet& commands);  // scale design|check|predict|compare
void register_rft_commands(CLI::App& app, CommandSet& commands);  // rft
void register_study_commands(CLI::App& app, CommandSet& commands);  // study (vehicle speeds x gravities)

}  // namespace helica::cli
