// `helica study`: a vehicle config over speeds x gravities (x designs), one MBD-DEM run each,
// study.csv / study.json and the gravity-variant scaling law side by side (app/study_job.hpp).
#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "app/study_job.hpp"

namespace helica::cli {

namespace {

struct StudyArgs {
  std::string config;
  std::string output;
  std::vector<double> rpm;
  std::vector<std::string> gravity;
  int threads = 0;
  double duration = -1;
  bool restart = false;
  bool rebuild_bed = false;
  bool quiet = false;
  bool dry_run = false;
  bool no_run_figures = false;
  int replicates = 0;
  bool active_check = false;
};

double number_or_nan(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

// An error with its standard error over replicates ("+4.1 +- 2.0%"), or alone.
std::string error_cell(const nlohmann::json& row, const char* key) {
  const double e = number_or_nan(row, key);
  const std::string sem_key = std::string(key) + "_sem";
  if (row.contains(sem_key)) return fmt::format("{:+.1f} +- {:.1f}%", 100 * e, 100 * row[sem_key].get<double>());
  return fmt::format("{:+.1f}%", 100 * e);
}

void print_plan(const Study& study, const StudyPlan& plan) {
  fmt::print("study {} -> {}\n", study.config_path, study.output);
  fmt::print("  speeds at Earth gravity: {} rpm; {}scaled with sqrt(g / {:g}); times {}scaled with sqrt({:g} / g)\n",
             fmt::join(plan.rpm, ", "), study.spec.scale_speed_with_gravity ? "" : "not ", kStudyEarthGravity,
             study.spec.scale_time_with_gravity ? "" : "not ", kStudyEarthGravity);
  for (std::size_t i = 0; i < study.designs.size(); ++i) {
    const StudyDesign& d = study.designs[i];
    fmt::print("  design {} ({}, {} motor(s), craft {:.4g} kg, law {}){}\n", d.name, d.setup.config_path,
               d.vehicle.motors.size(), d.vehicle.craft_mass(),
               d.law_kind == scaling::VehicleKind::screw ? "HGSL" : "GSL", d.law_note.empty() ? "" : ": " + d.law_note);
    if (study.spec.per_design_rpm) fmt::print("    its own speeds: {} rpm\n", fmt::join(plan.design_rpm[i], ", "));
    for (const auto& g : plan.gravities) fmt::print("    bed at {:<8} {}\n", g.label, study_bed_file(d, g));
  }
  const auto designs = study_pair_designs(study, plan);
  for (const auto& pair : study.spec.pairs) {
    const auto find = [&](const std::string& n) {
      return *std::find_if(designs.begin(), designs.end(), [&](const StudyPairDesign& d) { return d.name == n; });
    };
    const StudyPairDesign b = find(pair.base), c = find(pair.companion);
    if (b.kind != c.kind || !(b.length > 0) || !(c.length > 0)) {
      fmt::print("  pair {} -> {}: not comparable (different kinds of vehicle)\n", pair.base, pair.companion);
      continue;
    }
    const scaling::LawFactors f = study_pair_law(b, c);
    fmt::print("  pair {} -> {}: fixed-gravity {} with size x{:.4g}, mass x{:.4g}: speed x{:.4g}, power x{:.4g}, "
               "velocity x{:.4g}\n",
               pair.base, pair.companion, b.kind == scaling::VehicleKind::screw ? "HGSL" : "GSL", c.length / b.length,
               c.mass / b.mass, f.speed, f.power, f.velocity);
  }
  std::size_t width = 6;
  for (const auto& d : study.designs) width = std::max(width, d.name.size());
  if (plan.replicates > 1) {
    fmt::print("  {} replicates: each on beds settled with [bed] seed + 0 .. {}\n", plan.replicates,
               plan.replicates - 1);
  }
  fmt::print("  {:<{}} {:<8} {:>9} {:>9} {:>10} {:>9}  {}\n", "design", width, "gravity", "earth rpm", "rpm",
             "duration s", "bed seed", "folder");
  for (const auto& r : plan.runs) {
    fmt::print("  {:<{}} {:<8} {:>9.4g} {:>9.4g} {:>10.4g} {:>9}  {}\n", study.designs[r.design].name, width,
               plan.gravities[r.gravity].label, r.earth_rpm, r.rpm, r.duration, r.bed_seed, r.folder);
    if (plan.replicates > 1) fmt::print("  {:<{}} {:<8} bed {}\n", "", width, "", r.bed_file);
    if (!r.active_variant.empty()) {
      fmt::print("  {:<{}} {:<8} active-region check: active_distance {:g} m (the config's x {})\n", "", width, "",
                 r.active_distance, r.active_variant == "2d" ? "2" : "0");
    }
  }
}

// A comparison entry's note ("not compared: ..."), when it has one.
bool print_note(const nlohmann::json& entry) {
  if (!entry.contains("note")) return false;
  fmt::print("    {}\n", entry["note"].get<std::string>());
  return true;
}

void print_results(const StudyResult& result) {
  fmt::print("study {} -> {}\n", result.config_path, result.table());
  fmt::print("  {:<14} {:<7} {:>8} {:>11} {:>10} {:>7} {:>10} {:>10} {:>10} {:>7} {:>8} {:>5}\n", "design", "gravity",
             "rpm", "velocity", "no-slip", "slip", "lateral", "sinkage m", "power W", "steady", "wall s", "seed");
  const double nan = std::nan("");
  for (const StudyRunResult& run : result.runs) {
    if (!run.active_check.empty()) continue;  // printed with the check below
    if (!run.ok) {
      fmt::print("  {:<14} {:<7} {:>8.4g} failed: {}\n", run.design, run.gravity, run.rpm, run.error);
      continue;
    }
    const VehicleResult& v = *run.vehicle;
    fmt::print("  {:<14} {:<7} {:>8.4g} {:>11.4g} {:>10.4g} {:>7.3g} {:>10.3g} {:>10.4g} {:>10.4g} {:>7} {:>8.1f} "
               "{:>5}\n",
               run.design, run.gravity, run.rpm, v.velocity, v.no_slip_velocity.value_or(nan), v.slip.value_or(nan),
               v.lateral_velocity, v.sinkage, v.total_power, v.steady ? "yes" : "NO", run.wall_seconds, run.bed_seed);
    if (!run.end_reason.empty()) fmt::print("    ended after {:.3g} s: {}\n", run.simulated_s, run.end_reason);
    if (v.motor_saturated_fraction > 0) {
      fmt::print("    a motor at max_motor_torque {:.3g} % of the averaged span: speed not held there\n",
                 100 * v.motor_saturated_fraction);
    }
  }
  // RFT beside each run where it applies (screw crafts in a medium with an RFT zeta); one line
  // when it applies to none for one reason (a wheeled craft's study).
  std::set<std::string> rft_skips;
  bool rft_any = false;
  for (const StudyRunResult& run : result.runs) {
    if (!run.ok || !run.vehicle->rft) continue;
    if (run.vehicle->rft->status == "ok") rft_any = true;
    else rft_skips.insert(run.vehicle->rft->reason);
  }
  if (!rft_any && rft_skips.size() == 1) fmt::print("RFT beside the runs: not applied ({})\n", *rft_skips.begin());
  bool rft_header = false;
  for (const StudyRunResult& run : result.runs) {
    if (!rft_any && rft_skips.size() == 1) break;
    if (!run.ok || !run.vehicle->rft || !run.active_check.empty()) continue;
    const VehicleRft& r = *run.vehicle->rft;
    if (!rft_header) {
      fmt::print("RFT at each run's sinkage, pitch and speeds (quasi-static, plates independent; columns rft_* of the table)\n");
      fmt::print("  {:<14} {:<7} {:>8} {:>12} {:>12} {:>9} {:>9} {:>9} {:>12} {:>11}\n", "design", "gravity", "rpm",
                 "forward N", "vertical N", "weight N", "P RFT W", "P DEM W", "V free RFT", "V DEM");
      rft_header = true;
    }
    if (r.status != "ok") {
      fmt::print("  {:<14} {:<7} {:>8.4g} RFT {}: {}\n", run.design, run.gravity, run.rpm, r.status, r.reason);
      continue;
    }
    fmt::print("  {:<14} {:<7} {:>8.4g} {:>12.4g} {:>12.4g} {:>9.4g} {:>9.4g} {:>9.4g} {:>12.4g} {:>11.4g}\n",
               run.design, run.gravity, run.rpm, r.forward_force, r.vertical_force, r.weight, r.power,
               run.vehicle->total_power, r.free_velocity.value_or(nan), run.vehicle->velocity);
  }
  const auto& cmp = result.scaling_comparison;
  fmt::print("scaling law, predicted from the Earth runs against simulated -> {}\n", result.comparison_table());
  for (const auto& note : cmp["notes"]) fmt::print("  {}\n", note.get<std::string>());
  if (cmp.contains("replicates")) {
    fmt::print("  means of {} replicates (bed seeds); errors +- their standard error over the replicates\n",
               cmp["replicates"].get<std::size_t>());
  }
  for (const auto& e : cmp["entries"]) {
    const auto& f = e["law_factors"];
    fmt::print("  {} at {} ({:g} m/s^2), {}: speed x{:.4g}, power x{:.4g}, velocity x{:.4g}\n",
               e["design"].get<std::string>(), e["gravity"].get<std::string>(), e["gravity_m_s2"].get<double>(),
               e["law"].get<std::string>(), f["speed"].get<double>(), f["power"].get<double>(),
               f["velocity"].get<double>());
    if (print_note(e)) continue;
    fmt::print("    {:>9} {:>9} {:>11} {:>11} {:>15} {:>11} {:>11} {:>15}{}\n", "earth rpm", "rpm", "P pred W",
               "P sim W", "P err", "V pred m/s", "V sim m/s", "V err", "");
    for (const auto& r : e["rows"]) {
      fmt::print("    {:>9.4g} {:>9.4g} {:>11.4g} {:>11.4g} {:>15} {:>11.4g} {:>11.4g} {:>15}{}\n",
                 r["earth_rpm"].get<double>(), r["rpm"].get<double>(), number_or_nan(r, "predicted_power_W"),
                 number_or_nan(r, "simulated_power_W"), error_cell(r, "power_error"),
                 number_or_nan(r, "predicted_velocity_m_s"), number_or_nan(r, "simulated_velocity_m_s"),
                 error_cell(r, "velocity_error"), r["extrapolated"].get<bool>() ? "  (extrapolated)" : "");
    }
    if (e.contains("warning")) fmt::print("    {}\n", e["warning"].get<std::string>());
  }
  if (result.has_active_check && !result.runs.empty()) {
    fmt::print("active region check, against the run at the config's active_distance -> {}/active_check.csv\n",
               result.output);
    fmt::print("  {:<14} {:<7} {:>8} {:>10} {:>11} {:>10} {:>10} {:>12} {:>9}\n", "design", "gravity", "rpm",
               "distance m", "velocity", "V change", "P change", "sinkage dmm", "frozen");
    for (const auto& e : result.active_check["entries"]) {
      if (e.contains("note") || e["status"] != "ok") {
        fmt::print("  {:<14} {:<7} {:>8.4g} {:>10.4g} {}\n", e["design"].get<std::string>(), e["gravity"].get<std::string>(),
                   e["rpm"].get<double>(), e["active_distance_m"].get<double>(),
                   e.value("note", std::string("the run failed")));
        continue;
      }
      fmt::print("  {:<14} {:<7} {:>8.4g} {:>10.4g} {:>11.4g} {:>9.1f}% {:>9.1f}% {:>12.2f} {:>9}\n",
                 e["design"].get<std::string>(), e["gravity"].get<std::string>(), e["rpm"].get<double>(),
                 e["active_distance_m"].get<double>(), number_or_nan(e, "velocity_m_s"),
                 100 * number_or_nan(e, "velocity_change"), 100 * number_or_nan(e, "power_change"),
                 1e3 * number_or_nan(e, "sinkage_change_m"), e["frozen_grains"].get<long long>());
    }
    fmt::print("  {}\n", result.active_check["note"].get<std::string>());
  }
  if (!result.has_pairs || result.runs.empty()) return;
  fmt::print("design pairs, fixed-gravity law from the base's runs against the companion's -> {}/design_comparison.csv\n",
             result.output);
  for (const auto& e : result.design_comparison["entries"]) {
    fmt::print("  {} -> {} at {}", e["base"].get<std::string>(), e["companion"].get<std::string>(),
               e["gravity"].get<std::string>());
    if (e.contains("law_factors")) {
      const auto& f = e["law_factors"];
      fmt::print(", {}: speed x{:.4g}, power x{:.4g}, velocity x{:.4g}", e["law"].get<std::string>(),
                 f["speed"].get<double>(), f["power"].get<double>(), f["velocity"].get<double>());
    }
    fmt::print("\n");
    if (print_note(e)) continue;
    fmt::print("    {:<8} {:>8} {:>8} {:>10} {:>10} {:>8} {:>15} {:>8} {:>15}\n", "motor", "base rpm", "rpm",
               "P base W", "P comp W", "P ratio", "P err", "V ratio", "V err");
    for (const auto& r : e["rows"]) {
      // Velocity belongs to the craft: per-motor rows leave it blank.
      const double vr = number_or_nan(r, "velocity_ratio"), ve = number_or_nan(r, "velocity_error");
      fmt::print("    {:<8} {:>8.4g} {:>8.4g} {:>10.4g} {:>10.4g} {:>8.4g} {:>15} {:>8} {:>15}{}\n",
                 r["motor"].get<std::string>(), number_or_nan(r, "base_rpm"), number_or_nan(r, "companion_rpm"),
                 number_or_nan(r, "base_power_W"), number_or_nan(r, "companion_power_W"),
                 number_or_nan(r, "power_ratio"), error_cell(r, "power_error"),
                 std::isfinite(vr) ? fmt::format("{:.4g}", vr) : "",
                 std::isfinite(ve) ? error_cell(r, "velocity_error") : "",
                 r["extrapolated"].get<bool>() ? "  (extrapolated)" : "");
    }
    if (e.contains("warning")) fmt::print("    {}\n", e["warning"].get<std::string>());
  }
}

int study(const StudyArgs& a) {
  const Study s = load_study(a.config, a.output);
  StudyOptions o;
  o.rpm = a.rpm;
  for (const auto& g : a.gravity) o.gravities.push_back(study_gravity(g, "--gravity"));
  o.run.threads_override = a.threads;
  o.run.duration_override = a.duration;
  o.run.restart = a.restart;
  o.run.rebuild_bed = a.rebuild_bed;
  o.run.quiet = a.quiet;
  o.run_figures = !a.no_run_figures;
  o.replicates = a.replicates;
  o.active_check = a.active_check;
  if (a.dry_run) {
    print_plan(s, plan_study(s, o));
    return 0;
  }
  const StudyResult result = run_study(s, o);
  print_results(result);
  if (result.failed_runs > 0) {
    throw Error(fmt::format("{} of {} study runs failed (errors in {}/study.json)", result.failed_runs,
                            result.runs.size(), s.output));
  }
  return 0;
}

}  // namespace

void register_study_commands(CLI::App& app, CommandSet& commands) {
  auto a = std::make_shared<StudyArgs>();
  auto* sub = app.add_subcommand(
      "study",
      "run a [vehicle] config over [study] speeds x gravities (x designs), one run each on a bed settled once per "
      "gravity; writes study.csv, study.json and scaling_comparison.csv (the gravity-variant scaling law beside the "
      "runs)");
  sub->add_option("config", a->config, "TOML config file with [vehicle] and [study]")->required()->check(CLI::ExistingFile);
  sub->add_option("-o,--output", a->output, "study folder (default: [output] directory of the config)");
  sub->add_option("--rpm", a->rpm, "Earth speeds (motor set-speed magnitudes), comma-separated (default: [study] rpm)")
      ->delimiter(',');
  sub->add_option("--gravity", a->gravity, "gravities: presets or m/s^2, comma-separated (default: [study] gravity)")
      ->delimiter(',');
  sub->add_option("-t,--threads", a->threads, "OpenMP threads (default: [simulation] threads)")->check(CLI::Range(1, 1024));
  sub->add_option("-d,--duration", a->duration,
                  "simulated time of each Earth run in s (default: [simulation] duration; scaled with gravity when "
                  "[study] scale_time_with_gravity = true)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--replicates", a->replicates,
                  "runs per design, gravity and speed, replicate r on beds settled with [bed] seed + r (default: "
                  "[study] replicates, 1); comparisons use the means, with the errors' standard errors")
      ->check(CLI::Range(1, 100));
  sub->add_flag("--active-check", a->active_check,
                "also run each design's slowest speed at each gravity with [simulation] active_distance doubled and "
                "with it off, and compare them in active_check.csv (as [study] active_check = true)");
  sub->add_flag("-q,--quiet", a->quiet, "no progress lines");
  sub->add_flag("--restart", a->restart, "continue each run that has a checkpoint in its folder (others start afresh)");
  sub->add_flag("--rebuild-bed", a->rebuild_bed, "build each gravity's bed again (before its first run)");
  sub->add_flag("--no-run-figures", a->no_run_figures, "skip each run's time-series figure (vehicle_series.png)");
  sub->add_flag("--dry-run", a->dry_run, "print the runs, speeds, durations, folders and bed files, and run nothing");
  commands.add(sub, [a] { return study(*a); });
}

}  // namespace helica::cli
