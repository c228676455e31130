// Time-series figure of a co-simulated vehicle run (PNG and SVG): forward position and
// velocity, sinkage, pitch and roll, per-motor speed, torque and power against time, with the
// steady/averaging window of the vehicle summary shaded. Drawn by Debian's matplotlib through
// src/scaling/plot_vehicle.py, like the scaling figures (scaling/plot.hpp).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace helica {

// Writes PREFIX.json (what the script draws: series path, window, motors, summary lines) and
// runs plot_vehicle.py to make PREFIX.png and PREFIX.svg from `series_path` and the vehicle
// summary (vehicle_summary's JSON). Returns the two figure paths. Throws helica::Error when no
// python3 with matplotlib is found (`python` non-empty: only that interpreter is tried), when
// the summary is an error, or when the script fails.
std::vector<std::string> write_vehicle_figure(const std::string& series_path, const nlohmann::json& vehicle,
                                              const std::string& prefix, const std::string& title,
                                              const std::string& python = "");

// The figure of a finished run in `run_dir` (<run_dir>/vehicle_series.png and .svg, from its
// series.csv and summary["vehicle"]), recorded in summary["vehicle"] as "figures" or, when it
// could not be drawn (no matplotlib), as "figure_note"; <run_dir>/summary.json is rewritten with
// it. Never throws for a figure: returns "" when drawn, else why not (the caller warns). Does
// nothing (returns "") when the summary has no vehicle result.
std::string add_vehicle_figure(nlohmann::json& summary, const std::string& run_dir, const std::string& title,
                               const std::string& python = "");

}  // namespace helica
