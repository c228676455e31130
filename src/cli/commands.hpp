// Registration of CLI subcommands. Each subsystem adds its subcommands to the app together
// with the action to run; main() runs the action of the parsed subcommand.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <functional>
#include <utility>
#include <vector>

#include "parallel/ranks.hpp"

namespace helica::cli {

// The exit status of `helica` (docs/app.md "Exit codes"): one per kind of outcome, so that a
// script or a Slurm job can tell a typo from a run that went unstable from a full disk.
enum ExitCode : int {
  kExitOk = 0,
  kExitBadInput = 2,     // a config, option or input file was refused (the message says where)
  kExitInternal = 3,     // a bug in Helica: please report it with the command and the config
  kExitSimulation = 4,   // a simulation failed (NaN, escape, deep overlap) or a bed did not settle
  kExitIo = 5,           // a file or folder could not be read, written or locked (the message names it)
  kExitInterrupted = 6,  // stopped by SIGTERM or SIGINT after writing a checkpoint: --restart continues
};

using Action = std::function<int()>;

// For path options: an empty path is refused instead of being read as "not given".
inline CLI::Validator non_empty_path() {
  return CLI::Validator([](std::string& s) { return s.empty() ? std::string("an empty path") : std::string(); },
                        "PATH");
}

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
                       "commands, `helica run`, `sweep`, `bed` and `bench` divide a run among ranks and `helica study` "
                       "shares its runs among them: start this one without mpirun/srun, and use --threads for the "
                       "cores of one node\n",
                       e.sub->get_name().c_str(), ranks().size());
        }
        return kExitBadInput;
      }
      if (const std::string bad = non_finite_number(*e.sub); !bad.empty()) {
        std::fprintf(stderr, "helica: error: %s: not a finite number\n", bad.c_str());
        return kExitBadInput;
      }
      return e.action();
    }
    return 1;
  }

 private:
  // CLI11 reads "nan" and "inf" as numbers and its range checks let NaN through; no option of
  // Helica means anything by them. Returns the first such option and value, or "".
  static std::string non_finite_number(const CLI::App& app) {
    for (const CLI::Option* opt : app.get_options()) {
      if (opt->get_type_name().find("FLOAT") == std::string::npos) continue;
      for (const std::string& v : opt->results()) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (end != v.c_str() && !std::isfinite(x)) return opt->get_name() + " " + v;
      }
    }
    for (const CLI::App* sub : app.get_subcommands()) {
      if (std::string bad = non_finite_number(*sub); !bad.empty()) return bad;
    }
    return {};
  }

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
