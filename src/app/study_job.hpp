// `helica study`: a [vehicle] config (and other designs) run over motor speeds x gravities, one
// MBD-DEM run each on a bed settled once per gravity, with the gravity-variant scaling law beside.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/study_comparison.hpp"
#include "app/study_plan.hpp"
#include "app/vehicle_result.hpp"
#include "dem/bed.hpp"

namespace helica {

// One run of the study as planned, and what it gave.
struct StudyRunResult {
  std::string design, gravity;  // the design's name, the gravity's label
  double gravity_m_s2 = 0, earth_rpm = 0, rpm = 0, duration = 0, time_factor = 1;
  std::string folder, bed_file;
  std::size_t replicate = 0;
  std::uint64_t bed_seed = 0;
  std::string active_check;    // "2d" or "0" for a run of the active-region check, else empty
  double active_distance = 0;  // m, the active_distance it ran with
  std::vector<double> motor_rpm;  // the motors' set speeds (signed), once its inputs were made
  // The run returned (it may still have no vehicle results: status failed, error says why).
  bool ran = false;
  bool restarted = false;
  double wall_seconds = 0;
  double simulated_s = 0;   // since the motors' bodies started moving
  double driven_s = 0;      // since the last motor started
  std::int64_t frozen_grains = 0;
  std::optional<BedReport> bed;
  bool ok = false;          // finished with vehicle results
  std::optional<VehicleResult> vehicle;
  std::string end_reason;   // it ended at the end of its bed, complete
  std::string error;
};

struct StudyDesignSummary {
  std::string name, config, config_hash;
  double craft_mass = 0;
  std::vector<std::string> motors;
  std::string law, law_note;
  std::vector<std::pair<std::string, std::string>> bed_files;  // gravity label, replicate 0's bed
  std::vector<std::uint64_t> bed_seeds;
  std::vector<double> earth_rpm;
};

struct StudyResult {
  std::string config_path, config_hash;
  std::string output;  // absolute
  std::vector<double> earth_rpm;
  bool per_design_rpm = false;
  std::size_t replicates = 1;
  std::vector<StudyGravity> gravities;
  bool scale_speed_with_gravity = false, scale_time_with_gravity = false;
  std::vector<StudyDesignSummary> designs;
  std::size_t motors = 0;  // the most motors of any design (study.csv's motor columns)
  bool has_pairs = false, has_active_check = false;
  std::vector<StudyRunResult> runs;
  std::size_t failed_runs = 0;
  // The comparisons (study_comparison.hpp), as their tables are written from them.
  nlohmann::json scaling_comparison, design_comparison, active_check;
  std::vector<std::string> plots;
  std::string plot_note;  // why a figure could not be drawn
  bool plots_done = false;  // the figures were drawn (the study is complete)
  std::string table() const;              // <output>/study.csv
  std::string comparison_table() const;   // <output>/scaling_comparison.csv
};

// Columns of study.csv when the designs have at most `motors` motors: design, gravity,
// gravity_m_s2, earth_rpm, rpm, status, velocity_m_s, no_slip_velocity_m_s, slip,
// lateral_velocity_m_s, sinkage_m, power_W, motor<i>_power_W, motor<i>_torque_N_m, steady,
// simulated_s, wall_s, replicate, bed_seed, the RFT columns, ended_at_bed_end,
// motor_saturated_fraction, driven_s.
std::vector<std::string> study_columns(std::size_t motors);

// The finished runs as the comparisons take them (the active-region check's left out).
std::vector<StudyPoint> study_points(const std::vector<StudyRunResult>& runs);

// The active-region check: per design and gravity, the runs at 2d and 0 against the run at d
// (same speed, replicate 0): velocity and power changes relative to the d run's, sinkage change
// in m. Returns {"entries": [...]}, empty without check runs.
nlohmann::json study_active_check(const std::vector<StudyRunResult>& runs);

// Each run's result beside its outputs (<run folder>/study_point.json), for a later --merge.
inline constexpr const char* kStudyPointFile = "study_point.json";

// Runs the plan into <output>, writing study.csv, study.json and scaling_comparison.csv
// (atomically, after every run, so a study cut short keeps the table of the runs done). The
// beds come first (prepare_study_beds, unless options.beds_ready), so every run starts from a
// bed file it reuses, whichever process made it. A run that fails is recorded with its error
// and the study goes on (failed_runs counts them).
// With options.points only those runs (plan indices) run and the tables hold only them; with
// options.merge nothing runs: each point's result comes from the study_point.json of its folder
// (missing: failed, "not run"); without options.write_tables no table or figure is written
// (the result is handed to the process that assembles the study).
StudyResult run_study(const Study& study, const StudyOptions& options);

// The study's tables, comparisons and figures from every run's result (in plan order), as the
// process that gathered them writes them.
StudyResult assemble_study(const Study& study, const StudyOptions& options, std::vector<StudyRunResult> runs);

// The plan indices rank `rank` of `ranks` runs, in plan order. A run's cost is taken as its
// simulated duration (one bed size and time step per gravity: steps in proportion; a lunar run
// with time scaling is 2.46 Earth runs): longest first, each run goes to the least loaded rank
// (the lowest on a tie), which every rank computes alike.
std::vector<std::size_t> study_points_of_rank(const StudyPlan& plan, int rank, int ranks);

// Every bed the given runs use (plan indices; empty: all), each made (or checked for reuse)
// once: bed k of their distinct bed files by the rank with k % ranks == rank, before any run
// starts (so that no two ranks build one bed, and --rebuild-bed rebuilds each once). Separate
// processes that need one bed at once take turns on its lock (prepare_bed). With
// options.run.ranks (a group of several ranks, all calling this with the same `rank`), each bed
// is settled as one system divided among the group. Returns the beds this rank could not make,
// file -> why (their runs are recorded as failed, the study goes on).
std::map<std::string, std::string> prepare_study_beds(const Study& study, const StudyOptions& options,
                                                      const std::vector<std::size_t>& points, int rank, int ranks);

nlohmann::json study_json(const StudyResult& r);      // study.json's content
nlohmann::json study_run_json(const StudyRunResult& r);
// Back from study_run_json: how one process hands a finished run to the one that writes the
// study's tables (MPI ranks; `study --point` tasks through <run folder>/study_point.json).
StudyRunResult study_run_from_json(const nlohmann::json& j);
std::string study_table(const StudyResult& r);        // study.csv's content

}  // namespace helica
