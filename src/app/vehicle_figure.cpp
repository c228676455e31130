#include "app/vehicle_figure.hpp"

#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/summary.hpp"
#include "scaling/plot.hpp"

namespace helica {

namespace {

// Finite numbers only: JSON has no NaN, the script reads null as "not given".
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::vector<std::string> summary_lines(const VehicleResult& v) {
  std::vector<std::string> lines;
  lines.push_back(v.steady ? "steady" : "NOT steady (for information only)");
  lines.push_back(fmt::format("window {:.4g} - {:.4g} s", v.window_start, v.window_end));
  lines.push_back(fmt::format("velocity {:.4g} m/s (lateral {:.3g})", v.velocity, v.lateral_velocity));
  if (v.slip) lines.push_back(fmt::format("no-slip {:.4g} m/s, slip {:.3g}", *v.no_slip_velocity, *v.slip));
  lines.push_back(fmt::format("sinkage {:.3g} mm, pitch {:.3g} deg, roll {:.3g} deg", 1000 * v.sinkage, v.pitch_deg,
                              v.roll_deg));
  lines.push_back(fmt::format("total power {:.4g} W, craft {:.4g} kg", v.total_power, v.craft_mass));
  for (const VehicleMotorResult& m : v.motors) {
    lines.push_back(fmt::format("{}: {:.4g} rad/s, {:.4g} N m, {:.4g} W", m.body, m.speed, m.torque, m.power));
  }
  return lines;
}

}  // namespace

std::vector<std::string> write_vehicle_figure(const std::string& series_path, const VehicleResult& vehicle,
                                              const std::string& prefix, const std::string& title,
                                              const std::string& python) {
  nlohmann::json motors = nlohmann::json::array();
  for (const VehicleMotorResult& m : vehicle.motors) motors.push_back({{"body", m.body}});
  const nlohmann::json spec{
      {"series", std::filesystem::absolute(series_path).string()},
      {"title", title},
      {"window", {vehicle.window_start, vehicle.window_end}},
      {"steady", vehicle.steady},
      {"motors", motors},
      {"velocity_m_s", finite_or_null(vehicle.velocity)},
      {"no_slip_velocity_m_s", finite_or_null(vehicle.no_slip_velocity.value_or(std::nan("")))},
      {"summary_lines", summary_lines(vehicle)}};
  const std::string data = prefix + ".json";
  write_json_atomic(data, spec);
  scaling::run_plot_script(scaling::find_plot_script("plot_vehicle.py"), {data, prefix}, data,
                           python);
  return {prefix + ".png", prefix + ".svg"};
}

std::string add_vehicle_figure(RunResult& run, const std::string& title, const std::string& python) {
  if (!run.vehicle) return {};
  namespace fs = std::filesystem;
  const fs::path dir(run.output_directory);
  std::string note;
  VehicleResult& v = *run.vehicle;
  try {
    v.figures = write_vehicle_figure(run.series_path, v, (dir / "vehicle_series").string(), title, python);
    v.figure_note.clear();
  } catch (const Error& e) {
    // A missing matplotlib costs the figure, not the run.
    note = e.what();
    v.figure_note = note;
    v.figures.clear();
  }
  write_run_summary(run);
  return note;
}

}  // namespace helica
