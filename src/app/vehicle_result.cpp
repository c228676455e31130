#include "app/vehicle_result.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <fmt/format.h>

#include "analysis/steady_json.hpp"
#include "core/error.hpp"

namespace helica {

namespace {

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

VehicleResult vehicle_result(const SeriesRecord& s, const std::vector<VehicleMotorInfo>& motors,
                             const SteadyOptions& steady, double craft_mass_kg, double bed_surface_z) {
  if (s.rows.size() < 3) throw Error("too few rows in the time series for a vehicle summary");
  const auto t = s.column("time_s");
  // The craft is judged from the first row the vehicle columns exist (restarts keep them).
  const auto v_fwd = s.column("vehicle_v_forward_m_s");
  std::vector<double> power(t.size(), 0.0);
  for (const auto& m : motors) {
    const auto p = s.column(m.body + "_motor_power_W");
    for (std::size_t i = 0; i < t.size(); ++i) power[i] += p[i];
  }
  VehicleResult v;
  v.steady_velocity = detect_steady(t, v_fwd, steady);
  v.steady_power = detect_steady(t, power, steady);
  const SteadyResult& sv = v.steady_velocity;
  const SteadyResult& sp = v.steady_power;
  v.steady = sv.steady && sp.steady;
  const double t_end = t.back();
  double t0 = v.steady ? std::max(sv.t_start, sp.t_start) : t.front();
  t0 = std::max(t0, t_end - steady.average_last_s);
  if (!(t_end > t0)) t0 = t.front();
  v.window_start = t0;
  v.window_end = t_end;

  const auto forward = s.column("vehicle_forward_m");
  const auto lateral = s.column("vehicle_lateral_m");
  v.velocity = linear_fit_slope(t, forward, t0, t_end);
  v.lateral_velocity = linear_fit_slope(t, lateral, t0, t_end);
  double no_slip = 0;
  int with_advance = 0;
  std::string saturated_words;
  for (const auto& m : motors) {
    VehicleMotorResult mr;
    mr.body = m.body;
    mr.kind = m.kind;
    mr.set_speed = m.set_speed;
    std::tie(mr.speed, mr.speed_sd) = mean_sd(t, s.column(m.body + "_speed_rad_s"), t0, t_end);
    std::tie(mr.torque, mr.torque_sd) = mean_sd(t, s.column(m.body + "_motor_torque_Nm"), t0, t_end);
    std::tie(mr.power, mr.power_sd) = mean_sd(t, s.column(m.body + "_motor_power_W"), t0, t_end);
    std::tie(mr.sinkage, mr.sinkage_sd) = mean_sd(t, s.column(m.body + "_sinkage_m"), t0, t_end);
    // Series written before the saturated time was recorded lack the column.
    if (s.has(m.body + "_motor_saturated_s")) {
      const auto sat = s.column(m.body + "_motor_saturated_s");
      const auto [in_window, span] = cumulative_change(t, sat, t0, t_end);
      const double fraction = span > 0 ? std::clamp(in_window / span, 0.0, 1.0) : 0.0;
      mr.saturated_fraction = fraction;
      mr.saturated_s = sat.back();
      v.motor_saturated_fraction = std::max(v.motor_saturated_fraction, fraction);
      if (fraction > 0) {
        saturated_words += fmt::format("{}{} {:.3g} %", saturated_words.empty() ? "" : ", ", m.body, 100 * fraction);
      }
    }
    if (m.advance_per_radian > 0) {
      const double vns = m.advance_per_radian * std::abs(mr.speed);
      mr.no_slip_velocity = vns;
      no_slip += vns;
      ++with_advance;
    }
    v.motors.push_back(std::move(mr));
  }
  std::tie(v.sinkage, v.sinkage_sd) = mean_sd(t, s.column("vehicle_sinkage_m"), t0, t_end);
  v.pitch_deg = mean_sd(t, s.column("vehicle_pitch_deg"), t0, t_end).first;
  v.roll_deg = mean_sd(t, s.column("vehicle_roll_deg"), t0, t_end).first;
  std::tie(v.total_power, v.total_power_sd) = mean_sd(t, power, t0, t_end);
  v.craft_mass = craft_mass_kg;
  v.bed_surface_z = bed_surface_z;
  if (with_advance > 0) {
    no_slip /= with_advance;
    v.no_slip_velocity = no_slip;
    v.velocity_ratio = no_slip > 0 ? v.velocity / no_slip : 0.0;
    v.slip = no_slip > 0 ? 1.0 - v.velocity / no_slip : 0.0;
  }
  v.criterion = steady;
  std::string tolerance_words = fmt::format("{:.3g} %", 100 * steady.tolerance);
  if (steady.noise_sigmas > 0) {
    // Say what the fixed criterion alone would have concluded, so the two are never confused.
    SteadyOptions fixed = steady;
    fixed.noise_sigmas = 0;
    const bool fixed_steady = detect_steady(t, v_fwd, fixed).steady && detect_steady(t, power, fixed).steady;
    v.steady_at_fixed_tolerance = fixed_steady;
    tolerance_words = fmt::format("the noise-scaled tolerance (speed {:.3g} %, power {:.3g} %; fixed {:.3g} %: {})",
                                  100 * sv.applied_tolerance, 100 * sp.applied_tolerance, 100 * steady.tolerance,
                                  fixed_steady ? "steady" : "not steady");
  }
  v.note = v.steady ? fmt::format("steady under {}; averages over the last {:.3g} s of the steady window",
                                  tolerance_words, t_end - t0)
                    : fmt::format("NOT steady (speed or power still change by more than {} per {:.3g} s "
                                  "window); averages over the record's last {:.3g} s for information only",
                                  tolerance_words, steady.window_s, t_end - t0);
  if (!saturated_words.empty()) {
    v.note += fmt::format("; motors at max_motor_torque for part of the averaged span ({}): the speed was not "
                          "held there",
                          saturated_words);
  }
  return v;
}

VehicleResult vehicle_result_from_json(const nlohmann::json& j) {
  VehicleResult v;
  v.steady = j.at("steady").get<bool>();
  v.window_start = json_number(j.at("window"), "t_start_s");
  v.window_end = json_number(j.at("window"), "t_end_s");
  v.velocity = json_number(j, "velocity_m_s");
  v.lateral_velocity = json_number(j, "lateral_velocity_m_s");
  v.sinkage = json_number(j, "sinkage_m");
  v.sinkage_sd = json_number(j, "sinkage_sd_m");
  v.pitch_deg = json_number(j, "pitch_deg");
  v.roll_deg = json_number(j, "roll_deg");
  v.total_power = json_number(j, "total_power_W");
  v.total_power_sd = json_number(j, "total_power_sd_W");
  v.craft_mass = json_number(j, "craft_mass_kg");
  v.bed_surface_z = json_number(j, "bed_surface_z_m");
  for (const auto& mj : j.at("motors")) {
    VehicleMotorResult m;
    m.body = mj.at("body").get<std::string>();
    m.kind = body_kind_named(mj.at("kind").get<std::string>()).value_or(BodyKind::mesh);
    m.set_speed = json_number(mj, "set_speed_rad_s");
    m.speed = json_number(mj, "speed_rad_s");
    m.speed_sd = json_number(mj, "speed_sd_rad_s");
    m.torque = json_number(mj, "torque_N_m");
    m.torque_sd = json_number(mj, "torque_sd_N_m");
    m.power = json_number(mj, "power_W");
    m.power_sd = json_number(mj, "power_sd_W");
    m.sinkage = json_number(mj, "sinkage_m");
    m.sinkage_sd = json_number(mj, "sinkage_sd_m");
    if (mj.contains("saturated_fraction")) {
      m.saturated_fraction = json_number(mj, "saturated_fraction");
      m.saturated_s = json_number(mj, "saturated_s");
    }
    if (mj.contains("no_slip_velocity_m_s")) m.no_slip_velocity = json_number(mj, "no_slip_velocity_m_s");
    v.motors.push_back(std::move(m));
  }
  v.steady_velocity = steady_from_json(j.at("steady_velocity"), "m_s");
  v.steady_power = steady_from_json(j.at("steady_power"), "W");
  if (j.contains("no_slip_velocity_m_s")) {
    v.no_slip_velocity = json_number(j, "no_slip_velocity_m_s");
    v.velocity_ratio = json_number(j, "velocity_ratio");
    v.slip = json_number(j, "slip");
  }
  v.criterion = steady_options_from_json(j.at("criterion"));
  if (j.contains("steady_at_fixed_tolerance")) v.steady_at_fixed_tolerance = j.at("steady_at_fixed_tolerance").get<bool>();
  v.note = j.at("note").get<std::string>();
  v.motor_saturated_fraction = json_number(j, "motor_saturated_fraction");
  if (j.contains("rft")) v.rft = vehicle_rft_from_json(j.at("rft"));
  if (j.contains("figures")) v.figures = j.at("figures").get<std::vector<std::string>>();
  v.figure_note = j.value("figure_note", std::string());
  return v;
}

nlohmann::json vehicle_result_json(const VehicleResult& v) {
  nlohmann::json motors = nlohmann::json::array();
  for (const VehicleMotorResult& m : v.motors) {
    nlohmann::json mj{{"body", m.body},       {"kind", body_kind_name(m.kind)},         {"set_speed_rad_s", m.set_speed},
                      {"speed_rad_s", m.speed}, {"speed_sd_rad_s", m.speed_sd}, {"torque_N_m", m.torque},
                      {"torque_sd_N_m", m.torque_sd}, {"power_W", m.power}, {"power_sd_W", m.power_sd},
                      {"sinkage_m", m.sinkage}, {"sinkage_sd_m", m.sinkage_sd}};
    if (m.saturated_fraction) {
      mj["saturated_fraction"] = *m.saturated_fraction;
      mj["saturated_s"] = m.saturated_s;
    }
    if (m.no_slip_velocity) mj["no_slip_velocity_m_s"] = *m.no_slip_velocity;
    motors.push_back(mj);
  }
  nlohmann::json j{{"steady", v.steady},
                   {"window", {{"t_start_s", v.window_start}, {"t_end_s", v.window_end}}},
                   {"velocity_m_s", v.velocity},
                   {"lateral_velocity_m_s", v.lateral_velocity},
                   {"sinkage_m", v.sinkage},
                   {"sinkage_sd_m", v.sinkage_sd},
                   {"pitch_deg", v.pitch_deg},
                   {"roll_deg", v.roll_deg},
                   {"total_power_W", v.total_power},
                   {"total_power_sd_W", v.total_power_sd},
                   {"craft_mass_kg", v.craft_mass},
                   {"bed_surface_z_m", v.bed_surface_z},
                   {"motors", motors},
                   {"steady_velocity", steady_to_json(v.steady_velocity, "m_s")},
                   {"steady_power", steady_to_json(v.steady_power, "W")}};
  if (v.no_slip_velocity) {
    j["no_slip_velocity_m_s"] = *v.no_slip_velocity;
    j["velocity_ratio"] = *v.velocity_ratio;
    j["slip"] = *v.slip;
  }
  j["criterion"] = steady_options_json(v.criterion);
  if (v.steady_at_fixed_tolerance) j["steady_at_fixed_tolerance"] = *v.steady_at_fixed_tolerance;
  j["note"] = v.note;
  j["motor_saturated_fraction"] = v.motor_saturated_fraction;
  if (v.rft) j["rft"] = vehicle_rft_json(*v.rft);
  if (!v.figures.empty()) j["figures"] = v.figures;
  if (!v.figure_note.empty()) j["figure_note"] = v.figure_note;
  return j;
}

}  // namespace helica
