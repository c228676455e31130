#include "app/study_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/steady_json.hpp"
#include "app/bed_job.hpp"
#include "app/rank_agreement.hpp"
#include "app/run_job.hpp"
#include "app/vehicle_figure.hpp"
#include "core/error.hpp"
#include "core/interrupt.hpp"
#include "core/wall_clock.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/summary.hpp"
#include "mbd/vehicle_cosim.hpp"
#include "parallel/ranks.hpp"
#include "scaling/plot.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

double number_at(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

double value_or_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }

}  // namespace

std::string StudyResult::table() const { return (fs::path(output) / "study.csv").string(); }
std::string StudyResult::comparison_table() const { return (fs::path(output) / "scaling_comparison.csv").string(); }

std::vector<std::string> study_columns(std::size_t motors) {
  std::vector<std::string> c = {"design",     "gravity",        "gravity_m_s2",         "earth_rpm",
                                "rpm",        "status",         "velocity_m_s",         "no_slip_velocity_m_s",
                                "slip",       "lateral_velocity_m_s", "sinkage_m",      "power_W"};
  for (std::size_t i = 0; i < motors; ++i) c.push_back(fmt::format("motor{}_power_W", i + 1));
  for (std::size_t i = 0; i < motors; ++i) c.push_back(fmt::format("motor{}_torque_N_m", i + 1));
  c.insert(c.end(), {"steady", "simulated_s", "wall_s", "replicate", "bed_seed"});
  // RFT beside the run (rft_beside.hpp): empty where it does not apply.
  c.insert(c.end(), {"rft_forward_N", "rft_vertical_N", "weight_N", "rft_power_W", "rft_free_velocity_m_s",
                     "rft_free_slip"});
  // 1: the run ended at the end of its bed (end_of_bed_margin), over a shorter drive (simulated_s).
  c.push_back("ended_at_bed_end");
  // Largest motor's fraction of the averaged span at max_motor_torque (0: the speed was held).
  c.push_back("motor_saturated_fraction");
  // Simulated time since the last motor started (simulated_s less the settling start_time).
  c.push_back("driven_s");
  return c;
}

std::string study_table(const StudyResult& r) {
  const std::size_t motors = r.motors;
  std::string text = fmt::format("# helica study of {}: steady vehicle results per design, gravity and speed\n",
                                 r.config_path);
  for (const StudyDesignSummary& d : r.designs) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < d.motors.size(); ++i) names.push_back(fmt::format("motor{} = {}", i + 1, d.motors[i]));
    text += fmt::format("# design {}: {}\n", d.name, fmt::join(names, ", "));
  }
  text += fmt::format("{}\n", fmt::join(study_columns(motors), ","));
  for (const StudyRunResult& run : r.runs) {
    if (!run.active_check.empty()) continue;  // in active_check.csv
    std::vector<std::string> cells = {run.design, run.gravity, csv_number(run.gravity_m_s2), csv_number(run.earth_rpm),
                                      csv_number(run.rpm), run.ok ? "ok" : "failed"};
    const VehicleResult* v = run.ok ? &*run.vehicle : nullptr;
    const double nan = std::nan("");
    for (double x : {v ? v->velocity : nan, v ? value_or_nan(v->no_slip_velocity) : nan, v ? value_or_nan(v->slip) : nan,
                     v ? v->lateral_velocity : nan, v ? v->sinkage : nan, v ? v->total_power : nan}) {
      cells.push_back(csv_number(x));
    }
    for (int quantity = 0; quantity < 2; ++quantity) {
      for (std::size_t i = 0; i < motors; ++i) {
        const bool has = v && i < v->motors.size();
        cells.push_back(has ? csv_number(quantity == 0 ? v->motors[i].power : v->motors[i].torque) : std::string());
      }
    }
    cells.push_back(v ? (v->steady ? "1" : "0") : "");
    cells.push_back(csv_number(run.ran ? run.simulated_s : nan));
    cells.push_back(csv_number(run.ran ? run.wall_seconds : nan));
    cells.push_back(csv_number(static_cast<double>(run.replicate)));
    cells.push_back(csv_number(static_cast<double>(run.bed_seed)));
    const VehicleRft* rft = v && v->rft && v->rft->status == "ok" ? &*v->rft : nullptr;
    for (double x : {rft ? rft->forward_force : nan, rft ? rft->vertical_force : nan, rft ? rft->weight : nan,
                     rft ? rft->power : nan, rft ? value_or_nan(rft->free_velocity) : nan,
                     rft ? value_or_nan(rft->free_slip) : nan}) {
      cells.push_back(csv_number(x));
    }
    cells.push_back(v ? (!run.end_reason.empty() ? "1" : "0") : "");
    cells.push_back(csv_number(v ? v->motor_saturated_fraction : nan));
    cells.push_back(csv_number(run.ran ? run.driven_s : nan));
    text += fmt::format("{}\n", fmt::join(cells, ","));
  }
  return text;
}

