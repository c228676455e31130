// Entry point of the `helica` program: one binary, one subcommand per job.
// Each subsystem registers its subcommands; errors reach the user as one clear line.
#include <CLI/CLI.hpp>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdio>
#include <filesystem>
#include <new>
#include <cstdlib>
#include <memory>
#include <string>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "core/interrupt.hpp"

namespace {

// OpenMP threads that spin while they wait (libgomp's default) collapse a run to a fraction of
// one core's speed as soon as another job shares the cores (measured: 2.5 M instead of 7.6 M
// particle-steps/s on 2 threads); sleeping waits cost a few per cent on an idle machine. The
// policy is read when the OpenMP runtime loads, before main(), so the program restarts itself
// once with OMP_WAIT_POLICY=passive unless the user chose a policy.
void prefer_passive_openmp_waits(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  if (setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  execv("/proc/self/exe", argv);  // returns only on failure: then run as we are
}

// glibc's malloc raises its mmap threshold each time a large block is freed, after which the
// neighbour lists that every rebuild re-allocates come from the heap and leave holes that are
// never returned: a 200,000-grain bed then kept 725 B per grain resident where it used 456.
// A fixed threshold keeps large arrays in their own mappings, given back when freed.
void keep_large_arrays_mapped() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 * 1024);
#endif
}

// Under an MPI launcher each rank reports its own errors: the label says whose.
std::string rank_label(const helica::Ranks& ranks) {
  return ranks.size() > 1 ? " (rank " + std::to_string(ranks.rank()) + " of " + std::to_string(ranks.size()) + ")"
                          : std::string();
}

}  // namespace

int main(int argc, char** argv) {
  prefer_passive_openmp_waits(argv);
  keep_large_arrays_mapped();
  std::unique_ptr<helica::Ranks> started;
  try {
    started = std::make_unique<helica::Ranks>(&argc, &argv);
  } catch (const helica::Error& e) {
    std::fprintf(stderr, "helica: error: %s\n", e.what());
    return helica::cli::kExitBadInput;
  }
  const helica::Ranks& ranks = *started;
  CLI::App app{"Helica: screw-propelled and wheeled vehicles in granular media (DEM, RFT, scaling laws)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "helica 0.1.0");
  helica::cli::CommandSet commands(&ranks);
  helica::cli::register_dem_commands(app, commands);
  helica::cli::register_geometry_commands(app, commands);
  helica::cli::register_scale_commands(app, commands);
  helica::cli::register_rft_commands(app, commands);
  helica::cli::register_study_commands(app, commands);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end here too, with CLI11's 0; every refusal is bad input.
    return app.exit(e) == 0 ? helica::cli::kExitOk : helica::cli::kExitBadInput;
  }
  const std::string label = rank_label(ranks);
  helica::install_interrupt_handlers();
  try {
    return commands.run_parsed();
  } catch (const helica::Interrupted& e) {
    std::fprintf(stderr, "helica: interrupted%s: %s\n", label.c_str(), e.what());
    return helica::cli::kExitInterrupted;
  } catch (const helica::IoError& e) {
    std::fprintf(stderr, "helica: I/O error%s: %s\n", label.c_str(), e.what());
    return helica::cli::kExitIo;
  } catch (const helica::Error& e) {
    std::fprintf(stderr, "helica: error%s: %s\n", label.c_str(), e.what());
    return helica::cli::kExitBadInput;
  } catch (const helica::SimulationError& e) {
    std::fprintf(stderr, "helica: simulation failed%s: %s\n", label.c_str(), e.what());
    return helica::cli::kExitSimulation;
  } catch (const std::filesystem::filesystem_error& e) {
    // A path the readers and writers did not check first (they throw IoError for those).
    std::fprintf(stderr, "helica: I/O error%s: %s: %s\n", label.c_str(), e.path1().c_str(), e.code().message().c_str());
    return helica::cli::kExitIo;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "helica: out of memory%s: the run needs more memory than this machine gives it (the setup's "
                 "estimate was within the limit, so this is a bug: please report the config)\n",
                 label.c_str());
    return helica::cli::kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "helica: internal error%s: %s\n", label.c_str(), e.what());
    return helica::cli::kExitInternal;
  }
}
