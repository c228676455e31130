#include "app/sweep_job.hpp"

#include "app/rank_agreement.hpp"

#include "analysis/steady_json.hpp"
#include "app/run_job.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/error.hpp"
#include "core/interrupt.hpp"
#include "io/atomic_file.hpp"
#include "io/summary.hpp"

namespace helica {

namespace fs = std::filesystem;

const std::vector<std::string>& sweep_columns() {
  static const std::vector<std::string> columns = {
      "rpm",           "thrust_N",       "thrust_sd_N",     "vertical_force_N", "torque_N_m", "power_W", "steady",
      "rft_thrust_N",  "rft_vertical_N", "rft_torque_N_m",  "rft_power_W"};
  return columns;
}

std::string sweep_run_folder(double rpm) { return fmt::format("rpm_{:g}", rpm); }

namespace {

std::size_t swept_body(const DemSetup& setup, const std::string& requested) {
  const auto& bodies = setup.model.mesh_bodies;
  const std::string name = requested.empty() ? setup.sweep.body : requested;
  if (!name.empty()) {
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      if (bodies[b].name == name) return b;
    }
    throw Error(fmt::format("{}: no [[bodies]] entry is named '{}', so there is nothing to sweep",
                            setup.config_path, name));
  }
  if (bodies.size() == 1) return 0;
  throw Error(fmt::format(
      "{}: {} to sweep: name the body with [sweep] body = \"...\" or --body", setup.config_path,
      bodies.empty() ? "the config has no [[bodies]]" : "the config has several [[bodies]]"));
}

std::vector<double> swept_speeds(const DemSetup& setup, const std::vector<double>& requested) {
  const std::vector<double> rpm = requested.empty() ? setup.sweep.rpm : requested;
  if (rpm.empty()) {
    throw Error(
        fmt::format("{}: no speeds to sweep: give --rpm 30,45,60 or [sweep] rpm = [30, 45, 60]",
                    setup.config_path));
  }
  for (std::size_t i = 0; i < rpm.size(); ++i) {
    if (!std::isfinite(rpm[i])) throw Error(fmt::format("sweep: speed {} is not a number", rpm[i]));
    for (std::size_t j = 0; j < i; ++j) {
      if (sweep_run_folder(rpm[j]) == sweep_run_folder(rpm[i])) {
        throw Error(fmt::format(
            "sweep: {:g} rpm is listed twice (both runs would share one folder)", rpm[i]));
      }
    }
  }
  return rpm;
}

}  // namespace

std::string sweep_table(const SweepResult& sweep) {
  std::string text = fmt::format("# helica sweep of {} (body {}): steady means of the loads on the body\n",
                                 sweep.config_path, sweep.body);
  for (std::size_t c = 0; c < sweep_columns().size(); ++c) text += (c ? "," : "") + sweep_columns()[c];
  text += '\n';
  for (const SweepRun& run : sweep.runs) {
    if (!run.body) continue;  // failed runs are listed in sweep.json only
    const BodyLoadSummary& b = *run.body;
    const double values[] = {run.rpm,          b.thrust.mean,      b.thrust.stddev,
                             b.vertical_force.mean, b.axis_torque.mean, b.power.mean};
    for (double v : values) text += fmt::format("{},", v);  // shortest round-trip form
    text += b.steady() ? "1" : "0";
    // RFT beside the run (nan where it does not apply: see sweep.json's runs[].body.rft.reason).
    const bool rft_ok = b.rft && b.rft->ok;
    for (double v : {rft_ok ? b.rft->thrust : std::nan(""), rft_ok ? b.rft->vertical_force : std::nan(""),
                     rft_ok ? b.rft->axis_torque : std::nan(""), rft_ok ? b.rft->power : std::nan("")}) {
      text += fmt::format(",{}", v);
    }
    text += '\n';
  }
  return text;
}

