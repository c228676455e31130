#include "app/study_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.hpp"
#include "io/csv.hpp"
#include "scaling/compare.hpp"

namespace helica {

namespace {

bool same_gravity(double a, double b) { return same_study_gravity(a, b); }
bool is_earth(double g) { return same_gravity(g, kStudyEarthGravity); }

std::string number_cell(double v) { return csv_number(v); }

double number_at(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

nlohmann::json fit_json(const scaling::LinearFit& f) {
  return {{"intercept", f.intercept}, {"slope_per_rad_s", f.slope}, {"r2", f.r2}, {"rmse", f.rmse},
          {"points", f.n},           {"omega_min_rad_s", f.x_min}, {"omega_max_rad_s", f.x_max}};
}

nlohmann::json fits_json(const scaling::FitSet& f) {
  nlohmann::json j{{"power_W", fit_json(f.power)}};
  if (f.velocity) j["velocity_m_s"] = fit_json(*f.velocity);
  return j;
}

// Runs at one or few speeds are compared run to run when the companion ran within this much
// of the law's speed (a study runs it at that speed; a listed speed may be rounded).
constexpr double kMatchedSpeedTolerance = 0.02;

std::size_t distinct_speeds(const std::vector<StudyPoint>& points) {
  std::set<double> s;
  for (const auto& p : points) s.insert(p.rpm);
  return s.size();
}

// The runs of some points as scaling::compare takes them; `motor` >= 0 takes that motor's
// power instead of the total.
std::vector<scaling::Run> scaling_runs(const std::vector<StudyPoint>& points, int motor = -1) {
  std::vector<scaling::Run> runs;
  for (const auto& p : points) {
    const double power = motor < 0 ? p.power_W
                         : static_cast<std::size_t>(motor) < p.motor_power_W.size()
                             ? p.motor_power_W[static_cast<std::size_t>(motor)]
                             : std::nan("");
    runs.push_back({p.design, rpm_to_rad_s(p.rpm), power, p.velocity_m_s, "",
                    fmt::format("{} at {}, {:g} rpm", p.design, p.gravity_label, p.rpm)});
  }
  return runs;
}

bool all_steady(const std::vector<StudyPoint>& a, const std::vector<StudyPoint>& b) {
  const auto steady = [](const StudyPoint& p) { return p.steady; };
  return std::all_of(a.begin(), a.end(), steady) && std::all_of(b.begin(), b.end(), steady);
}

std::vector<StudyPoint> points_of(const std::vector<StudyPoint>& points, const std::string& design, double gravity) {
  std::vector<StudyPoint> out;
  for (const auto& p : points) {
    if (p.design == design && same_gravity(p.gravity, gravity)) out.push_back(p);
  }
  return out;
}

std::set<std::size_t> replicates_of(const std::vector<StudyPoint>& points) {
  std::set<std::size_t> r;
  for (const auto& p : points) r.insert(p.replicate);
  return r;
}

std::vector<StudyPoint> replicate_points(const std::vector<StudyPoint>& points, std::size_t replicate) {
  std::vector<StudyPoint> out;
  std::copy_if(points.begin(), points.end(), std::back_inserter(out),
               [&](const StudyPoint& p) { return p.replicate == replicate; });
  return out;
}

// One point per design, gravity and speed: the means of its replicates' power, velocity and
// motor powers, steady when all of them are.
std::vector<StudyPoint> replicate_means(const std::vector<StudyPoint>& points) {
  std::vector<StudyPoint> means;
  std::vector<std::size_t> count;
  for (const auto& p : points) {
    const auto it = std::find_if(means.begin(), means.end(), [&](const StudyPoint& m) {
      return m.design == p.design && same_gravity(m.gravity, p.gravity) && m.rpm == p.rpm;
    });
    if (it == means.end()) {
      means.push_back(p);
      means.back().replicate = 0;
      count.push_back(1);
      continue;
    }
    it->power_W += p.power_W;
    it->velocity_m_s += p.velocity_m_s;
    it->steady = it->steady && p.steady;
    if (it->motor_power_W.size() < p.motor_power_W.size()) it->motor_power_W.resize(p.motor_power_W.size(), 0.0);
    for (std::size_t i = 0; i < p.motor_power_W.size(); ++i) it->motor_power_W[i] += p.motor_power_W[i];
    ++count[static_cast<std::size_t>(it - means.begin())];
  }
  for (std::size_t k = 0; k < means.size(); ++k) {
    const double n = static_cast<double>(count[k]);
    means[k].power_W /= n;
    means[k].velocity_m_s /= n;
    for (double& m : means[k].motor_power_W) m /= n;
  }
  return means;
}

// Gives the rows of `means` (the comparison of the replicates' means) the scatter of the same
// rows in `each` (one comparison per replicate): entries match by `entry_keys`, rows by position
// and `row_keys`. Adds "replicates" (how many replicate rows were found), <value>_sd (sample sd
// over them, from two) and power_error_sem / velocity_error_sem (sd / sqrt(n)).
void add_replicate_spread(nlohmann::json& means, const std::vector<nlohmann::json>& each,
                          const std::vector<const char*>& entry_keys, const std::vector<const char*>& row_keys,
                          const std::vector<const char*>& values) {
  const auto same = [](const nlohmann::json& a, const nlohmann::json& b, const std::vector<const char*>& keys) {
    for (const char* k : keys) {
      if (a.contains(k) != b.contains(k)) return false;
      if (!a.contains(k)) continue;
      if (a[k].is_number() && b[k].is_number()) {
        if (std::abs(a[k].get<double>() - b[k].get<double>()) > 1e-9 * std::abs(a[k].get<double>())) return false;
      } else if (a[k] != b[k]) {
        return false;
      }
    }
    return true;
  };
  for (auto& e : means["entries"]) {
    if (!e.contains("rows") || e["rows"].empty()) continue;
    std::vector<const nlohmann::json*> found;  // the same entry's rows in each replicate
    for (const auto& c : each) {
      for (const auto& o : c["entries"]) {
        if (same(e, o, entry_keys) && o.contains("rows") && o["rows"].size() == e["rows"].size() &&
            o.value("method", "") == e.value("method", "")) {
          found.push_back(&o["rows"]);
          break;
        }
      }
    }
    for (std::size_t i = 0; i < e["rows"].size(); ++i) {
      nlohmann::json& row = e["rows"][i];
      std::vector<const nlohmann::json*> rows;
      for (const nlohmann::json* f : found) {
        if (same(row, (*f)[i], row_keys)) rows.push_back(&(*f)[i]);
      }
      row["replicates"] = rows.size();
      for (const char* key : values) {
        std::vector<double> x;
        for (const nlohmann::json* r : rows) {
          const double v = number_at(*r, key);
          if (std::isfinite(v)) x.push_back(v);
        }
        if (x.size() < 2) continue;
        double mean = 0, ss = 0;
        for (double v : x) mean += v;
        mean /= static_cast<double>(x.size());
        for (double v : x) ss += (v - mean) * (v - mean);
        const double sd = std::sqrt(ss / static_cast<double>(x.size() - 1));
        row[std::string(key) + "_sd"] = sd;
        if (std::string(key).ends_with("_error")) {
          row[std::string(key) + "_sem"] = sd / std::sqrt(static_cast<double>(x.size()));
        }
      }
    }
  }
}

}  // namespace

std::string comparison_table(const nlohmann::json& comparison) {
  std::string text =
      "# helica study: the gravity-variant scaling law applied to the Earth runs, beside the runs at each other "
      "gravity (linear fits against speed, evaluated at the law's speeds)\n";
  for (const auto& note : comparison["notes"]) text += fmt::format("# {}\n", note.get<std::string>());
  for (const auto& e : comparison["entries"]) {
    if (e.contains("note")) {
      text += fmt::format("# {} at {}: {}\n", e["design"].get<std::string>(), e["gravity"].get<std::string>(),
                          e["note"].get<std::string>());
    }
  }
  text += fmt::format("{}\n", fmt::join(scaling_comparison_columns(), ","));
  for (const auto& e : comparison["entries"]) {
    for (const auto& r : e["rows"]) {
      std::vector<std::string> cells = {e["design"].get<std::string>(), e["gravity"].get<std::string>(),
                                        number_cell(e["gravity_m_s2"].get<double>()), e["law"].get<std::string>()};
      for (const char* key : {"earth_rpm", "rpm", "earth_power_W", "predicted_power_W", "simulated_power_W",
                              "power_error", "earth_velocity_m_s", "predicted_velocity_m_s", "simulated_velocity_m_s",
                              "velocity_error"}) {
        cells.push_back(number_cell(number_at(r, key)));
      }
      cells.push_back(r["extrapolated"].get<bool>() ? "1" : "0");
      cells.push_back(r["steady"].get<bool>() ? "1" : "0");
      cells.push_back(fmt::format("{}", r.value("replicates", std::size_t{1})));
      for (const char* key : {"earth_power_W_sd", "simulated_power_W_sd", "power_error_sd", "power_error_sem",
                              "earth_velocity_m_s_sd", "simulated_velocity_m_s_sd", "velocity_error_sd",
                              "velocity_error_sem"}) {
        cells.push_back(number_cell(number_at(r, key)));
      }
      text += fmt::format("{}\n", fmt::join(cells, ","));
    }
  }
  return text;
}

const std::vector<std::string>& active_check_columns() {
  static const std::vector<std::string> columns = {
      "design",        "gravity",        "rpm",          "active_distance_m", "reference_distance_m",
      "status",        "velocity_m_s",   "power_W",      "sinkage_m",         "frozen_grains",
      "wall_s",        "velocity_change", "power_change", "sinkage_change_m", "steady"};
  return columns;
}

std::string active_check_table(const nlohmann::json& check) {
  std::string text =
      "# helica study: the active region's convergence check, each run against the study's own run at the config's "
      "active_distance (velocity_change and power_change relative, sinkage_change in m)\n";
  text += fmt::format("{}\n", fmt::join(active_check_columns(), ","));
  for (const auto& e : check["entries"]) {
    const std::vector<std::string> cells = {
        e["design"].get<std::string>(),      e["gravity"].get<std::string>(),
        number_cell(e["rpm"].get<double>()), number_cell(e["active_distance_m"].get<double>()),
        number_cell(number_at(e, "reference_distance_m")), e["status"].get<std::string>(),
        number_cell(number_at(e, "velocity_m_s")), number_cell(number_at(e, "power_W")),
        number_cell(number_at(e, "sinkage_m")), number_cell(number_at(e, "frozen_grains")),
        number_cell(number_at(e, "wall_s")), number_cell(number_at(e, "velocity_change")),
        number_cell(number_at(e, "power_change")), number_cell(number_at(e, "sinkage_change_m")),
        e.value("steady", false) ? "1" : "0"};
    text += fmt::format("{}\n", fmt::join(cells, ","));
  }
  return text;
}

const std::vector<std::string>& scaling_comparison_columns() {
  static const std::vector<std::string> columns = {
      "design",           "gravity",         "gravity_m_s2",        "law",
      "earth_rpm",        "rpm",             "earth_power_W",       "predicted_power_W",
      "simulated_power_W", "power_error",    "earth_velocity_m_s",  "predicted_velocity_m_s",
      "simulated_velocity_m_s", "velocity_error", "extrapolated",   "steady",
      "replicates",       "earth_power_W_sd", "simulated_power_W_sd", "power_error_sd",
      "power_error_sem",  "earth_velocity_m_s_sd", "simulated_velocity_m_s_sd", "velocity_error_sd",
      "velocity_error_sem"};
  return columns;
}

namespace {

// The gravity-variant comparison of one set of points (one replicate, or the replicates' means).
nlohmann::json scaling_comparison_of(const std::vector<StudyPoint>& points, const std::vector<double>& earth_rpm,
                                     const std::vector<StudyGravity>& gravities,
                                     const std::vector<std::pair<std::string, scaling::VehicleKind>>& designs,
                                     const std::vector<std::vector<double>>& design_rpm) {
  nlohmann::json out{{"entries", nlohmann::json::array()}, {"notes", nlohmann::json::array()}};
  const bool earth_planned =
      std::any_of(gravities.begin(), gravities.end(), [](const StudyGravity& g) { return is_earth(g.magnitude); });
  const bool others_planned =
      std::any_of(gravities.begin(), gravities.end(), [](const StudyGravity& g) { return !is_earth(g.magnitude); });
  if (!others_planned) {
    out["notes"].push_back("every run is at Earth gravity, so the gravity-variant law has nothing to predict");
    return out;
  }
  if (!earth_planned) {
    out["notes"].push_back(fmt::format("no runs at Earth gravity ({:g} m/s^2), which the gravity-variant law "
                                       "predicts from: add \"earth\" to [study] gravity", kStudyEarthGravity));
    return out;
  }
  for (std::size_t k = 0; k < designs.size(); ++k) {
    const auto& [name, kind] = designs[k];
    const std::vector<double>& own_rpm = k < design_rpm.size() ? design_rpm[k] : earth_rpm;
    const std::vector<StudyPoint> earth = points_of(points, name, kStudyEarthGravity);
    for (const StudyGravity& g : gravities) {
      if (is_earth(g.magnitude)) continue;
      const std::vector<StudyPoint> other = points_of(points, name, g.magnitude);
      const double q = g.magnitude / kStudyEarthGravity;
      const bool screw = kind == scaling::VehicleKind::screw;
      const scaling::LawFactors law = screw ? scaling::hgsl(1, 1, q) : scaling::gsl(1, 1, q);
      nlohmann::json e{
          {"design", name},
          {"gravity", g.label},
          {"gravity_m_s2", g.magnitude},
          {"law", screw ? "HGSL" : "GSL"},
          {"scalars", screw ? nlohmann::json{{"a", 1}, {"b", 1}, {"c", q}} : nlohmann::json{{"r", 1}, {"s", 1}, {"q", q}}},
          {"law_factors", {{"speed", law.speed}, {"power", law.power}, {"velocity", law.velocity}}},
          {"earth_runs", earth.size()},
          {"runs", other.size()},
          {"rows", nlohmann::json::array()}};
      const std::size_t earth_speeds = distinct_speeds(earth), other_speeds = distinct_speeds(other);
      // Two or more speeds at each gravity: linear fits against speed, evaluated at the law's
      // speeds. Fewer: each run against the run at the speed the law prescribes (matched).
      const bool fits = earth_speeds >= 2 && other_speeds >= 2;
      e["method"] = fits ? "linear fits" : "matched runs";
      if (!fits && (earth_speeds == 0 || other_speeds == 0)) {
        e["note"] = fmt::format("not compared: no finished runs to compare; there are {} speeds at Earth gravity and {} "
                                "at {}", earth_speeds, other_speeds, g.label);
        out["entries"].push_back(e);
        continue;
      }
      scaling::Design base;
      base.kind = kind;
      base.name = name;
      base.gravity = kStudyEarthGravity;
      base.omega = rpm_to_rad_s(own_rpm);
      const bool steady = all_steady(earth, other);
      try {
        const scaling::Scalars sc{1.0, 1.0, q};
        const scaling::Comparison c =
            fits ? scaling::compare(base, sc, scaling_runs(earth), scaling_runs(other))
                 : scaling::compare_matched(base, sc, scaling_runs(earth), scaling_runs(other), kMatchedSpeedTolerance);
        for (std::size_t i = 0; i < c.rows.size(); ++i) {
          const scaling::ComparisonRow& r = c.rows[i];
          // Fits: rows follow the base design's speeds, earth_rpm (kept exact, not via rad/s).
          e["rows"].push_back({{"earth_rpm", fits ? own_rpm[i] : rad_s_to_rpm(r.p.base_omega)},
                               {"rpm", rad_s_to_rpm(r.p.target_omega)},
                               {"earth_power_W", r.p.base_power},
                               {"predicted_power_W", r.p.predicted_power},
                               {"simulated_power_W", r.actual_power},
                               {"power_error", r.power_error},
                               {"earth_velocity_m_s", r.p.base_velocity},
                               {"predicted_velocity_m_s", r.p.predicted_velocity},
                               {"simulated_velocity_m_s", r.actual_velocity},
                               {"velocity_error", r.velocity_error},
                               {"extrapolated", r.p.base_extrapolated || r.companion_extrapolated},
                               {"steady", steady}});
        }
        e["mean_abs_power_error"] = c.mean_abs_power_error;
        e["mean_abs_velocity_error"] = c.mean_abs_velocity_error;
        if (fits) {
          e["earth_fit"] = fits_json(c.prediction.base_fit);
          e["fit"] = fits_json(c.companion_fit);
        }
        if (!steady) e["warning"] = "some of the runs compared did not reach steady state: for information only";
      } catch (const Error& err) {
        e["note"] = fmt::format("not compared: {}", err.what());
      }
      out["entries"].push_back(e);
    }
  }
  return out;
}

}  // namespace

nlohmann::json study_scaling_comparison(const std::vector<StudyPoint>& points, const std::vector<double>& earth_rpm,
                                        const std::vector<StudyGravity>& gravities,
                                        const std::vector<std::pair<std::string, scaling::VehicleKind>>& designs,
                                        const std::vector<std::vector<double>>& design_rpm) {
  const std::set<std::size_t> replicates = replicates_of(points);
  if (replicates.size() <= 1) return scaling_comparison_of(points, earth_rpm, gravities, designs, design_rpm);
  nlohmann::json out = scaling_comparison_of(replicate_means(points), earth_rpm, gravities, designs, design_rpm);
  std::vector<nlohmann::json> each;
  for (std::size_t r : replicates) {
    each.push_back(scaling_comparison_of(replicate_points(points, r), earth_rpm, gravities, designs, design_rpm));
  }
  add_replicate_spread(out, each, {"design", "gravity"}, {"rpm"},
                       {"earth_power_W", "predicted_power_W", "simulated_power_W", "power_error", "earth_velocity_m_s",
                        "predicted_velocity_m_s", "simulated_velocity_m_s", "velocity_error"});
  out["replicates"] = replicates.size();
  return out;
}

const std::vector<std::string>& design_comparison_columns() {
  static const std::vector<std::string> columns = {
      "base",          "companion",         "gravity",          "gravity_m_s2",      "law",
      "size_scalar",   "mass_scalar",       "motor",            "base_motor",        "companion_motor",
      "base_rpm",      "companion_rpm",     "base_power_W",     "companion_power_W", "power_ratio",
      "law_power_ratio", "power_error",     "base_velocity_m_s", "companion_velocity_m_s", "velocity_ratio",
      "law_velocity_ratio", "velocity_error", "extrapolated",   "steady",
      "replicates",    "base_power_W_sd",   "companion_power_W_sd", "power_error_sd", "power_error_sem",
      "base_velocity_m_s_sd", "companion_velocity_m_s_sd", "velocity_error_sd", "velocity_error_sem"};
  return columns;
}

namespace {

// The design-to-design comparison of one set of points (one replicate, or the replicates' means).
nlohmann::json design_comparison_of(const std::vector<StudyPoint>& points, const std::vector<StudyGravity>& gravities,
                                    const std::vector<StudyPairDesign>& designs,
                                    const std::vector<StudySpec::Pair>& pairs) {
  nlohmann::json out{{"entries", nlohmann::json::array()}};
  const auto find = [&](const std::string& name) -> const StudyPairDesign* {
    for (const auto& d : designs) {
      if (d.name == name) return &d;
    }
    return nullptr;
  };
  for (const auto& pair : pairs) {
    const StudyPairDesign* b = find(pair.base);
    const StudyPairDesign* c = find(pair.companion);
    for (const StudyGravity& g : gravities) {
      nlohmann::json e{{"base", pair.base}, {"companion", pair.companion}, {"gravity", g.label},
                       {"gravity_m_s2", g.magnitude}, {"rows", nlohmann::json::array()}};
      if (!b || !c) {
        e["note"] = "not compared: the pair names a design the study does not have";
        out["entries"].push_back(e);
        continue;
      }
      if (b->kind != c->kind || !(b->length > 0) || !(c->length > 0) || !(b->mass > 0) || !(c->mass > 0)) {
        e["note"] = fmt::format("not compared: {} and {} are not both wheel or both screw vehicles with a rim "
                                "radius or pitch and a craft mass", pair.base, pair.companion);
        out["entries"].push_back(e);
        continue;
      }
      const bool screw = b->kind == scaling::VehicleKind::screw;
      const scaling::Scalars sc{c->length / b->length, c->mass / b->mass, 1.0};
      const scaling::LawFactors law = study_pair_law(*b, *c);
      e["law"] = screw ? "HGSL" : "GSL";
      e["scalars"] = screw ? nlohmann::json{{"a", sc.size}, {"b", sc.mass}} : nlohmann::json{{"r", sc.size}, {"s", sc.mass}};
      e["law_factors"] = {{"speed", law.speed}, {"power", law.power}, {"velocity", law.velocity}};
      const std::vector<StudyPoint> pb = points_of(points, pair.base, g.magnitude);
      const std::vector<StudyPoint> pc = points_of(points, pair.companion, g.magnitude);
      const bool fits = distinct_speeds(pb) >= 2 && distinct_speeds(pc) >= 2;
      e["method"] = fits ? "linear fits" : "matched runs";
      if (pb.empty() || pc.empty()) {
        e["note"] = fmt::format("not compared: no finished runs to compare; at {} there are {} of {} and {} of {}",
                                g.label, pb.size(), pair.base, pc.size(), pair.companion);
        out["entries"].push_back(e);
        continue;
      }
      scaling::Design base;
      base.kind = b->kind;
      base.name = pair.base;
      base.gravity = g.magnitude;  // base.omega empty: the law is evaluated at the base's speeds run
      const bool steady = all_steady(pb, pc);
      const int motors = static_cast<int>(std::min(b->motors.size(), c->motors.size()));
      try {
        for (int m = -1; m < motors; ++m) {
          const scaling::Comparison cmp =
              fits ? scaling::compare(base, sc, scaling_runs(pb, m), scaling_runs(pc, m))
                   : scaling::compare_matched(base, sc, scaling_runs(pb, m), scaling_runs(pc, m), kMatchedSpeedTolerance);
          for (const scaling::ComparisonRow& r : cmp.rows) {
            const bool total = m < 0;
            const std::size_t mi = static_cast<std::size_t>(std::max(m, 0));
            e["rows"].push_back(
                {{"motor", total ? std::string("total") : fmt::format("motor{}", m + 1)},
                 {"base_motor", total ? std::string() : b->motors[mi]},
                 {"companion_motor", total ? std::string() : c->motors[mi]},
                 {"base_rpm", rad_s_to_rpm(r.p.base_omega)},
                 {"companion_rpm", rad_s_to_rpm(r.p.target_omega)},
                 {"base_power_W", r.p.base_power},
                 {"companion_power_W", r.actual_power},
                 {"power_ratio", r.power_ratio},
                 {"law_power_ratio", law.power},
                 {"power_error", r.power_error},
                 {"base_velocity_m_s", total ? r.p.base_velocity : std::nan("")},
                 {"companion_velocity_m_s", total ? r.actual_velocity : std::nan("")},
                 {"velocity_ratio", total ? r.velocity_ratio : std::nan("")},
                 {"law_velocity_ratio", law.velocity},
                 {"velocity_error", total ? r.velocity_error : std::nan("")},
                 {"extrapolated", r.p.base_extrapolated || r.companion_extrapolated},
                 {"steady", steady}});
          }
          if (m < 0) {
            e["mean_abs_power_error"] = cmp.mean_abs_power_error;
            e["mean_abs_velocity_error"] = cmp.mean_abs_velocity_error;
          }
        }
        if (!steady) e["warning"] = "some of the runs compared did not reach steady state: for information only";
      } catch (const Error& err) {
        e["rows"] = nlohmann::json::array();
        e["note"] = fmt::format("not compared: {}", err.what());
      }
      out["entries"].push_back(e);
    }
  }
  return out;
}

}  // namespace

nlohmann::json study_design_comparison(const std::vector<StudyPoint>& points, const std::vector<StudyGravity>& gravities,
                                       const std::vector<StudyPairDesign>& designs,
                                       const std::vector<StudySpec::Pair>& pairs) {
  const std::set<std::size_t> replicates = replicates_of(points);
  if (replicates.size() <= 1) return design_comparison_of(points, gravities, designs, pairs);
  nlohmann::json out = design_comparison_of(replicate_means(points), gravities, designs, pairs);
  std::vector<nlohmann::json> each;
  for (std::size_t r : replicates) {
    each.push_back(design_comparison_of(replicate_points(points, r), gravities, designs, pairs));
  }
  add_replicate_spread(out, each, {"base", "companion", "gravity"}, {"motor", "companion_rpm"},
                       {"base_power_W", "companion_power_W", "power_ratio", "power_error", "base_velocity_m_s",
                        "companion_velocity_m_s", "velocity_ratio", "velocity_error"});
  out["replicates"] = replicates.size();
  return out;
}

std::string design_comparison_table(const nlohmann::json& comparison) {
  std::string text =
      "# helica study: the fixed-gravity scaling law from each base design's runs against its companion's (linear "
      "fits against speed, the companion's evaluated at the law's speeds); power_error = (power_ratio - "
      "law_power_ratio) / law_power_ratio; rows per motor compare motor i of both designs\n";
  for (const auto& e : comparison["entries"]) {
    if (e.contains("note")) {
      text += fmt::format("# {} -> {} at {}: {}\n", e["base"].get<std::string>(), e["companion"].get<std::string>(),
                          e["gravity"].get<std::string>(), e["note"].get<std::string>());
    }
  }
  text += fmt::format("{}\n", fmt::join(design_comparison_columns(), ","));
  for (const auto& e : comparison["entries"]) {
    if (e.contains("note")) continue;
    const auto& sc = e["scalars"];
    const bool screw = e["law"] == "HGSL";
    for (const auto& r : e["rows"]) {
      std::vector<std::string> cells = {e["base"].get<std::string>(), e["companion"].get<std::string>(),
                                        e["gravity"].get<std::string>(), number_cell(e["gravity_m_s2"].get<double>()),
                                        e["law"].get<std::string>(),
                                        number_cell(sc[screw ? "a" : "r"].get<double>()),
                                        number_cell(sc[screw ? "b" : "s"].get<double>()),
                                        r["motor"].get<std::string>(), r["base_motor"].get<std::string>(),
                                        r["companion_motor"].get<std::string>()};
      for (const char* key : {"base_rpm", "companion_rpm", "base_power_W", "companion_power_W", "power_ratio",
                              "law_power_ratio", "power_error", "base_velocity_m_s", "companion_velocity_m_s",
                              "velocity_ratio", "law_velocity_ratio", "velocity_error"}) {
        cells.push_back(number_cell(number_at(r, key)));
      }
      cells.push_back(r["extrapolated"].get<bool>() ? "1" : "0");
      cells.push_back(r["steady"].get<bool>() ? "1" : "0");
      cells.push_back(fmt::format("{}", r.value("replicates", std::size_t{1})));
      for (const char* key : {"base_power_W_sd", "companion_power_W_sd", "power_error_sd", "power_error_sem",
                              "base_velocity_m_s_sd", "companion_velocity_m_s_sd", "velocity_error_sd",
                              "velocity_error_sem"}) {
        cells.push_back(number_cell(number_at(r, key)));
      }
      text += fmt::format("{}\n", fmt::join(cells, ","));
    }
  }
  return text;
}

std::vector<StudyPairDesign> study_pair_designs(const Study& study, const StudyPlan& plan) {
  std::vector<StudyPairDesign> out;
  for (std::size_t i = 0; i < study.designs.size(); ++i) {
    const StudyDesign& d = study.designs[i];
    StudyPairDesign p{d.name, d.law_kind, 0.0, d.vehicle.craft_mass(), plan.design_rpm[i], {}};
    const auto& body = d.setup.model.mesh_bodies[d.vehicle.motors.front().mesh_body];
    p.length = body.shape_kind == BodyKind::screw  ? body.pitch
               : body.shape_kind == BodyKind::wheel ? body.rim_radius
                                                    : 0.0;
    if (body.shape_kind == BodyKind::screw && d.law_kind != scaling::VehicleKind::screw) p.length = 0;
    for (const auto& m : d.vehicle.motors) p.motors.push_back(m.body);
    out.push_back(p);
  }
  return out;
}

scaling::LawFactors study_pair_law(const StudyPairDesign& base, const StudyPairDesign& companion) {
  const double size = companion.length / base.length, mass = companion.mass / base.mass;
  return base.kind == scaling::VehicleKind::screw ? scaling::hgsl_fixed_gravity(size, mass)
                                                  : scaling::gsl_fixed_gravity(size, mass);
}

}  // namespace helica
