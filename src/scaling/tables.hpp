// Reading the scaling inputs that come as CSV: design tables (the format of the spec's
// screws.csv and wheels.csv) and measured or simulated runs (design, speed, power, velocity).
#pragma once

#include <string>
#include <vector>

#include "scaling/design.hpp"

namespace helica::scaling {

// A parsed CSV file: '#' lines and blank lines are skipped, the first other line is the header.
struct CsvFile {
  std::string path;
  std::vector<std::string> header;
  struct Row {
    int line = 0;
    std::vector<std::string> cells;
  };
  std::vector<Row> rows;
  int column(const std::string& name) const;  // -1 when absent
  // Throws helica::Error naming the file, the missing column and the columns present.
  int require_column(const std::string& name) const;
};
CsvFile read_csv(const std::string& path);
CsvFile parse_csv(const std::string& text, const std::string& path);

// Design table. The kind follows from the columns: `pitch` (screws: name, pitch, outer_radius,
// inner_radius, length, blades, craft_mass_kg, rpm_list) or `diameter` (wheels: name, diameter,
// craft_mass_kg, width, grouser_height, rpm_list); lengths in metres, masses in kg, speeds in
// rev/min separated by ';'. A row with several masses ("1.46;2.19") gives one design per mass,
// named "NAME@MASSkg". Blank optional cells mean "not given". Gravity is Earth's unless given.
std::vector<Design> read_design_table(const std::string& path, double gravity = 9.81);
std::vector<Design> parse_design_table(const std::string& text, const std::string& path, double gravity = 9.81);

// The designs of a table whose name is `name` or starts with "name@" (mass variants), in order.
// Throws helica::Error naming the table and the names it has when there is none.
std::vector<Design> find_designs(const std::vector<Design>& table, const std::string& name,
                                 const std::string& table_path);

// One measured or simulated run. Power in W, velocity in m/s (NaN when not given).
struct Run {
  std::string design;
  double omega = 0.0;  // rad/s
  double power = 0.0;
  double velocity = 0.0;
  std::string motor;  // optional motor label ("leading", "trailing"); "" when not given
  std::string where;  // "file:line"
};

// Runs CSV with columns design, rpm (or omega_rad_s), power_W and optionally velocity_m_s and
// motor (a label: runs are then compared motor by motor); the columns note and source are
// allowed and ignored. Unknown columns are rejected.
// A path ending in .json is read as simulation summaries instead (parse_run_summaries).
std::vector<Run> read_runs(const std::string& path);
std::vector<Run> parse_runs(const std::string& text, const std::string& path);

// Unit slips in the runs of one design: a power or velocity more than 30 times the median of
// the design's other runs of the same motor (a value in mW among W, say), one warning each.
std::vector<std::string> run_plausibility_warnings(const std::vector<Run>& runs);

// Simulation summaries: one JSON object, or an array of them, each with "design", "rpm" (or
// "omega_rad_s"), the power as "power_W" or a steady-state object "power" with "mean_W"
// (analysis/steady_json.hpp), and optionally the velocity as "velocity_m_s" or "velocity" with
// "mean_m_s". A steady-state object with "steady": false is rejected.
std::vector<Run> parse_run_summaries(const std::string& text, const std::string& path);

// Runs of one design; throws helica::Error listing the designs present when there is none.
std::vector<Run> runs_of(const std::vector<Run>& runs, const std::string& design, const std::string& source);
// The motor labels of the runs in order of first appearance ({""} when none is labelled), and
// the runs of one label.
std::vector<std::string> motors_of(const std::vector<Run>& runs);
std::vector<Run> runs_of_motor(const std::vector<Run>& runs, const std::string& motor);

}  // namespace helica::scaling