nlohmann::json sweep_json(const SweepResult& sweep) {
  const fs::path root(sweep.output);
  nlohmann::json j{{"job", "sweep"},
                   {"config", sweep.config_path},
                   {"config_hash", sweep.config_hash},
                   {"body", sweep.body},
                   {"bed_file", sweep.bed_file},
                   {"output", sweep.output},
                   {"rpm", sweep.rpm},
                   {"steady_analysis", steady_options_json(sweep.steady_analysis)},
                   {"columns", sweep_columns()},
                   {"table", (root / "sweep.csv").string()},
                   {"runs", nlohmann::json::array()}};
  for (const SweepRun& run : sweep.runs) {
    nlohmann::json entry{{"rpm", run.rpm}, {"folder", run.folder}, {"status", run.status}};
    if (run.status != "failed" || run.body) {
      entry["restarted"] = run.restarted;
      entry["wall_seconds"] = run.wall_seconds;
    }
    if (run.body) {
      entry["body"] = body_load_summary_json(*run.body);
      entry["simulated_s"] = run.simulated_s;
    }
    if (!run.error.empty()) entry["error"] = run.error;
    j["runs"].push_back(entry);
  }
  if (!sweep.runs.empty()) j["failed_runs"] = sweep.failed_runs;
  return j;
}

SweepResult run_sweep(const DemSetup& setup, const SweepOptions& options) {
  const std::size_t body = swept_body(setup, options.body);
  const std::vector<double> speeds = swept_speeds(setup, options.rpm);
  const fs::path root(setup.output.directory);
  // Over several ranks each run is divided among them (run_job); rank 0 writes the tables.
  const Ranks* ranks = options.run.ranks && options.run.ranks->size() > 1 ? options.run.ranks : nullptr;
  const bool quiet = options.run.quiet || (ranks && !ranks->root());
  agreed(ranks, true, [&] { create_folder(root.string()); });
  SweepResult sweep;
  sweep.config_path = setup.config_path;
  sweep.config_hash = setup.config_hash;
  sweep.body = setup.model.mesh_bodies[body].name;
  sweep.bed_file = setup.bed.file;
  sweep.output = root.string();
  sweep.rpm = speeds;
  sweep.steady_analysis = setup.steady;
  for (std::size_t i = 0; i < speeds.size(); ++i) {
    DemSetup run = setup;
    run.model.mesh_bodies[body].motion.rpm = speeds[i];
    run.output.directory = (root / sweep_run_folder(speeds[i])).string();
    // The run differs from the config in its speed: a plain `helica run --restart` of the
    // config must not continue it, so its hash says so.
    run.config_hash = fmt::format("{}+{}_rpm={}", setup.config_hash, sweep.body, speeds[i]);
    RunOptions ro = options.run;
    ro.rebuild_bed = options.run.rebuild_bed && i == 0;
    ro.restart = options.run.restart && fs::exists(fs::path(run.output.directory) / "checkpoint.ckpt");
    if (!quiet) {
      std::fprintf(stderr, "sweep: run %zu of %zu, %s at %g rpm -> %s%s\n", i + 1, speeds.size(),
                   sweep.body.c_str(), speeds[i], run.output.directory.c_str(), ro.restart ? " (restart)" : "");
    }
    SweepRun entry;
    entry.rpm = speeds[i];
    entry.folder = run.output.directory;
    try {
      const RunResult result = run_job(run, ro);
      if (result.status == RunStatus::interrupted) {
        throw Interrupted(fmt::format("the sweep stopped in its run at {} rpm, whose checkpoint is written; "
                                      "`helica sweep --restart` continues it and the runs after it",
                                      speeds[i]));
      }
      entry.status = run_status_name(result.status);
      entry.restarted = result.restarted;
      entry.wall_seconds = result.timing.wall_seconds;
      if (const BodyLoadSummary* b = result.body(sweep.body)) {
        entry.body = *b;
        // Since the motion started (a restarted run's own span is only part of it).
        entry.simulated_s = result.end_time - b->motion_start;
      } else {
        entry.error = result.bodies_error.empty() ? std::string("no body loads in the run summary") : result.bodies_error;
        ++sweep.failed_runs;
      }
    } catch (const Error& e) {
      entry.status = "failed";
      entry.error = e.what();
      ++sweep.failed_runs;
      if (!quiet) std::fprintf(stderr, "sweep: the run at %g rpm failed: %s\n", speeds[i], e.what());
    }
    sweep.runs.push_back(std::move(entry));
    agreed(ranks, true, [&] {
      write_file_atomic((root / "sweep.csv").string(), sweep_table(sweep));
      write_json_atomic((root / "sweep.json").string(), sweep_json(sweep));
    });
  }
  return sweep;
}

}  // namespace helica
