// `helica study`: a [vehicle] config (and other designs) run over motor speeds x gravities, one
// MBD-DEM run each on a bed settled once per gravity, with the gravity-variant scaling law beside.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/runner.hpp"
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
// resolve against `config_dir`; `config_gravity` (m/s^2) is the default gravity list.
StudySpec read_study_spec(const ConfigTable& study, const std::string& config_dir, double config_gravity);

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

// Columns of study.csv when the designs have at most `motors` motors: design, gravity,
// gravity_m_s2, earth_rpm, rpm, status, velocity_m_s, no_slip_velocity_m_s, slip,
// lateral_velocity_m_s, sinkage_m, power_W, motor<i>_power_W, motor<i>_torque_N_m, steady,
// simulated_s, wall_s, replicate, bed_seed, the RFT columns, ended_at_bed_end,
// motor_saturated_fraction, driven_s.
std::vector<std::string> study_columns(std::size_t motors);
const std::vector<std::string>& scaling_comparison_columns();

// One finished run as the scaling comparison sees it.
struct StudyPoint {
  std::string design;
  std::string gravity_label;
  double gravity = 0;      // m/s^2
  double rpm = 0;          // set-speed magnitude, rev/min
  double power_W = 0;      // total motor power
  double velocity_m_s = 0;
  bool steady = false;
  std::vector<double> motor_power_W;  // per motor, [[vehicle.motors]] order
  std::size_t replicate = 0;          // bed replicate (StudyRun::replicate)
};
// Per design: the law of its kind with size and mass unchanged and the gravity scalar
// g / g_earth (HGSL c, GSL q), applied to the linear fits of its Earth runs against speed at
// `earth_rpm`, beside the fits of its runs at each other gravity at the law's speeds
// (scaling::compare). With fewer than two speeds at a gravity, each Earth run against the run
// at the speed the law prescribes (within 2 %; scaling::compare_matched; "method": "matched
// runs"). Where the prerequisites are missing (no Earth runs, no matching run) the entry says so
// in "note" instead of failing.
// Returns {"entries": [one per design and non-Earth gravity, with "rows" or a "note"],
// "notes": [why nothing is compared, when no gravity or no Earth gravity allows it]}.
// `design_rpm`, when given, holds each design's own Earth speeds (in `designs` order) in place
// of `earth_rpm`.
// Points of several replicates (bed seeds) are compared as the means over the replicates of
// each design, gravity and speed; then each replicate is compared on its own, and every row of
// the means' comparison gets "replicates" (how many replicate comparisons gave that row) and
// the scatter between them: <value>_sd for the Earth, predicted and simulated power and velocity
// and the errors (sample sd), and power_error_sem / velocity_error_sem = error sd / sqrt(n),
// the standard error of the means' error.
nlohmann::json study_scaling_comparison(const std::vector<StudyPoint>& points, const std::vector<double>& earth_rpm,
                                        const std::vector<StudyGravity>& gravities,
                                        const std::vector<std::pair<std::string, scaling::VehicleKind>>& designs,
                                        const std::vector<std::vector<double>>& design_rpm = {});

// What the design-to-design comparison needs of a design.
struct StudyPairDesign {
  std::string name;
  scaling::VehicleKind kind = scaling::VehicleKind::wheel;
  double length = 0;  // characteristic length of its first motor's body: wheel rim radius, screw pitch, m
  double mass = 0;    // craft mass, kg
  std::vector<double> earth_rpm;    // its speeds (the base's are where the law is evaluated)
  std::vector<std::string> motors;  // motor bodies, [[vehicle.motors]] order
};
// For each pair and gravity: the fixed-gravity law of the base's kind (GSL r, s or HGSL a, b;
// size = companion / base characteristic length, mass = craft mass ratio) applied to the linear
// fits of the base's runs at its speeds, beside the companion's fits at the law's speeds
// (scaling::compare), for the total power and velocity and for each motor's power (motor i
// against motor i). Rows give the simulated ratio companion / base, the law's ratio and the
// error (ratio - law ratio) / law ratio. With fewer than two speeds of either design, run against
// run at the law's speed (within 2 %, "method": "matched runs"). Pairs that cannot be compared
// (kinds differ, no runs, no matching run) get a "note". Returns {"entries": [...]}.
// Replicates as in study_scaling_comparison (sd of base, companion, ratio and error values).
nlohmann::json study_design_comparison(const std::vector<StudyPoint>& points, const std::vector<StudyGravity>& gravities,
                                       const std::vector<StudyPairDesign>& designs,
                                       const std::vector<StudySpec::Pair>& pairs);
const std::vector<std::string>& design_comparison_columns();
// The study's designs as the pair comparison sees them (speeds from the plan), and the
// fixed-gravity law between two of them (GSL r, s or HGSL a, b from length and mass ratios).
std::vector<StudyPairDesign> study_pair_designs(const Study& study, const StudyPlan& plan);
scaling::LawFactors study_pair_law(const StudyPairDesign& base, const StudyPairDesign& companion);

// study.json's finished runs as the comparisons take them (the active-region check's left out).
std::vector<StudyPoint> study_points(const nlohmann::json& runs);

// The active-region check from study.json's runs: per design and gravity, the runs at 2d and 0
// against the run at d (same speed, replicate 0): velocity and power changes relative to the
// d run's, sinkage change in m. Returns {"entries": [...]}, empty without check runs.
nlohmann::json study_active_check(const nlohmann::json& runs);
const std::vector<std::string>& active_check_columns();

// Runs the plan into <output>, writing study.csv, study.json and scaling_comparison.csv
// (atomically, after every run, so a study cut short keeps the table of the runs done). A run
// that fails is recorded with its error and the study goes on; returns study.json's content
// ("failed_runs" counts them).
nlohmann::json run_study(const Study& study, const StudyOptions& options);

}  // namespace helica
