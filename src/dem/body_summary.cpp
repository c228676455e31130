#include "dem/body_summary.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "analysis/steady_json.hpp"
#include "core/error.hpp"
#include "io/csv.hpp"

namespace helica {

namespace {

std::size_t column_index(const std::vector<std::string>& columns, const std::string& name) {
  const auto it = std::find(columns.begin(), columns.end(), name);
  if (it == columns.end()) {
    throw Error(
        fmt::format("body load summary: the time series has no column '{}' (was it written for "
                    "these bodies?)",
                    name));
  }
  return static_cast<std::size_t>(it - columns.begin());
}

}  // namespace

std::vector<BodyLoadSummary> summarise_body_loads(const std::vector<std::string>& columns,
                                                  const std::vector<std::vector<double>>& rows,
                                                  const std::vector<MeshBodySpec>& bodies,
                                                  const SteadyOptions& options) {
  std::vector<BodyLoadSummary> out;
  if (columns.empty() || columns.front() != "time_s") {
    throw Error("body load summary: the time series must start with the column 'time_s'");
  }
  for (const MeshBodySpec& b : bodies) {
    BodyLoadSummary s;
    s.name = b.name;
    s.axis = b.motion.axis_world.normalized();
    s.axis_point = b.motion.axis_point;
    s.rpm = b.motion.rpm;
    s.coupled = b.coupled;
    s.motion_start = b.motion_start;
    const std::string& n = b.name;
    const std::size_t fx = column_index(columns, n + "_fx_N"),
                      fy = column_index(columns, n + "_fy_N"),
                      fz = column_index(columns, n + "_fz_N");
    const std::size_t torque = column_index(columns, n + "_axis_torque_Nm");
    const std::size_t power = column_index(columns, n + "_power_W");
    std::vector<std::size_t> slice_cols;
    for (std::size_t i = 0; i < b.slices.count; ++i) {
      slice_cols.push_back(column_index(columns, fmt::format("{}_slice{}_axial_N", n, i)));
    }
    // Rows before the motion started describe the body at rest in the bed, not the stand.
    const double eps = 1e-12 * (1.0 + std::abs(s.motion_start));
    std::vector<double> t, thrust, vertical, tau, pw;
    std::vector<std::vector<double>> slices(slice_cols.size());
    for (const auto& row : rows) {
      if (std::isfinite(s.motion_start) && row[0] < s.motion_start - eps) continue;
      t.push_back(row[0]);
      const Vec3 f(row[fx], row[fy], row[fz]);
      thrust.push_back(f.dot(s.axis));
      vertical.push_back(f.z());
      tau.push_back(row[torque]);
      pw.push_back(row[power]);
      for (std::size_t i = 0; i < slice_cols.size(); ++i) slices[i].push_back(row[slice_cols[i]]);
    }
    s.thrust = detect_steady(t, thrust, options);
    s.vertical_force = detect_steady(t, vertical, options);
    s.axis_torque = detect_steady(t, tau, options);
    s.power = detect_steady(t, pw, options);
    // Slices over the samples behind the thrust mean, so that they add up to it (plus the
    // part outside the slices).
    for (const auto& y : slices) {
      double sum = 0;
      const std::size_t first = s.thrust.first_sample;
      for (std::size_t k = first; k < y.size(); ++k) sum += y[k];
      s.slice_mean_axial.push_back(y.size() > first ? sum / static_cast<double>(y.size() - first)
                                                    : std::nan(""));
    }
    s.slice_axial_min = b.slices.axial_min;
    s.slice_axial_max = b.slices.axial_max;
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<BodyLoadSummary> summarise_body_loads_file(const std::string& series_path,
                                                       const std::vector<MeshBodySpec>& bodies,
                                                       const SteadyOptions& options) {
  std::vector<std::string> columns;
  const auto rows = read_time_series(series_path, &columns);
  try {
    return summarise_body_loads(columns, rows, bodies, options);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", series_path, e.what()));
  }
}

nlohmann::json body_load_summary_json(const BodyLoadSummary& s) {
  nlohmann::json j;
  j["axis"] = {s.axis.x(), s.axis.y(), s.axis.z()};
  j["axis_point_m"] = {s.axis_point.x(), s.axis_point.y(), s.axis_point.z()};
  j["rpm"] = s.rpm;
  j["coupled"] = s.coupled;
  j["motion_start_s"] = s.motion_start;
  j["steady"] = s.steady();
  j["thrust"] = steady_to_json(s.thrust, "N");
  j["vertical_force"] = steady_to_json(s.vertical_force, "N");
  j["axis_torque"] = steady_to_json(s.axis_torque, "N_m");
  j["power"] = steady_to_json(s.power, "W");
  if (!s.slice_mean_axial.empty()) {
    j["slices"] = {{"count", s.slice_mean_axial.size()},
                   {"axial_min_m", s.slice_axial_min},
                   {"axial_max_m", s.slice_axial_max},
                   {"mean_axial_N", s.slice_mean_axial},
                   {"average_from_s", s.thrust.average_from},
                   {"t_end_s", s.thrust.t_end},
                   {"samples", s.thrust.samples}};
  }
  return j;
}

void add_body_load_summary(nlohmann::json& summary, const std::string& series_path,
                           const std::vector<MeshBodySpec>& bodies, const SteadyOptions& options) {
  if (bodies.empty()) return;
  summary["results"]["steady_analysis"] = steady_options_json(options);
  try {
    nlohmann::json all = nlohmann::json::object();
    for (const BodyLoadSummary& s : summarise_body_loads_file(series_path, bodies, options)) {
      all[s.name] = body_load_summary_json(s);
    }
    summary["results"]["bodies"] = all;
  } catch (const Error& e) {
    summary["results"]["bodies_error"] = e.what();
  }
}

namespace {

// The order and labels the summaries are printed in, with the unit suffix of their keys.
struct QuantityLabel {
  const char* key;
  const char* label;
  const char* unit_key;
  const char* unit;
};
constexpr QuantityLabel kQuantities[] = {{"thrust", "axial thrust", "N", "N"},
                                         {"vertical_force", "vertical force", "N", "N"},
                                         {"axis_torque", "axis torque", "N_m", "N m"},
                                         {"power", "drive power", "W", "W"}};

double number_or_nan(const nlohmann::json& j, const std::string& key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

}  // namespace

std::string format_body_load_summary(const nlohmann::json& b, const std::string& name,
                                     const std::string& indent) {
  std::string text = b.value("coupled", false)
                         ? fmt::format("{}body {} (driven by the vehicle):\n", indent, name)
                         : fmt::format("{}body {} ({:g} rpm):\n", indent, name, number_or_nan(b, "rpm"));
  for (const auto& q : kQuantities) {
    if (!b.contains(q.key)) continue;
    const auto& r = b[q.key];
    const bool steady = r.value("steady", false);
    text += fmt::format("{}  {:<15} {:>11.5g} {:<3} sd {:<10.4g} {} over [{:.4g}, {:.4g}] s\n",
                        indent, q.label, number_or_nan(r, fmt::format("mean_{}", q.unit_key)),
                        q.unit, number_or_nan(r, fmt::format("stddev_{}", q.unit_key)),
                        steady ? "steady, mean" : "NOT steady, mean",
                        number_or_nan(r, "average_from_s"), number_or_nan(r, "t_end_s"));
  }
  if (b.contains("slices")) {
    const auto& sl = b["slices"];
    std::string values;
    for (const auto& v : sl["mean_axial_N"]) {
      values += fmt::format(" {:.4g}", v.is_number() ? v.get<double>() : std::nan(""));
    }
    text += fmt::format("{}  axial force per slice (N, body axis {:.4g} -> {:.4g} m):{}\n", indent,
                        number_or_nan(sl, "axial_min_m"), number_or_nan(sl, "axial_max_m"), values);
  }
  if (b.contains("rft") && b["rft"].is_object()) {
    const auto& r = b["rft"];
    if (r.value("status", "") == "ok") {
      text += fmt::format("{}  RFT beside (at the start pose): thrust {:.4g} N, vertical {:.4g} N, axis torque {:.4g} N m, "
                          "power {:.4g} W\n",
                          indent, number_or_nan(r, "thrust_N"), number_or_nan(r, "vertical_force_N"),
                          number_or_nan(r, "axis_torque_N_m"), number_or_nan(r, "power_W"));
    } else {
      text += fmt::format("{}  RFT beside: skipped ({})\n", indent, r.value("reason", std::string("?")));
    }
  }
  return text;
}

std::vector<std::string> unsteady_quantities(const nlohmann::json& b) {
  std::vector<std::string> out;
  for (const auto& q : kQuantities) {
    if (b.contains(q.key) && !b[q.key].value("steady", false)) out.push_back(q.key);
  }
  return out;
}

}  // namespace helica
