#include "dem/sweep.hpp"

#include "analysis/steady_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/error.hpp"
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

double mean_of(const nlohmann::json& body, const char* quantity, const char* key) {
  const auto& q = body.at(quantity);
  return q.contains(key) && q[key].is_number() ? q[key].get<double>() : std::nan("");
}

std::string sweep_table(const nlohmann::json& sweep) {
  std::string text =
      fmt::format("# helica sweep of {} (body {}): steady means of the loads on the body\n",
                  sweep["config"].get<std::string>(), sweep["body"].get<std::string>());
  for (std::size_t c = 0; c < sweep_columns().size(); ++c)
    text += (c ? "," : "") + sweep_columns()[c];
  text += '\n';
  for (const auto& run : sweep["runs"]) {
    if (!run.contains("body")) continue;  // failed runs are listed in sweep.json only
    const auto& b = run["body"];
    const double values[] = {run["rpm"].get<double>(),
                             mean_of(b, "thrust", "mean_N"),
                             mean_of(b, "thrust", "stddev_N"),
                             mean_of(b, "vertical_force", "mean_N"),
                             mean_of(b, "axis_torque", "mean_N_m"),
                             mean_of(b, "power", "mean_W")};
    for (double v : values) text += fmt::format("{},", v);  // shortest round-trip form
    text += b.value("steady", false) ? "1" : "0";
    // RFT beside the run (nan where it does not apply: see sweep.json's runs[].body.rft.reason).
    const nlohmann::json rft = b.value("rft", nlohmann::json::object());
    const bool rft_ok = rft.value("status", "") == "ok";
    for (const char* key : {"thrust_N", "vertical_force_N", "axis_torque_N_m", "power_W"}) {
      text += fmt::format(",{}", rft_ok && rft.contains(key) && rft[key].is_number() ? rft[key].get<double>()
                                                                                     : std::nan(""));
    }
    text += '\n';
  }
  return text;
}

}  // namespace

nlohmann::json run_sweep(const DemSetup& setup, const SweepOptions& options) {
  const std::size_t body = swept_body(setup, options.body);
  const std::vector<double> speeds = swept_speeds(setup, options.rpm);
  const fs::path root(setup.output.directory);
  fs::create_directories(root);
  const std::string body_name = setup.model.mesh_bodies[body].name;
  nlohmann::json sweep{{"job", "sweep"},
                       {"config", setup.config_path},
                       {"config_hash", setup.config_hash},
                       {"body", body_name},
                       {"bed_file", setup.bed.file},
                       {"output", root.string()},
                       {"rpm", speeds},
                       {"steady_analysis", steady_options_json(setup.steady)},
                       {"columns", sweep_columns()},
                       {"table", (root / "sweep.csv").string()},
                       {"runs", nlohmann::json::array()}};
  std::size_t failed = 0;
  for (std::size_t i = 0; i < speeds.size(); ++i) {
    DemSetup run = setup;
    run.model.mesh_bodies[body].motion.rpm = speeds[i];
    run.output.directory = (root / sweep_run_folder(speeds[i])).string();
    // The run differs from the config in its speed: a plain `helica run --restart` of the
    // config must not continue it, so its hash says so.
    run.config_hash = fmt::format("{}+{}_rpm={}", setup.config_hash, body_name, speeds[i]);
    RunOptions ro = options.run;
    ro.rebuild_bed = options.run.rebuild_bed && i == 0;
    ro.restart =
        options.run.restart && fs::exists(fs::path(run.output.directory) / "checkpoint.ckpt");
    if (!ro.quiet) {
      std::fprintf(stderr, "sweep: run %zu of %zu, %s at %g rpm -> %s%s\n", i + 1, speeds.size(),
                   body_name.c_str(), speeds[i], run.output.directory.c_str(),
                   ro.restart ? " (restart)" : "");
    }
    nlohmann::json entry{{"rpm", speeds[i]}, {"folder", run.output.directory}};
    try {
      const nlohmann::json summary = run_dem(run, ro);
      entry["status"] = summary["status"];
      entry["restarted"] = summary["restarted"];
      entry["wall_seconds"] = summary["timing"]["wall_seconds"];
      const auto& results = summary["results"];
      if (results.contains("bodies") && results["bodies"].contains(body_name)) {
        entry["body"] = results["bodies"][body_name];
        // Since the motion started (a restarted run's own span is only part of it).
        entry["simulated_s"] =
            summary["time"]["end_s"].get<double>() - entry["body"]["motion_start_s"].get<double>();
      } else {
        entry["error"] =
            results.value("bodies_error", std::string("no body loads in the run summary"));
        ++failed;
      }
    } catch (const Error& e) {
      entry["status"] = "failed";
      entry["error"] = e.what();
      ++failed;
      if (!ro.quiet)
        std::fprintf(stderr, "sweep: the run at %g rpm failed: %s\n", speeds[i], e.what());
    }
    sweep["runs"].push_back(entry);
    sweep["failed_runs"] = failed;
    write_file_atomic((root / "sweep.csv").string(), sweep_table(sweep));
    write_json_atomic((root / "sweep.json").string(), sweep);
  }
  return sweep;
}

}  // namespace helica
