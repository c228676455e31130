#include "mbd/vehicle_plot.hpp"

#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/summary.hpp"
#include "scaling/plot.hpp"

namespace helica {

namespace {

double number_or_nan(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

// Finite numbers only: JSON has no NaN, the script reads null as "not given".
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::vector<std::string> summary_lines(const nlohmann::json& v) {
  std::vector<std::string> lines;
  lines.push_back(v.value("steady", false) ? "steady" : "NOT steady (for information only)");
  lines.push_back(fmt::format("window {:.4g} - {:.4g} s", v["window"]["t_start_s"].get<double>(),
                              v["window"]["t_end_s"].get<double>()));
  lines.push_back(fmt::format("velocity {:.4g} m/s (lateral {:.3g})", number_or_nan(v, "velocity_m_s"),
                              number_or_nan(v, "lateral_velocity_m_s")));
  if (v.contains("slip")) {
    lines.push_back(fmt::format("no-slip {:.4g} m/s, slip {:.3g}", number_or_nan(v, "no_slip_velocity_m_s"),
                                number_or_nan(v, "slip")));
  }
  lines.push_back(fmt::format("sinkage {:.3g} mm, pitch {:.3g} deg, roll {:.3g} deg",
                              1000 * number_or_nan(v, "sinkage_m"), number_or_nan(v, "pitch_deg"),
                              number_or_nan(v, "roll_deg")));
  lines.push_back(fmt::format("total power {:.4g} W, craft {:.4g} kg", number_or_nan(v, "total_power_W"),
                              number_or_nan(v, "craft_mass_kg")));
  for (const auto& m : v["motors"]) {
    lines.push_back(fmt::format("{}: {:.4g} rad/s, {:.4g} N m, {:.4g} W", m["body"].get<std::string>(),
                                number_or_nan(m, "speed_rad_s"), number_or_nan(m, "torque_N_m"),
                                number_or_nan(m, "power_W")));
  }
  return lines;
}

}  // namespace

std::vector<std::string> write_vehicle_figure(const std::string& series_path, const nlohmann::json& vehicle,
                                              const std::string& prefix, const std::string& title,
                                              const std::string& python) {
  if (vehicle.contains("error") || !vehicle.contains("window") || !vehicle.contains("motors")) {
    throw Error(fmt::format("vehicle figure: no vehicle summary to draw ({})",
                            vehicle.value("error", std::string("no window or motors"))));
  }
  nlohmann::json motors = nlohmann::json::array();
  for (const auto& m : vehicle["motors"]) motors.push_back({{"body", m["body"]}});
  const nlohmann::json spec{
      {"series", std::filesystem::absolute(series_path).string()},
      {"title", title},
      {"window", {vehicle["window"]["t_start_s"], vehicle["window"]["t_end_s"]}},
      {"steady", vehicle.value("steady", false)},
      {"motors", motors},
      {"velocity_m_s", finite_or_null(number_or_nan(vehicle, "velocity_m_s"))},
      {"no_slip_velocity_m_s", finite_or_null(number_or_nan(vehicle, "no_slip_velocity_m_s"))},
      {"summary_lines", summary_lines(vehicle)}};
  const std::string data = prefix + ".json";
  write_json_atomic(data, spec);
  scaling::run_plot_script(scaling::find_plot_script("plot_vehicle.py"), {data, prefix}, data,
                           python);
  return {prefix + ".png", prefix + ".svg"};
}

std::string add_vehicle_figure(nlohmann::json& summary, const std::string& run_dir, const std::string& title,
                               const std::string& python) {
  if (!summary.contains("vehicle") || summary["vehicle"].contains("error")) return {};
  namespace fs = std::filesystem;
  const fs::path dir(run_dir);
  std::string note;
  try {
    summary["vehicle"]["figures"] = write_vehicle_figure((dir / "series.csv").string(), summary["vehicle"],
                                                         (dir / "vehicle_series").string(), title, python);
    summary["vehicle"].erase("figure_note");
  } catch (const Error& e) {
    // A missing matplotlib costs the figure, not the run.
    note = e.what();
    summary["vehicle"]["figure_note"] = note;
    summary["vehicle"].erase("figures");
  }
  write_json_atomic((dir / "summary.json").string(), summary);
  return note;
}

}  // namespace helica
