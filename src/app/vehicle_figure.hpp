// Time-series figure of a co-simulated vehicle run (PNG and SVG): forward position and
// velocity, sinkage, pitch and roll, per-motor speed, torque and power against time, with the
// steady/averaging window of the vehicle's results shaded. Drawn by Debian's matplotlib through
// src/scaling/plot_vehicle.py, like the scaling figures (scaling/plot.hpp).
#pragma once

#include <string>
#include <vector>

#include "app/run_result.hpp"
#include "app/vehicle_result.hpp"

namespace helica {

// Writes PREFIX.json (what the script draws: series path, window, motors, summary lines) and
// runs plot_vehicle.py to make PREFIX.png and PREFIX.svg from the series file at `series_path`
// and the vehicle's results. Returns the two figure paths. Throws helica::Error when no python3
// with matplotlib is found (`python` non-empty: only that interpreter is tried), or when the
// script fails.
std::vector<std::string> write_vehicle_figure(const std::string& series_path, const VehicleResult& vehicle,
                                              const std::string& prefix, const std::string& title,
                                              const std::string& python = "");

// The figure of a finished run (<output>/vehicle_series.png and .svg), recorded in the run's
// vehicle results as `figures` or, when it could not be drawn (no matplotlib), `figure_note`;
// summary.json is written again with it. Never throws for a figure: returns "" when drawn, else
// why not (the caller warns). Does nothing (returns "") when the run has no vehicle results.
std::string add_vehicle_figure(RunResult& run, const std::string& title, const std::string& python = "");

}  // namespace helica