std::vector<StudyPoint> study_points(const std::vector<StudyRunResult>& runs) {
  std::vector<StudyPoint> points;
  for (const StudyRunResult& run : runs) {
    if (!run.ok || !run.active_check.empty()) continue;
    const VehicleResult& v = *run.vehicle;
    StudyPoint p{run.design, run.gravity, run.gravity_m_s2, run.rpm, v.total_power, v.velocity, v.steady, {},
                 run.replicate};
    for (const VehicleMotorResult& m : v.motors) p.motor_power_W.push_back(m.power);
    points.push_back(p);
  }
  return points;
}

nlohmann::json study_active_check(const std::vector<StudyRunResult>& runs) {
  nlohmann::json entries = nlohmann::json::array();
  const auto value = [](const StudyRunResult& run, double VehicleResult::*key) {
    return run.ok ? (*run.vehicle).*key : std::nan("");
  };
  for (const StudyRunResult& run : runs) {
    if (run.active_check.empty()) continue;
    // The study's own run of this design, gravity and speed on replicate 0's bed.
    const StudyRunResult* reference = nullptr;
    for (const StudyRunResult& r : runs) {
      if (r.active_check.empty() && r.design == run.design && r.gravity == run.gravity && r.rpm == run.rpm &&
          r.replicate == 0) {
        reference = &r;
      }
    }
    nlohmann::json e{{"design", run.design},
                     {"gravity", run.gravity},
                     {"rpm", run.rpm},
                     {"variant", run.active_check},
                     {"active_distance_m", run.active_distance},
                     {"status", run.ok ? "ok" : "failed"},
                     {"velocity_m_s", value(run, &VehicleResult::velocity)},
                     {"power_W", value(run, &VehicleResult::total_power)},
                     {"sinkage_m", value(run, &VehicleResult::sinkage)},
                     {"frozen_grains", run.ran ? run.frozen_grains : std::int64_t{-1}},
                     {"wall_s", run.ran ? run.wall_seconds : std::nan("")},
                     {"steady", run.ok && run.vehicle->steady}};
    if (!reference) {
      e["note"] = "the study's own run at this speed is missing";
    } else {
      e["reference_distance_m"] = reference->active_distance;
      const double v0 = value(*reference, &VehicleResult::velocity), p0 = value(*reference, &VehicleResult::total_power);
      const double s0 = value(*reference, &VehicleResult::sinkage);
      e["reference_velocity_m_s"] = v0;
      e["reference_power_W"] = p0;
      e["reference_sinkage_m"] = s0;
      e["velocity_change"] = e["velocity_m_s"].get<double>() / v0 - 1;
      e["power_change"] = e["power_W"].get<double>() / p0 - 1;
      e["sinkage_change_m"] = e["sinkage_m"].get<double>() - s0;
      e["steady"] = e["steady"].get<bool>() && reference->ok && reference->vehicle->steady;
    }
    entries.push_back(e);
  }
  return {{"entries", entries},
          {"note", "each run against the study's own run at the config's active_distance (same design, gravity, speed "
                   "and bed); a change within the run-to-run scatter of chaotic realisations (docs/mbd.md: about 1 % "
                   "in power, 3 % in velocity, 0.2 mm in sinkage on the reduced S2 craft) is not resolved by one "
                   "pair of runs"}};
}

