#include "app/body_load_summary.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "analysis/steady_json.hpp"
#include "core/error.hpp"

namespace helica {


std::vector<BodyLoadSummary> summarise_body_loads(const SeriesRecord& series, const std::vector<MeshBodySpec>& bodies,
                                                  const SteadyOptions& options) {
  std::vector<BodyLoadSummary> out;
  if (series.columns.empty() || series.columns.front() != "time_s") {
    throw Error("body load summary: the time series must start with the column 'time_s'");
  }
  const auto column_index = [&](const std::string& name) {
    if (!series.has(name)) {
      throw Error(fmt::format("body load summary: the time series has no column '{}' (was it written for "
                              "these bodies?)",
                              name));
    }
    return series.index(name);
  };
  for (const MeshBodySpec& b : bodies) {
    BodyLoadSummary s;
    s.name = b.name;
    s.axis = b.motion.axis_world.normalized();
    s.axis_point = b.motion.axis_point;
    s.rpm = b.motion.rpm;
    s.coupled = b.coupled;
    s.motion_start = b.motion_start;
    const std::string& n = b.name;
    const std::size_t fx = column_index(n + "_fx_N"),
                      fy = column_index(n + "_fy_N"),
                      fz = column_index(n + "_fz_N");
    const std::size_t torque = column_index(n + "_axis_torque_Nm");
    const std::size_t power = column_index(n + "_power_W");
    std::vector<std::size_t> slice_cols;
    for (std::size_t i = 0; i < b.slices.count; ++i) {
      slice_cols.push_back(column_index(fmt::format("{}_slice{}_axial_N", n, i)));
    }
    // Rows before the motion started describe the body at rest in the bed, not the stand.
    const double eps = 1e-12 * (1.0 + std::abs(s.motion_start));
    std::vector<double> t, thrust, vertical, tau, pw;
    std::vector<std::vector<double>> slices(slice_cols.size());
    for (const auto& row : series.rows) {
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
  if (s.rft) j["rft"] = rft_beside_body_json(*s.rft);
  return j;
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

}  // namespace

std::vector<std::string> BodyLoadSummary::unsteady_quantities() const {
  std::vector<std::string> out;
  const SteadyResult* results[] = {&thrust, &vertical_force, &axis_torque, &power};
  for (std::size_t q = 0; q < 4; ++q) {
    if (!results[q]->steady) out.push_back(kQuantities[q].key);
  }
  return out;
}

std::string format_body_load_summary(const BodyLoadSummary& s, const std::string& indent) {
  std::string text = s.coupled ? fmt::format("{}body {} (driven by the vehicle):\n", indent, s.name)
                               : fmt::format("{}body {} ({:g} rpm):\n", indent, s.name, s.rpm);
  const SteadyResult* results[] = {&s.thrust, &s.vertical_force, &s.axis_torque, &s.power};
  for (std::size_t k = 0; k < 4; ++k) {
    const SteadyResult& r = *results[k];
    text += fmt::format("{}  {:<15} {:>11.5g} {:<3} sd {:<10.4g} {} over [{:.4g}, {:.4g}] s\n", indent,
                        kQuantities[k].label, r.mean, kQuantities[k].unit, r.stddev,
                        r.steady ? "steady, mean" : "NOT steady, mean", r.average_from, r.t_end);
  }
  if (!s.slice_mean_axial.empty()) {
    std::string values;
    for (double v : s.slice_mean_axial) values += fmt::format(" {:.4g}", v);
    text += fmt::format("{}  axial force per slice (N, body axis {:.4g} -> {:.4g} m):{}\n", indent, s.slice_axial_min,
                        s.slice_axial_max, values);
  }
  if (s.rft) {
    const RftBesideBody& r = *s.rft;
    if (r.ok) {
      text += fmt::format("{}  RFT beside (at the start pose): thrust {:.4g} N, vertical {:.4g} N, axis torque {:.4g} N m, "
                          "power {:.4g} W\n",
                          indent, r.thrust, r.vertical_force, r.axis_torque, r.power);
    } else {
      text += fmt::format("{}  RFT beside: skipped ({})\n", indent, r.reason);
    }
  }
  return text;
}

}  // namespace helica
