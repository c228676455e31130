// The comparisons a study makes between its runs: the gravity-variant scaling law from the Earth
// runs against the runs at other gravities, the fixed-gravity law between design pairs, and
// their tables (scaling_comparison.csv, design_comparison.csv).
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/study_plan.hpp"
#include "scaling/law.hpp"

namespace helica {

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

// The CSV tables of the comparisons above (scaling_comparison.csv, design_comparison.csv) and of
// the active-region check (active_check.csv).
std::string comparison_table(const nlohmann::json& comparison);
std::string design_comparison_table(const nlohmann::json& comparison);
std::string active_check_table(const nlohmann::json& check);
const std::vector<std::string>& active_check_columns();

}  // namespace helica
