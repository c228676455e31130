// Drives a DEM run from a setup: reuses or builds the bed, steps to the end time, and writes
// the time series, ParaView snapshots, periodic checkpoints and summary.json in the run folder.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "dem/bed.hpp"
#include "dem/cosim.hpp"
#include "dem/setup.hpp"
#include "dem/world.hpp"

namespace helica {

struct RunOptions {
  bool restart = false;       // continue from <output>/checkpoint.ckpt
  int threads_override = 0;   // > 0 replaces [simulation] threads
  double duration_override = -1;
  bool quiet = false;         // no progress lines
  bool rebuild_bed = false;   // ignore an existing bed file
  double stop_after = -1;     // > 0: stop after this much simulated time; --restart continues
};

// Loads the bed checkpoint named by setup.bed.file into a fresh world, or builds, settles and
// saves it when the file does not exist (or rebuild is asked). Returns the bed report.
BedReport prepare_bed(DemWorld& world, const DemSetup& setup, bool rebuild, bool quiet);

// Builds a world whose model is `setup.model` with the checkpoint's shapes and materials
// mapped onto it (materials by name), and the checkpoint's state.
// coupling_state (optional) receives the co-simulator's saved bytes.
DemWorld world_from_checkpoint(const DemSetup& setup, const std::string& path, nlohmann::json* metadata,
                               std::string* coupling_state = nullptr);

// The whole `helica run` job; returns the summary that was written to summary.json.
// With a co-simulator, the coupled mesh bodies (MeshBodySpec::coupled) move as it says.
nlohmann::json run_dem(const DemSetup& setup, const RunOptions& options, CoSimulator* cosim = nullptr);

// The whole `helica bed` job; writes bed.vtp and bed_summary.json next to the bed file.
nlohmann::json bed_job(const DemSetup& setup, const RunOptions& options);

nlohmann::json bed_report_json(const BedReport& r);
nlohmann::json time_step_json(const TimeStepReport& r);

}  // namespace helica