nlohmann::json study_run_json(const StudyRunResult& r) {
  nlohmann::json entry{{"design", r.design},     {"gravity", r.gravity},   {"gravity_m_s2", r.gravity_m_s2},
                       {"earth_rpm", r.earth_rpm}, {"rpm", r.rpm},           {"duration_s", r.duration},
                       {"time_factor", r.time_factor}, {"folder", r.folder}, {"bed_file", r.bed_file},
                       {"replicate", r.replicate}, {"bed_seed", r.bed_seed}};
  if (!r.active_check.empty()) entry["active_check"] = r.active_check;
  entry["active_distance_m"] = r.active_distance;
  if (!r.motor_rpm.empty()) entry["motor_rpm"] = r.motor_rpm;
  if (r.ran) {
    entry["restarted"] = r.restarted;
    entry["wall_seconds"] = r.wall_seconds;
    entry["simulated_s"] = r.simulated_s;
    entry["driven_s"] = r.driven_s;
    entry["frozen_grains"] = r.frozen_grains;
    if (r.bed) entry["bed"] = bed_report_json(*r.bed);
  }
  entry["status"] = r.ok ? "ok" : "failed";
  if (r.ok) {
    entry["vehicle"] = vehicle_result_json(*r.vehicle);
    if (!r.end_reason.empty()) entry["end_reason"] = r.end_reason;
    if (r.vehicle->rft) entry["rft"] = vehicle_rft_json(*r.vehicle->rft);  // RFT at the run's operating point
  } else {
    entry["error"] = r.error;
  }
  return entry;
}

StudyRunResult study_run_from_json(const nlohmann::json& j) {
  StudyRunResult r;
  r.design = j.at("design").get<std::string>();
  r.gravity = j.at("gravity").get<std::string>();
  r.gravity_m_s2 = json_number(j, "gravity_m_s2");
  r.earth_rpm = json_number(j, "earth_rpm");
  r.rpm = json_number(j, "rpm");
  r.duration = json_number(j, "duration_s");
  r.time_factor = json_number(j, "time_factor");
  r.folder = j.at("folder").get<std::string>();
  r.bed_file = j.at("bed_file").get<std::string>();
  r.replicate = j.at("replicate").get<std::size_t>();
  r.bed_seed = j.at("bed_seed").get<std::uint64_t>();
  r.active_check = j.value("active_check", std::string());
  r.active_distance = json_number(j, "active_distance_m");
  if (j.contains("motor_rpm")) r.motor_rpm = j.at("motor_rpm").get<std::vector<double>>();
  r.ran = j.contains("wall_seconds");
  if (r.ran) {
    r.restarted = j.at("restarted").get<bool>();
    r.wall_seconds = json_number(j, "wall_seconds");
    r.simulated_s = json_number(j, "simulated_s");
    r.driven_s = json_number(j, "driven_s");
    r.frozen_grains = j.at("frozen_grains").get<std::int64_t>();
    if (j.contains("bed")) r.bed = bed_report_from_json(j.at("bed"));
  }
  r.ok = j.at("status").get<std::string>() == "ok";
  if (r.ok) {
    r.vehicle = vehicle_result_from_json(j.at("vehicle"));
    r.end_reason = j.value("end_reason", std::string());
  } else {
    r.error = j.value("error", std::string());
  }
  return r;
}

