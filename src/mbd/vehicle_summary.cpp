#include "mbd/vehicle_summary.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "analysis/steady_json.hpp"
#include "core/error.hpp"
#include "io/csv.hpp"

namespace helica {

namespace {

struct Series {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  std::vector<double> column(const std::string& path, const std::string& name) const {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) throw Error(fmt::format("{}: no column '{}'", path, name));
    const auto c = static_cast<std::size_t>(it - names.begin());
    std::vector<double> out;
    out.reserve(rows.size());
    for (const auto& r : rows) out.push_back(r[c]);
    return out;
  }
  bool has(const std::string& name) const { return std::find(names.begin(), names.end(), name) != names.end(); }
};

// Change of a cumulative column over the rows with t0 <= t <= t1, and the time it spans.
std::pair<double, double> cumulative_change(const std::vector<double>& t, const std::vector<double>& y, double t0,
                                            double t1) {
  std::size_t first = t.size(), last = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t0 || t[i] > t1) continue;
    first = std::min(first, i);
    last = i;
  }
  if (first >= last) return {0.0, 0.0};
  return {y[last] - y[first], t[last] - t[first]};
}

// Mean and sample standard deviation of y over t0 <= t <= t1.
std::pair<double, double> mean_sd(const std::vector<double>& t, const std::vector<double>& y, double t0, double t1) {
  double s = 0, s2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t0 || t[i] > t1) continue;
    s += y[i];
    ++n;
  }
  if (n == 0) return {0.0, 0.0};
  const double m = s / static_cast<double>(n);
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= t0 && t[i] <= t1) s2 += (y[i] - m) * (y[i] - m);
  }
  return {m, n > 1 ? std::sqrt(s2 / static_cast<double>(n - 1)) : 0.0};
}

}  // namespace

