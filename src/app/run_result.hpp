// What one `helica run` produced, as a typed value: status, time span, timings, the final
// statistics, the bed, the steady loads of every mesh body, the vehicle's results, and the
// whole time series; summary.json is written from it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/steady_state.hpp"
#include "app/body_load_summary.hpp"
#include "app/series_record.hpp"
#include "app/vehicle_result.hpp"
#include "dem/bed.hpp"
#include "dem/setup.hpp"

namespace helica {

enum class RunStatus { completed, stopped, interrupted, failed };  // interrupted: SIGTERM / SIGINT
const char* run_status_name(RunStatus s);  // "completed", "stopped", "failed"

// Where the loop's time went (wall-clock; not results: the same inputs give other timings).
struct RunTiming {
  double wall_seconds = 0, loop_seconds = 0;
  double steps_per_second = 0, particle_steps_per_second = 0;
  double force_seconds = 0, drift_seconds = 0, finish_seconds = 0, rebuild_seconds = 0;
  std::int64_t neighbour_builds = 0, mesh_only_rebuilds = 0, carried_pair_rows = 0;
};

struct RunResult {
  std::string config_path, config_hash;
  std::string output_directory;  // absolute
  bool restarted = false;
  RunStatus status = RunStatus::completed;
  int threads = 1;
  TimeStepReport time_step;
  std::size_t grains = 0, spheres = 0, walls = 0;
  double start_time = 0, end_time = 0, target_end_time = 0;  // simulated, s
  std::int64_t steps = 0;                                     // by this invocation
  RunTiming timing;
  DemStats final_stats;             // at the end time
  std::int64_t neighbour_builds = 0;  // since the bed
  std::string series_path, particles_path, checkpoint_path;
  std::optional<BedReport> bed;     // the bed this run started on (not on a restart)
  double bed_surface_z = 0;         // the settled bed's mean surface height, m (NaN when unknown)
  std::string end_reason;           // non-empty: the run ended at the end of its bed, complete
  std::string error;                // status failed: why
  double last_good_checkpoint_time = 0;
  // The mesh bodies' steady loads (empty without bodies), or why they could not be summarised.
  bool has_bodies = false;
  std::vector<BodyLoadSummary> bodies;
  std::string bodies_error;
  SteadyOptions steady_analysis;
  // A co-simulated vehicle's results, or why there are none (has_vehicle: the run had one).
  bool has_vehicle = false;
  std::optional<VehicleResult> vehicle;
  std::string vehicle_error;
  SeriesRecord series;              // every row of series.csv, restarts included

  const BodyLoadSummary* body(const std::string& name) const;  // null when absent
};

// summary.json's content.
nlohmann::json run_summary_json(const RunResult& r);
// <output_directory>/summary.json, atomically.
void write_run_summary(const RunResult& r);

}  // namespace helica