nlohmann::json study_json(const StudyResult& r) {
  const fs::path root(r.output);
  nlohmann::json designs = nlohmann::json::array();
  for (const StudyDesignSummary& d : r.designs) {
    nlohmann::json dj{{"name", d.name},           {"config", d.config}, {"config_hash", d.config_hash},
                      {"craft_mass_kg", d.craft_mass}, {"motors", d.motors}, {"law", d.law}};
    if (!d.law_note.empty()) dj["law_note"] = d.law_note;
    nlohmann::json beds = nlohmann::json::object();
    for (const auto& [label, file] : d.bed_files) beds[label] = file;
    dj["bed_files"] = beds;  // replicate 0's; each run names its own
    dj["bed_seeds"] = d.bed_seeds;
    dj["earth_rpm"] = d.earth_rpm;
    designs.push_back(dj);
  }
  nlohmann::json gravities = nlohmann::json::array();
  for (const auto& g : r.gravities) gravities.push_back({{"label", g.label}, {"magnitude_m_s2", g.magnitude}});
  nlohmann::json j{{"job", "study"},
                   {"config", r.config_path},
                   {"config_hash", r.config_hash},
                   {"output", r.output},
                   {"earth_rpm", r.earth_rpm},
                   {"per_design_rpm", r.per_design_rpm},
                   {"replicates", r.replicates},
                   {"gravities", gravities},
                   {"earth_gravity_m_s2", kStudyEarthGravity},
                   {"scale_speed_with_gravity", r.scale_speed_with_gravity},
                   {"scale_time_with_gravity", r.scale_time_with_gravity},
                   {"designs", designs},
                   {"columns", study_columns(r.motors)},
                   {"table", r.table()},
                   {"comparison_table", r.comparison_table()},
                   {"design_comparison_table", r.has_pairs ? (root / "design_comparison.csv").string() : std::string()},
                   {"runs", nlohmann::json::array()}};
  for (const StudyRunResult& run : r.runs) j["runs"].push_back(study_run_json(run));
  if (!r.runs.empty()) {
    j["failed_runs"] = r.failed_runs;
    j["scaling_comparison"] = r.scaling_comparison;
    if (r.has_pairs) j["design_comparison"] = r.design_comparison;
    if (r.has_active_check) {
      j["active_check"] = r.active_check;
      j["active_check_table"] = (root / "active_check.csv").string();
    }
  }
  if (!r.plot_note.empty()) j["plot_note"] = r.plot_note;
  if (r.plots_done) j["plots"] = r.plots;
  return j;
}