nlohmann::json vehicle_summary(const std::string& path, const std::vector<MotorSummaryInfo>& motors,
                               const SteadyOptions& steady, double craft_mass_kg, double bed_surface_z) {
  Series s;
  s.rows = read_time_series(path, &s.names);
  if (s.rows.size() < 3) throw Error(fmt::format("{}: too few rows for a vehicle summary", path));
  const auto t = s.column(path, "time_s");
  // The craft is judged from the first row the vehicle columns exist (restarts keep them).
  const auto v_fwd = s.column(path, "vehicle_v_forward_m_s");
  std::vector<double> power(t.size(), 0.0);
  for (const auto& m : motors) {
    const auto p = s.column(path, m.body + "_motor_power_W");
    for (std::size_t i = 0; i < t.size(); ++i) power[i] += p[i];
  }
  const SteadyResult sv = detect_steady(t, v_fwd, steady);
  const SteadyResult sp = detect_steady(t, power, steady);
  const bool is_steady = sv.steady && sp.steady;
  const double t_end = t.back();
  double t0 = is_steady ? std::max(sv.t_start, sp.t_start) : t.front();
  t0 = std::max(t0, t_end - steady.average_last_s);
  if (!(t_end > t0)) t0 = t.front();

  const auto forward = s.column(path, "vehicle_forward_m");
  const auto lateral = s.column(path, "vehicle_lateral_m");
  const double velocity = linear_fit_slope(t, forward, t0, t_end);
  const double lateral_velocity = linear_fit_slope(t, lateral, t0, t_end);
  nlohmann::json motors_json = nlohmann::json::array();
  double no_slip = 0;
  int with_advance = 0;
  double saturated_most = 0;  // the largest motor's fraction of the window at its torque limit
  std::string saturated_words;
  for (const auto& m : motors) {
    const auto [w, w_sd] = mean_sd(t, s.column(path, m.body + "_speed_rad_s"), t0, t_end);
    const auto [tq, tq_sd] = mean_sd(t, s.column(path, m.body + "_motor_torque_Nm"), t0, t_end);
    const auto [p, p_sd] = mean_sd(t, s.column(path, m.body + "_motor_power_W"), t0, t_end);
    const auto [z, z_sd] = mean_sd(t, s.column(path, m.body + "_sinkage_m"), t0, t_end);
    nlohmann::json mj{{"body", m.body}, {"kind", m.kind}, {"set_speed_rad_s", m.set_speed},
                      {"speed_rad_s", w},   {"speed_sd_rad_s", w_sd}, {"torque_N_m", tq}, {"torque_sd_N_m", tq_sd},
                      {"power_W", p},       {"power_sd_W", p_sd},     {"sinkage_m", z}, {"sinkage_sd_m", z_sd}};
    // Series written before the saturated time was recorded lack the column.
    if (s.has(m.body + "_motor_saturated_s")) {
      const auto sat = s.column(path, m.body + "_motor_saturated_s");
      const auto [in_window, span] = cumulative_change(t, sat, t0, t_end);
      const double fraction = span > 0 ? std::clamp(in_window / span, 0.0, 1.0) : 0.0;
      mj["saturated_fraction"] = fraction;
      mj["saturated_s"] = sat.back();
      saturated_most = std::max(saturated_most, fraction);
      if (fraction > 0) {
        saturated_words += fmt::format("{}{} {:.3g} %", saturated_words.empty() ? "" : ", ", m.body, 100 * fraction);
      }
    }
    if (m.advance_per_radian > 0) {
      const double vns = m.advance_per_radian * std::abs(w);
      mj["no_slip_velocity_m_s"] = vns;
      no_slip += vns;
      ++with_advance;
    }
    motors_json.push_back(mj);
  }
  const auto [sink, sink_sd] = mean_sd(t, s.column(path, "vehicle_sinkage_m"), t0, t_end);
  const auto [pitch, pitch_sd] = mean_sd(t, s.column(path, "vehicle_pitch_deg"), t0, t_end);
  const auto [roll, roll_sd] = mean_sd(t, s.column(path, "vehicle_roll_deg"), t0, t_end);
  const auto [ptot, ptot_sd] = mean_sd(t, power, t0, t_end);
  nlohmann::json j{{"steady", is_steady},
                   {"window", {{"t_start_s", t0}, {"t_end_s", t_end}}},
                   {"velocity_m_s", velocity},
                   {"lateral_velocity_m_s", lateral_velocity},
                   {"sinkage_m", sink},
                   {"sinkage_sd_m", sink_sd},
                   {"pitch_deg", pitch},
                   {"roll_deg", roll},
                   {"total_power_W", ptot},
                   {"total_power_sd_W", ptot_sd},
                   {"craft_mass_kg", craft_mass_kg},
                   {"bed_surface_z_m", bed_surface_z},
                   {"motors", motors_json},
                   {"steady_velocity", steady_to_json(sv, "m_s")},
                   {"steady_power", steady_to_json(sp, "W")}};
  if (with_advance > 0) {
    no_slip /= with_advance;
    j["no_slip_velocity_m_s"] = no_slip;
    j["velocity_ratio"] = no_slip > 0 ? velocity / no_slip : 0.0;
    j["slip"] = no_slip > 0 ? 1.0 - velocity / no_slip : 0.0;
  }
  j["criterion"] = steady_options_json(steady);
  const bool noise_scaled = steady.noise_sigmas > 0;
  std::string tolerance_words = fmt::format("{:.3g} %", 100 * steady.tolerance);
  if (noise_scaled) {
    // Say what the fixed criterion alone would have concluded, so the two are never confused.
    SteadyOptions fixed = steady;
    fixed.noise_sigmas = 0;
    const bool fixed_steady = detect_steady(t, v_fwd, fixed).steady && detect_steady(t, power, fixed).steady;
    j["steady_at_fixed_tolerance"] = fixed_steady;
    tolerance_words = fmt::format("the noise-scaled tolerance (speed {:.3g} %, power {:.3g} %; fixed {:.3g} %: {})",
                                  100 * sv.applied_tolerance, 100 * sp.applied_tolerance, 100 * steady.tolerance,
                                  fixed_steady ? "steady" : "not steady");
  }
  j["note"] = is_steady ? fmt::format("steady under {}; averages over the last {:.3g} s of the steady window",
                                      tolerance_words, t_end - t0)
                        : fmt::format("NOT steady (speed or power still change by more than {} per {:.3g} s "
                                      "window); averages over the record's last {:.3g} s for information only",
                                      tolerance_words, steady.window_s, t_end - t0);
  j["motor_saturated_fraction"] = saturated_most;
  if (!saturated_words.empty()) {
    j["note"] = j["note"].get<std::string>() +
                fmt::format("; motors at max_motor_torque for part of the averaged span ({}): the speed was not "
                            "held there",
                            saturated_words);
  }
  (void)pitch_sd;
  (void)roll_sd;
  return j;
}

}  // namespace helica
