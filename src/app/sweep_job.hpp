// `helica sweep`: one DEM run per speed of a mesh body on the one settled bed (SPEC S1 thrust
// stand: 30-105 RPM), each in its own folder, and the steady loads of all runs in sweep.csv.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/body_load_summary.hpp"
#include "app/run_options.hpp"
#include "dem/setup.hpp"

namespace helica {

struct SweepOptions {
  std::vector<double> rpm;  // empty: [sweep] rpm of the config
  std::string body;         // empty: [sweep] body, else the config's only mesh body
  RunOptions run;           // applied to every run; rebuild_bed only to the first
};

// One speed of the sweep: the run's status and the swept body's steady loads, or its error.
struct SweepRun {
  double rpm = 0;
  std::string folder;
  std::string status;      // the run's ("completed", "stopped", "failed")
  bool restarted = false;
  double wall_seconds = 0;
  std::optional<BodyLoadSummary> body;  // absent when the run failed or had no body summary
  double simulated_s = 0;               // since the motion started
  std::string error;
};

struct SweepResult {
  std::string config_path, config_hash;
  std::string body;         // the swept body
  std::string bed_file;
  std::string output;       // the sweep's folder, absolute
  std::vector<double> rpm;
  SteadyOptions steady_analysis;
  std::vector<SweepRun> runs;
  std::size_t failed_runs = 0;
};

// The columns of sweep.csv, in order. `steady` is 1 when thrust, vertical force, axis torque
// and power all passed the steady-state test, else 0. The rft_* columns are RFT's loads on the
// body at its start pose and speed (rft_beside_body; nan where RFT does not apply).
const std::vector<std::string>& sweep_columns();

// Folder of the run at `rpm` under the sweep folder: "rpm_<rpm>" ("rpm_30", "rpm_-45", "rpm_7.5").
std::string sweep_run_folder(double rpm);

// Runs the config once per speed into <output>/rpm_<rpm>/ (the run job with the body's rpm
// replaced), then writes <output>/sweep.csv and <output>/sweep.json (atomically, after every
// run, so a sweep cut short leaves the table of the runs done). Runs keep the config's bed
// file, so the bed is built at most once. A run that fails is recorded with its error and
// the sweep goes on.
SweepResult run_sweep(const DemSetup& setup, const SweepOptions& options);

nlohmann::json sweep_json(const SweepResult& sweep);  // sweep.json's content
std::string sweep_table(const SweepResult& sweep);    // sweep.csv's content

}  // namespace helica