namespace {

// The study's description (designs, gravities, speeds), without runs.
StudyResult study_header(const Study& study, const StudyPlan& plan) {
  StudyResult result;
  result.config_path = study.config_path;
  result.config_hash = study.config_hash;
  result.output = fs::path(study.output).string();
  result.earth_rpm = plan.rpm;
  result.per_design_rpm = study.spec.per_design_rpm;
  result.replicates = plan.replicates;
  result.gravities = plan.gravities;
  result.scale_speed_with_gravity = study.spec.scale_speed_with_gravity;
  result.scale_time_with_gravity = study.spec.scale_time_with_gravity;
  result.has_pairs = !study.spec.pairs.empty();
  result.has_active_check = !plan.runs.empty() && !plan.runs.back().active_variant.empty();
  for (const auto& d : study.designs) {
    StudyDesignSummary ds;
    ds.name = d.name;
    ds.config = d.setup.config_path;
    ds.config_hash = d.setup.config_hash;
    ds.craft_mass = d.vehicle.craft_mass();
    for (const auto& m : d.vehicle.motors) ds.motors.push_back(m.body);
    ds.law = d.law_kind == scaling::VehicleKind::screw ? "HGSL" : "GSL";
    ds.law_note = d.law_note;
    for (const auto& g : plan.gravities) ds.bed_files.emplace_back(g.label, study_bed_file(d, g));
    for (std::size_t r = 0; r < plan.replicates; ++r) ds.bed_seeds.push_back(d.setup.bed.seed + r);
    ds.earth_rpm = plan.design_rpm[result.designs.size()];
    result.motors = std::max(result.motors, d.vehicle.motors.size());
    result.designs.push_back(std::move(ds));
  }
  return result;
}

// Planned run i with nothing run: what its entry says before (or without) the run.
StudyRunResult planned_entry(const Study& study, const StudyPlan& plan, std::size_t i) {
  const StudyRun& run = plan.runs[i];
  const StudyDesign& design = study.designs[run.design];
  const StudyGravity& gravity = plan.gravities[run.gravity];
  StudyRunResult entry;
  entry.design = design.name;
  entry.gravity = gravity.label;
  entry.gravity_m_s2 = gravity.magnitude;
  entry.earth_rpm = run.earth_rpm;
  entry.rpm = run.rpm;
  entry.duration = run.duration;
  entry.time_factor = run.time_factor;
  entry.folder = run.folder;
  entry.bed_file = run.bed_file;
  entry.replicate = run.replicate;
  entry.bed_seed = run.bed_seed;
  entry.active_check = run.active_variant;
  entry.active_distance = run.active_variant.empty() ? design.setup.model.settings.active_distance : run.active_distance;
  return entry;
}

// Runs planned run i on its bed (made before) and writes its entry to
// <run folder>/study_point.json for a later --merge.
StudyRunResult run_study_point(const Study& study, const StudyPlan& plan, std::size_t i, const StudyOptions& options) {
  const StudyRun& run = plan.runs[i];
  const StudyDesign& design = study.designs[run.design];
  const StudyGravity& gravity = plan.gravities[run.gravity];
  RunOptions ro = options.run;
  // A run divided among a group of ranks: the group's first writes its files.
  const bool root = !ro.ranks || ro.ranks->root();
  ro.duration_override = run.duration;
  ro.rebuild_bed = false;
  ro.restart = options.run.restart && fs::exists(fs::path(run.folder) / "checkpoint.ckpt");
  if (!ro.quiet) {
    const std::string seed =
        plan.replicates > 1 ? fmt::format(", bed seed {} (replicate {})", run.bed_seed, run.replicate + 1) : "";
    std::fprintf(stderr, "study: run %zu of %zu, %s at %s (%g m/s^2), %g rpm%s -> %s%s\n", i + 1, plan.runs.size(),
                 design.name.c_str(), gravity.label.c_str(), gravity.magnitude, run.rpm, seed.c_str(),
                 run.folder.c_str(), ro.restart ? " (restart)" : "");
  }
  StudyRunResult entry = planned_entry(study, plan, i);
  try {
    if (const auto bad = options.failed_beds.find(run.bed_file); bad != options.failed_beds.end()) {
      throw Error(fmt::format("its bed {} could not be made: {}", run.bed_file, bad->second));
    }
    StudyRunInputs in = study_run_inputs(design, gravity, run);
    for (const auto& m : in.vehicle.motors) entry.motor_rpm.push_back(m.rpm);
    VehicleCoSimulator cosim(in.vehicle, in.setup);
    RunResult summary = run_vehicle_job(in.setup, cosim, ro);
    if (summary.status == RunStatus::interrupted) {
      throw Interrupted(fmt::format("the study stopped in its run {} ({} at {}, {:.4g} rpm), whose checkpoint is "
                                    "written; `helica study --restart` continues it and the runs after it",
                                    run.folder, design.name, gravity.label, run.rpm));
    }
    // The run's time-series figure (vehicle_series.png/.svg in its folder); a missing
    // matplotlib costs the figure, not the run.
    const std::string figure_note =
        options.run_figures && root ? add_vehicle_figure(summary, fmt::format("{} at {} ({:g} m/s^2), {:.4g} rpm", design.name,
                                                                      gravity.label, gravity.magnitude, run.rpm))
                            : std::string();
    if (!figure_note.empty() && !ro.quiet) std::fprintf(stderr, "study: no run figure: %s\n", figure_note.c_str());
    entry.ran = true;
    entry.restarted = summary.restarted;
    entry.wall_seconds = summary.timing.wall_seconds;
    // Since the motors started (a restarted run's own span is only part of it).
    double motion_start = summary.start_time;
    if (const BodyLoadSummary* b = summary.body(in.vehicle.motors.front().body)) {
      if (std::isfinite(b->motion_start)) motion_start = b->motion_start;
    }
    entry.simulated_s = summary.end_time - motion_start;
    // Driven: since the last motor started (a settling time before it, start_time, excluded).
    double motors_from = 0;
    for (const MotorSpec& m : in.vehicle.motors) motors_from = std::max(motors_from, m.start_time);
    entry.driven_s = std::max(0.0, entry.simulated_s - motors_from);
    entry.frozen_grains = summary.final_stats.frozen_grains;
    entry.bed = summary.bed;
    if (summary.status == RunStatus::completed && summary.vehicle) {
      entry.ok = true;
      entry.vehicle = std::move(summary.vehicle);
      // Ended at the end of its bed: complete, over a shorter drive (simulated_s says how long).
      entry.end_reason = summary.end_reason;
    } else {
      entry.error = !summary.vehicle_error.empty()
                        ? summary.vehicle_error
                        : fmt::format("run {}, no vehicle summary", run_status_name(summary.status));
    }
  } catch (const Interrupted&) {
    throw;
  } catch (const std::exception& e) {
    entry.ok = false;
    entry.error = e.what();
  }
  if (!entry.ok) {
    if (!ro.quiet) {
      std::fprintf(stderr, "study: the run of %s at %s, %g rpm failed: %s\n", design.name.c_str(),
                   gravity.label.c_str(), run.rpm, entry.error.c_str());
    }
  }
  if (!root) return entry;
  create_folder(run.folder);
  nlohmann::json point = study_run_json(entry);
  point["kind"] = "study_point";  // what the file is, checked by --merge
  write_json_atomic((fs::path(run.folder) / kStudyPointFile).string(), point);
  return entry;
}

// The comparisons of the runs so far, and the tables and study.json written from them.
void write_study_tables(StudyResult& result, const Study& study, const StudyPlan& plan) {
  const fs::path root(result.output);
  std::vector<std::pair<std::string, scaling::VehicleKind>> kinds;
  for (const auto& d : study.designs) kinds.emplace_back(d.name, d.law_kind);
  result.failed_runs = 0;
  for (const StudyRunResult& r : result.runs) result.failed_runs += r.ok ? 0 : 1;
  const std::vector<StudyPoint> points = study_points(result.runs);
  result.scaling_comparison = study_scaling_comparison(points, plan.rpm, plan.gravities, kinds, plan.design_rpm);
  write_file_atomic(result.table(), study_table(result));
  write_file_atomic(result.comparison_table(), comparison_table(result.scaling_comparison));
  if (result.has_pairs) {
    result.design_comparison =
        study_design_comparison(points, plan.gravities, study_pair_designs(study, plan), study.spec.pairs);
    write_file_atomic((root / "design_comparison.csv").string(), design_comparison_table(result.design_comparison));
  }
  if (result.has_active_check) {
    result.active_check = study_active_check(result.runs);
    write_file_atomic((root / "active_check.csv").string(), active_check_table(result.active_check));
  }
  write_json_atomic((root / "study.json").string(), study_json(result));
}

// One predicted-against-simulated figure per design and other gravity, and per design pair
// and gravity (PNG + SVG); then the final study.json.
void draw_study_figures(StudyResult& result, const StudyOptions& options) {
  const fs::path root(result.output);
  const auto plot = [&](const nlohmann::json& rows, const char* rpm_key, const char* pred_power, const char* sim_power,
                        const char* pred_velocity, const char* sim_velocity, const std::string& name,
                        const std::string& title) {
    std::vector<scaling::PlotPoint> points;
    // With replicates, bars of the means' standard errors: sd / sqrt(n) of each value.
    const auto standard_error = [](const nlohmann::json& r, const char* key) {
      const double sd = number_at(r, (std::string(key) + "_sd").c_str());
      const double n = number_at(r, "replicates");
      return std::isfinite(sd) && n > 1 ? sd / std::sqrt(n) : std::nan("");
    };
    for (const auto& r : rows) {
      if (r.contains("motor") && r["motor"] != "total") continue;
      const std::string label = fmt::format("{:.3g} rpm", number_at(r, rpm_key));
      const double pp = number_at(r, pred_power), ps = number_at(r, sim_power);
      if (std::isfinite(pp) && std::isfinite(ps)) {
        points.push_back({"power", "W", label, pp, ps, standard_error(r, pred_power), standard_error(r, sim_power)});
      }
      const double vp = number_at(r, pred_velocity), vs = number_at(r, sim_velocity);
      if (std::isfinite(vp) && std::isfinite(vs)) {
        points.push_back({"velocity", "m/s", label, vp, vs, standard_error(r, pred_velocity),
                          standard_error(r, sim_velocity)});
      }
    }
    if (points.empty()) return;
    const std::string prefix = (root / name).string();
    try {
      scaling::write_comparison_plot(prefix, points, title);
      result.plots.push_back(prefix + ".png");
      if (!options.run.quiet) std::fprintf(stderr, "study: figure %s.png (and .svg)\n", prefix.c_str());
    } catch (const Error& err) {
      // A missing matplotlib costs the figure, not the study.
      result.plot_note = err.what();
      if (!options.run.quiet) std::fprintf(stderr, "study: no plot: %s\n", err.what());
    }
  };
  if (result.scaling_comparison.contains("entries")) {
    for (const auto& e : result.scaling_comparison["entries"]) {
      if (!e.contains("rows") || e["rows"].empty()) continue;
      const std::string design = e["design"].get<std::string>(), gravity = e["gravity"].get<std::string>();
      plot(e["rows"], "rpm", "predicted_power_W", "simulated_power_W", "predicted_velocity_m_s", "simulated_velocity_m_s",
           fmt::format("scaling_{}_{}", design, gravity),
           fmt::format("{} at {}: {} law from Earth runs vs simulated", design, gravity, e["law"].get<std::string>()));
    }
  }
  if (result.has_pairs && result.design_comparison.contains("entries")) {
    for (auto& e : result.design_comparison["entries"]) {
      if (!e.contains("rows") || e["rows"].empty()) continue;
      // Predicted companion values: the base fits times the law's factors.
      for (auto& r : e["rows"]) {
        r["predicted_power_W"] = number_at(r, "base_power_W") * number_at(r, "law_power_ratio");
        r["predicted_velocity_m_s"] = number_at(r, "base_velocity_m_s") * number_at(r, "law_velocity_ratio");
        // The prediction's scatter is the base's, scaled by the law's (fixed) ratio.
        if (r.contains("base_power_W_sd")) {
          r["predicted_power_W_sd"] = number_at(r, "base_power_W_sd") * number_at(r, "law_power_ratio");
        }
        if (r.contains("base_velocity_m_s_sd")) {
          r["predicted_velocity_m_s_sd"] = number_at(r, "base_velocity_m_s_sd") * number_at(r, "law_velocity_ratio");
        }
      }
      const std::string base = e["base"].get<std::string>(), companion = e["companion"].get<std::string>();
      const std::string gravity = e["gravity"].get<std::string>();
      plot(e["rows"], "companion_rpm", "predicted_power_W", "companion_power_W", "predicted_velocity_m_s",
           "companion_velocity_m_s", fmt::format("pair_{}_{}_{}", base, companion, gravity),
           fmt::format("{} from {} at {}: {} law vs simulated", companion, base, gravity, e["law"].get<std::string>()));
    }
  }
  result.plots_done = true;
  write_json_atomic((root / "study.json").string(), study_json(result));
}

}  // namespace

