// Drives a DEM run from a setup: reuses or builds the bed, steps to the end time, and writes
// the time series, ParaView snapshots, periodic checkpoints and summary.json in the run folder.
#pragma once

#include <string>
#include <vector>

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

// The inputs that determine a settled bed, as canonical JSON of the resolved values: gravity,
// time step and rolling model, the grain and container materials and their interactions, the
// medium (shapes, size distributions, fractions), the container and [bed] (all but its file).
// Not in it: mesh bodies, vehicle, motor speeds, threads, force kernel, skin, output, duration
// (they do not change the bed, or change it by round-off only, as threads and kernel do).
nlohmann::json bed_inputs_json(const DemSetup& setup);
// Short hex digest of bed_inputs_json (FNV-1a 64 of its dump), for messages and metadata.
std::string bed_inputs_hash(const nlohmann::json& bed_inputs);
// The differences between two bed_inputs_json values, one "path: old -> new" line each (at most
// `limit` lines, then "... and N more"); empty when equal.
std::vector<std::string> bed_inputs_differences(const nlohmann::json& stored, const nlohmann::json& current,
                                                std::size_t limit = 8);

// Loads the bed checkpoint named by setup.bed.file into a fresh world, or builds, settles and
// saves it when the file does not exist (or rebuild is asked). Returns the bed report.
// A built bed stores bed_inputs_json(setup) and its hash in the checkpoint metadata; reusing a
// bed whose stored inputs differ from setup's throws helica::Error naming the file and the
// inputs that differ (use rebuild, or delete the file). A bed file from before this check (no
// stored inputs) is reused with a warning on stderr, since its inputs cannot be verified.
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
