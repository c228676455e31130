// `helica sweep`: one DEM run per speed of a mesh body on the one settled bed (SPEC S1 thrust
// stand: 30-105 RPM), each in its own folder, and the steady loads of all runs in sweep.csv.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dem/runner.hpp"
#include "dem/setup.hpp"

namespace helica {

struct SweepOptions {
  std::vector<double> rpm;  // empty: [sweep] rpm of the config
  std::string body;         // empty: [sweep] body, else the config's only mesh body
  RunOptions run;           // applied to every run; rebuild_bed only to the first
};

// The columns of sweep.csv, in order. `steady` is 1 when thrust, vertical force, axis torque
// and power all passed the steady-state test, else 0. The rft_* columns are RFT's loads on the
// body at its start pose and speed (rft_beside_body; nan where RFT does not apply).
const std::vector<std::string>& sweep_columns();

// Folder of the run at `rpm` under the sweep folder: "rpm_<rpm>" ("rpm_30", "rpm_-45", "rpm_7.5").
std::string sweep_run_folder(double rpm);

// Runs the config once per speed into <output>/rpm_<rpm>/ (run_dem with the body's rpm
// replaced), then writes <output>/sweep.csv and <output>/sweep.json (atomically, after every
// run, so a sweep cut short leaves the table of the runs done). Runs keep the config's bed
// file, so the bed is built at most once. A run that fails is recorded with its error and
// the sweep goes on; returns sweep.json's content.
nlohmann::json run_sweep(const DemSetup& setup, const SweepOptions& options);

}  // namespace helica