std::vector<std::size_t> study_points_of_rank(const StudyPlan& plan, int rank, int ranks) {
  std::vector<std::size_t> order(plan.runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return plan.runs[a].duration > plan.runs[b].duration; });
  std::vector<double> load(static_cast<std::size_t>(std::max(ranks, 1)), 0.0);
  std::vector<std::size_t> mine;
  for (std::size_t i : order) {
    const auto least = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    load[static_cast<std::size_t>(least)] += plan.runs[i].duration;
    if (least == rank) mine.push_back(i);
  }
  std::sort(mine.begin(), mine.end());
  return mine;
}

std::map<std::string, std::string> prepare_study_beds(const Study& study, const StudyOptions& options,
                                                      const std::vector<std::size_t>& points, int rank, int ranks) {
  const StudyPlan plan = plan_study(study, options);
  std::vector<std::size_t> runs = points;
  if (runs.empty()) {
    for (std::size_t i = 0; i < plan.runs.size(); ++i) runs.push_back(i);
  }
  // A group of ranks settles each of its beds as one system divided among them.
  const Ranks* group = options.run.ranks && options.run.ranks->size() > 1 ? options.run.ranks : nullptr;
  const bool speak = !options.run.quiet && (!group || group->root());
  std::vector<std::string> beds;
  std::map<std::string, std::string> failed;
  for (std::size_t i : runs) {
    if (i >= plan.runs.size()) continue;  // refused by run_study
    const StudyRun& run = plan.runs[i];
    if (std::find(beds.begin(), beds.end(), run.bed_file) != beds.end()) continue;
    const std::size_t k = beds.size();
    beds.push_back(run.bed_file);
    if (static_cast<int>(k % static_cast<std::size_t>(ranks)) != rank) continue;
    if (speak) std::fprintf(stderr, "study: bed %zu (%s)\n", k + 1, run.bed_file.c_str());
    try {
      // The bed as the run job makes it: its setup without the mesh bodies.
      StudyRunInputs in = study_run_inputs(study.designs[run.design], plan.gravities[run.gravity], run);
      if (options.run.threads_override > 0) in.setup.model.settings.threads = options.run.threads_override;
      in.setup.model.mesh_bodies.clear();
      DemWorld world(in.setup.model);
      agreed(group, false, [&] { prepare_bed(world, in.setup, options.run.rebuild_bed, options.run.quiet, group); });
    } catch (const std::exception& e) {
      failed[run.bed_file] = e.what();
      if (speak) std::fprintf(stderr, "study: bed %s failed: %s\n", run.bed_file.c_str(), e.what());
    }
  }
  return failed;
}

