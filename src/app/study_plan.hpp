// A study as planned: the [study] table, its designs (vehicle configs), the gravities and speeds
// they run at, and each planned run's inputs (gravity, bed, motor speeds, output folder).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "app/run_options.hpp"
#include "dem/setup.hpp"
#include "mbd/vehicle_spec.hpp"
#include "scaling/law.hpp"

namespace helica {

class ConfigTable;

// [study] rpm are Earth speeds; gravities other than this one scale from it (SPEC S2).
inline constexpr double kStudyEarthGravity = 9.81;  // m/s^2, the "earth" preset

struct StudyGravity {
  std::string label;      // preset name ("earth", "moon"), or "g<value>" for a magnitude
  double magnitude = 0;   // m/s^2, > 0
};

// A [study] entry "moon" or 1.62 (or, from the command line, the text "moon" or "1.62").
// Throws helica::Error starting with `what` for unknown presets and magnitudes outside (0, 1000].
StudyGravity study_gravity(const std::variant<double, std::string>& value, const std::string& what);
StudyGravity study_gravity(const std::string& text, const std::string& what);

// [study] of a config.
struct StudySpec {
  std::vector<double> rpm;              // motor set-speed magnitudes at Earth gravity, rev/min
  std::vector<StudyGravity> gravities;  // default: the config's own gravity
  bool scale_speed_with_gravity = false;  // run at rpm sqrt(g / g_earth) (Earth 30 -> lunar 12.2)
  // Durations, the vehicle's steady window and averaging span, and motor ramp and start times
  // multiplied by sqrt(g_earth / g): every gravity covers the same dimensionless time t sqrt(g/L).
  bool scale_time_with_gravity = false;
  std::vector<std::string> designs;     // other vehicle configs, absolute paths
  // Each design runs at the speeds of its own [study] rpm (this config's for itself) instead of
  // this config's list: designs of different sizes run at their own listed speeds (S3, S4).
  bool per_design_rpm = false;
  // [[study.pairs]] base / companion (design names): the fixed-gravity law from the base's runs
  // against the companion's, per gravity, total and per motor (design_comparison.csv).
  struct Pair {
    std::string base, companion;
    std::string where;  // file:line of the entry, for messages
  };
  std::vector<Pair> pairs;
  // Runs per design, gravity and speed, each on its own bed: replicate r settles its beds with
  // [bed] seed + r (replicate 0 is the config's own bed). The comparisons use the replicates'
  // means and give their scatter (sd) and the errors' standard errors beside them.
  int replicates = 1;
  // The active region's convergence check (docs/mbd.md "Active region"): for each design and
  // gravity, its slowest speed again with [simulation] active_distance doubled and with it off
  // (0), compared with the run at the config's distance in active_check.csv.
  bool active_check = false;
};

// Reads [study]; every key is checked (errors name file, line and key). Relative design paths
// resolve against the config file that names them; `config_gravity` (m/s^2) is the default
// gravity list.
StudySpec read_study_spec(const ConfigTable& study, double config_gravity);

// One vehicle config as the study runs it.
struct StudyDesign {
  std::string name;    // the config file's stem; names the design's folder and table rows
  DemSetup setup;      // with the motors' bodies marked co-simulated
  CraftSpec vehicle;
  bool settle_speed_given = false;  // [bed] settle_speed is explicit (else it follows gravity)
  bool active_rest_speed_given = false;  // [simulation] active_rest_speed is explicit (same)
  scaling::VehicleKind law_kind = scaling::VehicleKind::wheel;  // screws: HGSL, else GSL
  std::string law_note;  // why the law was chosen when the motors' bodies are not all one kind
  std::vector<double> own_rpm;  // its own [study] rpm, read when the study has per_design_rpm
};

// Reads a vehicle config (its [study] is not read); errors when it has no [vehicle] motors.
StudyDesign load_study_design(const std::string& config_path);

struct Study {
  std::string config_path, config_hash;
  std::string output;              // root folder of the study, absolute
  StudySpec spec;
  std::vector<StudyDesign> designs;  // the config itself first, then [study] designs
};

// The config, its [study] (required) and its designs. output_override replaces the config's
// [output] directory as the study's root (beds stay where each design's config puts them).
Study load_study(const std::string& config_path, const std::string& output_override = "");

struct StudyOptions {
  std::vector<double> rpm;                // non-empty: replaces [study] rpm
  std::vector<StudyGravity> gravities;    // non-empty: replaces [study] gravity
  // For every run. duration_override is the Earth duration (scaled like the config's when time
  // scales with gravity); rebuild_bed rebuilds each bed file once, before its first run;
  // restart continues each run that has a checkpoint in its folder.
  RunOptions run;
  // Each run's time-series figure (vehicle_series.png/.svg in its folder; matplotlib, about a
  // second or two per run).
  bool run_figures = true;
  int replicates = 0;  // > 0: replaces [study] replicates
  bool active_check = false;  // true: the active-region check even without [study] active_check
  std::vector<std::size_t> points;  // non-empty: only these runs of the plan (indices)
  bool merge = false;               // no runs: the points' results from their folders
  bool write_tables = true;         // false: a worker's share, assembled elsewhere
  bool beds_ready = false;          // true: the beds were made before (prepare_study_beds)
  std::map<std::string, std::string> failed_beds;  // with beds_ready: bed file -> why it could not be made
};

// One run of the study.
struct StudyRun {
  std::size_t design = 0, gravity = 0;  // into Study::designs and the gravity list used
  double earth_rpm = 0;                 // the [study] rpm it comes from
  double rpm = 0;                       // set-speed magnitude it runs at, rev/min
  double duration = 0;                  // simulated seconds
  double time_factor = 1;               // sqrt(g_earth / g) when time scales, else 1
  std::string folder;                   // <output>/<design>/<gravity>/rpm_<rpm>
  std::string bed_file;                 // settled under this gravity
  std::size_t replicate = 0;            // 0 .. replicates - 1
  std::uint64_t bed_seed = 0;           // [bed] seed of its bed: the config's + replicate
  // A run of the active-region check: active_distance it runs with (m; < 0: the config's) and
  // "2d" or "0" (empty for the study's own runs, the only ones its tables and laws use).
  double active_distance = -1;
  std::string active_variant;
};
struct StudyPlan {
  std::vector<double> rpm;                      // the config's own Earth speeds
  std::vector<std::vector<double>> design_rpm;  // each design's Earth speeds (all `rpm` unless per_design_rpm)
  std::vector<StudyGravity> gravities;
  std::size_t replicates = 1;
  // Replicate by replicate (a study cut short has whole replicates), then design by design,
  // gravity by gravity, speed by speed.
  std::vector<StudyRun> runs;
};
// Throws helica::Error for an empty or invalid speed or gravity list (duplicates, speeds <= 0).
StudyPlan plan_study(const Study& study, const StudyOptions& options);

// The bed file of `design` under `gravity`: the config's own when that is the config's
// gravity, else "<stem>_<label><ext>" beside it; a bed seed other than the config's adds
// "_seed<seed>" to the stem (replicates).
std::string study_bed_file(const StudyDesign& design, const StudyGravity& gravity);
std::string study_bed_file(const StudyDesign& design, const StudyGravity& gravity, std::uint64_t bed_seed);

// The setup and vehicle of one planned run: gravity (along the config's direction), bed file
// and settling, motor speeds (each keeping its config sign), output folder, time scaling.
struct StudyRunInputs {
  DemSetup setup;
  CraftSpec vehicle;
};
StudyRunInputs study_run_inputs(const StudyDesign& design, const StudyGravity& gravity, const StudyRun& run);

// Whether two gravity magnitudes are the same preset (to 1e-9 relative).
bool same_study_gravity(double a, double b);

}  // namespace helica
