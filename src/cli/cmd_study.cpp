// `helica study`: a vehicle config over speeds x gravities (x designs), one MBD-DEM run each,
// study.csv / study.json and the gravity-variant scaling law side by side (app/study_job.hpp).
#include <algorithm>
#include <filesystem>
#include <map>
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "app/study_job.hpp"
#include "app/study_slurm.hpp"
#include "io/atomic_file.hpp"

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
  long long point = -1;        // >= 0: only this run of the plan
  bool merge = false;          // the tables from the points' results, no runs
  bool slurm = false;          // write the Slurm scripts and run nothing
  bool beds = false;           // make the plan's beds and run nothing else
  std::string slurm_time = "24:00:00";
  std::string slurm_partition;
  int ranks_per_run = 1;       // MPI ranks that divide each run among themselves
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
  fmt::print("  {:>5} {:<{}} {:<8} {:>9} {:>9} {:>10} {:>9}  {}\n", "point", "design", width, "gravity", "earth rpm",
             "rpm", "duration s", "bed seed", "folder");
  for (std::size_t i = 0; i < plan.runs.size(); ++i) {
    const StudyRun& r = plan.runs[i];
    fmt::print("  {:>5} {:<{}} {:<8} {:>9.4g} {:>9.4g} {:>10.4g} {:>9}  {}\n", i, study.designs[r.design].name, width,
               plan.gravities[r.gravity].label, r.earth_rpm, r.rpm, r.duration, r.bed_seed, r.folder);
    if (plan.replicates > 1) fmt::print("  {:>5} {:<{}} {:<8} bed {}\n", "", "", width, "", r.bed_file);
    if (!r.active_variant.empty()) {
      fmt::print("  {:>5} {:<{}} {:<8} active-region check: active_distance {:g} m (the config's x {})\n", "", "", width,
                 "", r.active_distance, r.active_variant == "2d" ? "2" : "0");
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
  // What a negative slip means, once, where one is shown.
  for (const StudyRunResult& run : result.runs) {
    if (!run.ok || !run.active_check.empty() || !(run.vehicle->slip.value_or(0.0) < 0)) continue;
    fmt::print("  slip = 1 - velocity / no-slip velocity: below 0 the craft moved faster than its drive's no-slip "
               "speed, carried on rather than driven (by its own momentum, a slope or the grains around it)\n");
    break;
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

// The Slurm scripts of the study (study_slurm.hpp) into <output>, and how to submit them.
int write_slurm(const StudyArgs& a, const Study& s, const StudyOptions& o) {
  const StudyPlan plan = plan_study(s, o);
  SlurmOptions so;
  so.helica = std::filesystem::canonical("/proc/self/exe").string();
  so.config = std::filesystem::absolute(a.config).lexically_normal().string();
  so.output = s.output;
  so.points = plan.runs.size();
  so.cpus_per_task = a.threads > 0 ? a.threads : s.designs.front().setup.model.settings.threads;
  so.ranks_per_run = a.ranks_per_run;
  so.time = a.slurm_time;
  so.partition = a.slurm_partition;
  std::vector<std::string> extra;
  if (!a.rpm.empty()) extra.push_back(fmt::format("--rpm {}", fmt::join(a.rpm, ",")));
  if (!a.gravity.empty()) extra.push_back(fmt::format("--gravity {}", fmt::join(a.gravity, ",")));
  if (a.duration > 0) extra.push_back(fmt::format("--duration {}", a.duration));
  if (a.replicates > 0) extra.push_back(fmt::format("--replicates {}", a.replicates));
  if (a.active_check) extra.push_back("--active-check");
  if (a.no_run_figures) extra.push_back("--no-run-figures");
  so.extra_args = fmt::format("{}", fmt::join(extra, " "));
  if (a.rebuild_bed) so.beds_args = "--rebuild-bed";
  const std::filesystem::path root(s.output);
  create_folder((root / "slurm").string());
  write_file_atomic((root / "study_beds.slurm").string(), study_beds_script(so));
  write_file_atomic((root / "study_array.slurm").string(), study_array_script(so));
  write_file_atomic((root / "study_merge.slurm").string(), study_merge_script(so));
  write_file_atomic((root / "study_submit.sh").string(), study_submit_script(so));
  fmt::print("study {}: its beds, then {} points as a Slurm job array, then the merge\n", s.config_path, so.points);
  fmt::print("  {}\n  {}\n  {}\n  {}\n", (root / "study_beds.slurm").string(), (root / "study_array.slurm").string(),
             (root / "study_merge.slurm").string(), (root / "study_submit.sh").string());
  fmt::print("submit: bash {}\n", (root / "study_submit.sh").string());
  return 0;
}

// The runs shared among the ranks of an MPI job, in groups of `per_run` ranks that each divide
// one run among themselves: beds first, one group each (made by its first rank), then each
// group its share of the plan; rank 0 gathers the results and writes the study's tables and
// figures.
StudyResult study_on_ranks(const Study& s, StudyOptions o, const Ranks& ranks, int per_run) {
  if (per_run < 1 || ranks.size() % per_run != 0) {
    throw Error(fmt::format("study: --ranks-per-run {} does not divide the {} ranks it was started on: start it on a "
                            "multiple of {} ranks, or give a divisor of {}",
                            per_run, ranks.size(), per_run, ranks.size()));
  }
  const int groups = ranks.size() / per_run, group = ranks.rank() / per_run;
  const std::unique_ptr<Ranks> mates = ranks.split(group);
  const bool leader = mates->root();
  std::string why;
  // Each bed by one group, settled over its ranks; a bed that could not be made fails its runs
  // everywhere.
  StudyOptions mine = o;
  mine.run.ranks = mates.get();
  mine.run.quiet = o.run.quiet || !leader;
  std::map<std::string, std::string> my_failed_beds;
  try {
    my_failed_beds = prepare_study_beds(s, mine, {}, group, groups);
  } catch (const std::exception& e) {
    why = e.what();
  }
  for (const std::string& part : ranks.all_gather(nlohmann::json(my_failed_beds).dump())) {
    const nlohmann::json beds = nlohmann::json::parse(part);
    for (const auto& [bed, reason] : beds.items()) mine.failed_beds[bed] = reason.get<std::string>();
  }
  const StudyPlan plan = plan_study(s, o);
  mine.points = study_points_of_rank(plan, group, groups);
  mine.write_tables = false;
  mine.beds_ready = true;
  nlohmann::json done = nlohmann::json::array();
  try {
    if (why.empty() && !mine.points.empty()) {
      const StudyResult part = run_study(s, mine);
      for (std::size_t k = 0; k < part.runs.size(); ++k) {
        done.push_back({{"point", mine.points[k]}, {"run", study_run_json(part.runs[k])}});
      }
    }
  } catch (const std::exception& e) {
    why = e.what();
    if (why.empty()) why = "error";
  }
  // Every rank learns every rank's error, so that each stops with the reason.
  std::vector<std::string> errors;
  const std::vector<std::string> whys = ranks.all_gather(why);
  for (std::size_t r = 0; r < whys.size(); ++r) {
    if (!whys[r].empty()) errors.push_back(fmt::format("rank {}: {}", r, whys[r]));
  }
  if (!errors.empty()) throw Error(fmt::format("study: {}", fmt::join(errors, "; ")));
  // A group's runs are reported by its first rank.
  const std::vector<std::string> parts = ranks.gather(leader ? done.dump() : std::string("[]"));
  if (!ranks.root()) return {};
  std::vector<StudyRunResult> runs(plan.runs.size());
  std::vector<bool> have(plan.runs.size(), false);
  for (const std::string& p : parts) {
    for (const auto& e : nlohmann::json::parse(p)) {
      const std::size_t i = e.at("point").get<std::size_t>();
      runs[i] = study_run_from_json(e.at("run"));
      have[i] = true;
    }
  }
  for (std::size_t i = 0; i < have.size(); ++i) {
    if (!have[i]) throw Error(fmt::format("study: no rank returned point {}", i));
  }
  return assemble_study(s, o, std::move(runs));
}

int study(const StudyArgs& a, const Ranks& ranks) {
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
  if ((a.point >= 0) + a.merge + a.beds + a.slurm + a.dry_run > 1) {
    throw Error("study: --point, --merge, --beds, --slurm and --dry-run are each a job of their own: give one of them");
  }
  if (ranks.size() > 1 && (a.merge || a.beds || a.slurm || a.dry_run)) {
    throw Error(fmt::format("study: --merge, --beds, --slurm and --dry-run are for one process; under mpirun "
                            "({} ranks) the ranks share the study's beds and runs themselves",
                            ranks.size()));
  }
  if (a.ranks_per_run > 1 && ranks.size() == 1 && !a.slurm && !a.dry_run) {
    throw Error(fmt::format("study: --ranks-per-run {} divides each run among {} MPI ranks, and this study was started "
                            "as one process: start it with `mpirun -np M` (M a multiple of {}), or leave the option out",
                            a.ranks_per_run, a.ranks_per_run, a.ranks_per_run));
  }
  if (a.point >= 0 && ranks.size() > 1 && a.ranks_per_run != 1 && a.ranks_per_run != ranks.size()) {
    throw Error(fmt::format("study: --point under mpirun divides its one run among all {} ranks; --ranks-per-run {} "
                            "is for a study of many points",
                            ranks.size(), a.ranks_per_run));
  }
  if (a.dry_run) {
    print_plan(s, plan_study(s, o));
    return 0;
  }
  if (a.slurm) return write_slurm(a, s, o);
  if (a.beds) {
    const std::map<std::string, std::string> failed = prepare_study_beds(s, o, {}, 0, 1);
    if (!failed.empty()) {
      std::vector<std::string> lines;
      for (const auto& [bed, why] : failed) lines.push_back(fmt::format("{}: {}", bed, why));
      throw Error(fmt::format("study: {} bed(s) could not be made:\n  {}", failed.size(), fmt::join(lines, "\n  ")));
    }
    fmt::print("study {}: beds ready\n", s.config_path);
    return 0;
  }
  if (a.point >= 0) {
    // One point of the plan (a Slurm array task): its run and its study_point.json; the tables
    // are the merge's.
    o.points = {static_cast<std::size_t>(a.point)};
    o.write_tables = false;
    if (ranks.size() > 1) {
      // Its run divided among the ranks, and its bed (made or checked first) settled over them.
      o.run.ranks = &ranks;
      o.run.quiet = o.run.quiet || !ranks.root();
      o.failed_beds = prepare_study_beds(s, o, o.points, 0, 1);
      o.beds_ready = true;
    }
    const StudyResult r = run_study(s, o);
    if (!ranks.root()) return 0;
    const StudyRunResult& run = r.runs.front();
    fmt::print("study {} point {}: {} at {}, {:.4g} rpm: {} ({})\n", s.config_path, a.point, run.design, run.gravity,
               run.rpm, run.ok ? "ok" : "failed", run.folder);
    if (!run.ok) throw SimulationError(fmt::format("study point {} failed: {}", a.point, run.error));
    return 0;
  }
  o.merge = a.merge;
  const StudyResult result = ranks.size() > 1 ? study_on_ranks(s, o, ranks, a.ranks_per_run) : run_study(s, o);
  if (!ranks.root()) return 0;
  print_results(result);
  if (result.failed_runs > 0) {
    throw SimulationError(fmt::format("{} of {} study runs failed (errors in {}/study.json)", result.failed_runs,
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
  sub->add_option("-o,--output", a->output, "study folder (default: [output] directory of the config)")
      ->check(non_empty_path());
  sub->add_option("--rpm", a->rpm, "Earth speeds (motor set-speed magnitudes), comma-separated (default: [study] rpm)")
      ->delimiter(',');
  sub->add_option("--gravity", a->gravity, "gravities: presets or m/s^2, comma-separated (default: [study] gravity)")
      ->delimiter(',');
  sub->add_option("-t,--threads", a->threads, "OpenMP threads (default: [simulation] threads)")->check(CLI::Range(1, 1024));
  sub->add_option("-d,--duration", a->duration,
                  "simulated time of each Earth run in s (default: [simulation] duration; scaled with gravity when "
                  "[study] scale_time_with_gravity = true)")
      ->check(CLI::Range(1e-12, 1e6));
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
  sub->add_flag("--dry-run", a->dry_run, "print the runs (points), speeds, durations, folders and bed files, and run nothing");
  sub->add_option("--point", a->point,
                  "run only this point of the plan (0-based, as --dry-run lists them; a Slurm array task) and write "
                  "its result to its folder for --merge")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--merge", a->merge,
                "run nothing: the study's tables, comparisons and figures from the results the points wrote");
  sub->add_flag("--beds", a->beds,
                "make (or check for reuse) every bed the plan uses and run nothing else (the first job of a cluster "
                "study, before its points)");
  sub->add_flag("--slurm", a->slurm,
                "write a Slurm job array (one task per point), its merge job and a submit script into the study folder");
  sub->add_option("--ranks-per-run", a->ranks_per_run,
                  "under mpirun: the MPI ranks that divide each run among themselves (a divisor of the ranks; the "
                  "groups run the study's points side by side; default 1: one rank per run). With --slurm: the tasks "
                  "(ranks) of each array task's run")
      ->check(CLI::Range(1, 1 << 20));
  sub->add_option("--slurm-time", a->slurm_time, "wall-time limit of each Slurm task (default 24:00:00)");
  sub->add_option("--slurm-partition", a->slurm_partition, "Slurm partition (default: the cluster's)");
  commands.add(sub, [a, &commands] { return study(*a, commands.ranks()); }, /*shares_ranks=*/true);
}

}  // namespace helica::cli