StudyResult run_study(const Study& study, const StudyOptions& options) {
  const StudyPlan plan = plan_study(study, options);
  create_folder(study.output);
  StudyResult result = study_header(study, plan);
  std::vector<std::size_t> points = options.points;
  for (std::size_t i : points) {
    if (i >= plan.runs.size()) {
      throw Error(fmt::format("study: point {} does not exist: the plan has {} runs, points 0 to {}", i,
                              plan.runs.size(), plan.runs.size() - 1));
    }
  }
  if (points.empty()) {
    for (std::size_t i = 0; i < plan.runs.size(); ++i) points.push_back(i);
  }
  StudyOptions ready = options;
  if (!options.merge && !options.beds_ready) {
    ready.failed_beds = prepare_study_beds(study, options, points, 0, 1);
    ready.beds_ready = true;
  }
  // The study's progress: runs done and, from their wall time per simulated second, the time
  // the rest take (a run's cost goes with its simulated duration).
  const auto started = std::chrono::steady_clock::now();
  double planned = 0, done = 0;
  for (std::size_t i : points) planned += plan.runs[i].duration;
  std::size_t finished = 0;
  for (std::size_t i : points) {
    if (options.merge) {
      // A run that an earlier process made: its entry from its folder, or missing.
      const fs::path file = fs::path(plan.runs[i].folder) / kStudyPointFile;
      StudyRunResult entry = planned_entry(study, plan, i);
      if (fs::exists(file)) {
        std::ifstream in(file);
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        if (j.is_discarded()) throw Error(fmt::format("{}: not a study point's result (not JSON)", file.string()));
        if (!j.is_object() || j.value("kind", std::string()) != "study_point") {
          const std::string what = j.is_object() && j.contains("job") ? fmt::format("a {} job's summary", j["job"].dump())
                                   : j.is_object() && j.contains("kind") ? fmt::format("kind {}", j["kind"].dump())
                                                                          : std::string("no kind");
          throw Error(fmt::format("{}: not a study point's result ({}; a point's result says kind = "
                                  "\"study_point\"): run the point again with `helica study {} --point {}`",
                                  file.string(), what, study.config_path, i));
        }
        try {
          entry = study_run_from_json(j);
        } catch (const nlohmann::json::exception& e) {
          throw Error(fmt::format("{}: not a study point's result ({})", file.string(), e.what()));
        }
      } else {
        entry.error = fmt::format("not run: no {} in {} (run it with `helica study {} --point {}` and the other "
                                  "options the study was given)",
                                  kStudyPointFile, plan.runs[i].folder, study.config_path, i);
      }
      result.runs.push_back(std::move(entry));
      continue;
    }
    result.runs.push_back(run_study_point(study, plan, i, ready));
    if (options.write_tables) write_study_tables(result, study, plan);
    done += plan.runs[i].duration;
    ++finished;
    if (!options.run.quiet && points.size() > 1) {
      const double wall = seconds_since(started);
      const double left = done > 0 ? wall * (planned - done) / done : -1.0;
      std::fprintf(stderr, "study: %zu of %zu runs done in %s; about %s left\n", finished, points.size(),
                   format_duration(wall).c_str(), format_duration(left).c_str());
    }
  }
  if (!options.write_tables) return result;
  write_study_tables(result, study, plan);
  draw_study_figures(result, options);
  return result;
}

StudyResult assemble_study(const Study& study, const StudyOptions& options, std::vector<StudyRunResult> runs) {
  const StudyPlan plan = plan_study(study, options);
  if (runs.size() != plan.runs.size()) {
    throw Error(fmt::format("study: {} results for a plan of {} runs", runs.size(), plan.runs.size()));
  }
  create_folder(study.output);
  StudyResult result = study_header(study, plan);
  result.runs = std::move(runs);
  write_study_tables(result, study, plan);
  draw_study_figures(result, options);
  return result;
}

}  // namespace helica
