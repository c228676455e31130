// Settled beds as jobs see them: built once and saved with the inputs that made them, reused by
// every run whose inputs match (or refused naming what changed), and the `helica bed` job.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/run_options.hpp"
#include "dem/bed.hpp"
#include "dem/setup.hpp"
#include "dem/world.hpp"

namespace helica {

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
// Held under a lock on `<bed file>.lock`, so that concurrent processes build a bed once.
// With `ranks` (a collective) every rank returns the same report; a bed to build is settled as
// one system divided among them (docs/cluster.md), saved by rank 0 and left in every rank's
// `world`, and a bed reused is read by rank 0 alone (the others' `world` stays empty).
BedReport prepare_bed(DemWorld& world, const DemSetup& setup, bool rebuild, bool quiet, const Ranks* ranks = nullptr);

// Builds a world whose model is `setup.model` with the checkpoint's shapes and materials
// mapped onto it (materials by name), and the checkpoint's state.
// coupling_state (optional) receives the co-simulator's saved bytes, job_state the job's.
DemWorld world_from_checkpoint(const DemSetup& setup, const std::string& path, nlohmann::json* metadata,
                               std::string* coupling_state = nullptr, std::string* job_state = nullptr);

// The names of a model's materials, in index order (what a checkpoint stores).
std::vector<std::string> material_names(const DemModel& m);
// A ParaView frame of the grains: spheres with velocity, speed, body id and material.
void write_particles(const std::string& path, const DemWorld& world);
void write_particles(const std::string& path, const DemState& state);

struct BedJobResult {
  std::string config_path, config_hash;
  std::string bed_file;
  int threads = 1;
  int ranks = 1;  // MPI ranks the bed was settled on
  TimeStepReport time_step;
  BedReport bed;
  std::size_t spheres = 0;
  double wall_seconds = 0;
};

// The whole `helica bed` job: builds the bed again, writes bed.vtp and bed_summary.json next to
// the bed file (from the returned result).
BedJobResult bed_job(const DemSetup& setup, const RunOptions& options);

nlohmann::json bed_job_json(const BedJobResult& r);
nlohmann::json bed_report_json(const BedReport& r);
BedReport bed_report_from_json(const nlohmann::json& j);  // back (a result passed between processes)
nlohmann::json time_step_json(const TimeStepReport& r);

}  // namespace helica
