#include "mbd/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/text.hpp"
#include "dem/sweep.hpp"
#include "io/atomic_file.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "io/summary.hpp"
#include "materials/gravity.hpp"
#include "mbd/vehicle_cosim.hpp"
#include "mbd/vehicle_plot.hpp"
#include "scaling/compare.hpp"
#include "scaling/plot.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

constexpr long long kMaxReplicates = 100;

bool same_gravity(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b)); }
bool is_earth(double g) { return same_gravity(g, kStudyEarthGravity); }

StudyGravity gravity_of_magnitude(double g, const std::string& what) {
  if (!(g > 0.0) || g > 1000.0) {
    throw Error(fmt::format("{}: gravity {} m/s^2 is not usable (a study needs a magnitude in (0, 1000] m/s^2)", what, g));
  }
  return {fmt::format("g{:g}", g), g};
}

// What is wrong with a speed list ("" when nothing): speeds must be > 0 and distinct.
std::string speed_problem(const std::vector<double>& rpm) {
  for (std::size_t i = 0; i < rpm.size(); ++i) {
    if (!std::isfinite(rpm[i]) || !(rpm[i] > 0) || rpm[i] > 1e5) {
      return fmt::format("speed {} rpm is not usable: give set-speed magnitudes in (0, 1e5] rpm (each motor keeps "
                         "the sign of its config rpm)", rpm[i]);
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (sweep_run_folder(rpm[j]) == sweep_run_folder(rpm[i])) {
        return fmt::format("{:g} rpm is listed twice (both runs would share one folder)", rpm[i]);
      }
    }
  }
  return {};
}

// What is wrong with a gravity list ("" when nothing): magnitudes and labels must be distinct.
std::string gravity_problem(const std::vector<StudyGravity>& gravities) {
  for (std::size_t i = 0; i < gravities.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (same_gravity(gravities[i].magnitude, gravities[j].magnitude) || gravities[i].label == gravities[j].label) {
        return fmt::format("gravity '{}' ({:g} m/s^2) is listed twice (as '{}' too)", gravities[i].label,
                           gravities[i].magnitude, gravities[j].label);
      }
    }
  }
  return {};
}

// Screws follow HGSL, wheels GSL. With size and mass unchanged both laws give the same factors
// (speed sqrt(q), power q^1.5, velocity sqrt(q)), so other bodies use GSL, with a note.
void choose_law(StudyDesign& d) {
  std::set<std::string> kinds;
  for (const auto& m : d.vehicle.motors) kinds.insert(d.setup.model.mesh_bodies[m.mesh_body].shape_kind);
  if (kinds == std::set<std::string>{"screw"}) {
    d.law_kind = scaling::VehicleKind::screw;
  } else if (kinds == std::set<std::string>{"wheel"}) {
    d.law_kind = scaling::VehicleKind::wheel;
  } else {
    d.law_kind = scaling::VehicleKind::wheel;
    d.law_note = fmt::format("the motors turn {} bodies: GSL is applied (for the same craft in another gravity HGSL "
                             "gives the same factors)", fmt::join(kinds, " and "));
  }
}

StudyDesign design_from(const ConfigDocument& doc) {
  StudyDesign d;
  d.setup = read_dem_setup(doc);
  const auto vt = doc.root().table("vehicle");
  if (!vt) {
    throw Error(fmt::format("{}: has no [vehicle]: a study sets the speeds of a co-simulated vehicle's motors "
                            "(for a prescribed body use `helica sweep`)", d.setup.config_path));
  }
  d.vehicle = read_vehicle(*vt, d.setup, doc.directory());
  check_top_level(doc.root());
  if (d.vehicle.motors.empty()) {
    throw Error(fmt::format("{}: [vehicle] has no [[vehicle.motors]], so there is no speed to study",
                            d.setup.config_path));
  }
  if (std::none_of(d.vehicle.motors.begin(), d.vehicle.motors.end(), [](const MotorSpec& m) { return m.rpm != 0; })) {
    throw Error(fmt::format("{}: every [[vehicle.motors]] rpm is 0; give each motor a non-zero rpm whose sign is its "
                            "direction (the study replaces the magnitude)", d.setup.config_path));
  }
  const auto bt = doc.root().table("bed");
  d.settle_speed_given = bt && bt->has("settle_speed");
  const auto simt = doc.root().table("simulation");
  d.active_rest_speed_given = simt && simt->has("active_rest_speed");
  d.name = fs::path(d.setup.config_path).stem().string();
  choose_law(d);
  return d;
}

std::string number_cell(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }

double number_at(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

std::size_t most_motors(const Study& study) {
  std::size_t n = 0;
  for (const auto& d : study.designs) n = std::max(n, d.vehicle.motors.size());
  return n;
}

std::string study_table(const Study& study, const nlohmann::json& result) {
  const std::size_t motors = most_motors(study);
  std::string text = fmt::format("# helica study of {}: steady vehicle results per design, gravity and speed\n",
                                 study.config_path);
  for (const auto& d : study.designs) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < d.vehicle.motors.size(); ++i) {
      names.push_back(fmt::format("motor{} = {}", i + 1, d.vehicle.motors[i].body));
    }
    text += fmt::format("# design {}: {}\n", d.name, fmt::join(names, ", "));
  }
  const auto columns = study_columns(motors);
  text += fmt::format("{}\n", fmt::join(columns, ","));
  for (const auto& run : result["runs"]) {
    if (!run.value("active_check", std::string()).empty()) continue;  // in active_check.csv
    std::vector<std::string> cells = {run["design"].get<std::string>(), run["gravity"].get<std::string>(),
                                      number_cell(run["gravity_m_s2"].get<double>()),
                                      number_cell(run["earth_rpm"].get<double>()),
                                      number_cell(run["rpm"].get<double>()), run["status"].get<std::string>()};
    const bool ok = run["status"] == "ok";
    const nlohmann::json v = ok ? run["vehicle"] : nlohmann::json::object();
    for (const char* key :
         {"velocity_m_s", "no_slip_velocity_m_s", "slip", "lateral_velocity_m_s", "sinkage_m", "total_power_W"}) {
      cells.push_back(number_cell(number_at(v, key)));
    }
    for (const char* key : {"power_W", "torque_N_m"}) {
      for (std::size_t i = 0; i < motors; ++i) {
        const bool has = ok && v.contains("motors") && i < v["motors"].size();
        cells.push_back(has ? number_cell(number_at(v["motors"][i], key)) : std::string());
      }
    }
    cells.push_back(ok ? (v.value("steady", false) ? "1" : "0") : "");
    cells.push_back(number_cell(number_at(run, "simulated_s")));
    cells.push_back(number_cell(number_at(run, "wall_seconds")));
    cells.push_back(number_cell(number_at(run, "replicate")));
    cells.push_back(number_cell(number_at(run, "bed_seed")));
    const nlohmann::json rft =
        ok && run.contains("rft") && run["rft"].value("status", "") == "ok" ? run["rft"] : nlohmann::json::object();
    for (const char* key : {"forward_force_N", "vertical_force_N", "weight_N", "power_W", "free_velocity_m_s", "free_slip"}) {
      cells.push_back(number_cell(number_at(rft, key)));
    }
    cells.push_back(ok ? (run.contains("end_reason") ? "1" : "0") : "");
    cells.push_back(number_cell(number_at(v, "motor_saturated_fraction")));
    cells.push_back(number_cell(number_at(run, "driven_s")));
    text += fmt::format("{}\n", fmt::join(cells, ","));
  }
  return text;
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

// The runs' results as the scaling comparison takes them.
std::vector<StudyPoint> finished_points(const nlohmann::json& runs) {
  std::vector<StudyPoint> points;
  for (const auto& run : runs) {
    if (run["status"] != "ok" || !run.value("active_check", std::string()).empty()) continue;
    const auto& v = run["vehicle"];
    StudyPoint p{run["design"].get<std::string>(), run["gravity"].get<std::string>(),
                 run["gravity_m_s2"].get<double>(), run["rpm"].get<double>(), number_at(v, "total_power_W"),
                 number_at(v, "velocity_m_s"), v.value("steady", false), {}, run.value("replicate", std::size_t{0})};
    for (const auto& m : v.value("motors", nlohmann::json::array())) p.motor_power_W.push_back(number_at(m, "power_W"));
    points.push_back(p);
  }
  return points;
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
    runs.push_back({p.design, scaling::rpm_to_rad_s(p.rpm), power, p.velocity_m_s, "",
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

StudyGravity study_gravity(const std::variant<double, std::string>& value, const std::string& what) {
  if (std::holds_alternative<double>(value)) return gravity_of_magnitude(std::get<double>(value), what);
  const std::string& name = std::get<std::string>(value);
  if (auto g = gravity_preset(name)) return {name, *g};
  const std::string hint = closest_match(name, gravity_preset_names());
  throw Error(fmt::format("{}: unknown gravity preset '{}'{} (presets: {}; or a magnitude in m/s^2)", what, name,
                          hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint),
                          fmt::join(gravity_preset_names(), ", ")));
}

StudyGravity study_gravity(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double g = std::strtod(text.c_str(), &end);
  if (!text.empty() && end == text.c_str() + text.size()) return study_gravity(std::variant<double, std::string>(g), what);
  return study_gravity(std::variant<double, std::string>(text), what);
}

StudySpec read_study_spec(const ConfigTable& t, const std::string& config_dir, double config_gravity) {
  StudySpec s;
  if (t.has("rpm")) {
    if (!t.is_array("rpm")) t.fail("rpm", "must be a list of speeds, e.g. rpm = [30, 75]");
    s.rpm = t.get_doubles("rpm");
    if (s.rpm.empty()) t.fail("rpm", "must list at least one speed");
    if (const std::string problem = speed_problem(s.rpm); !problem.empty()) t.fail("rpm", problem);
  }
  if (t.has("gravity")) {
    if (!t.is_array("gravity")) t.fail("gravity", "must be a list, e.g. gravity = [\"earth\", \"moon\", 0.27]");
    const auto entries = t.get_numbers_or_strings("gravity");
    if (entries.empty()) t.fail("gravity", "must list at least one gravity");
    for (std::size_t i = 0; i < entries.size(); ++i) {
      try {
        s.gravities.push_back(study_gravity(entries[i], fmt::format("entry {}", i + 1)));
      } catch (const Error& e) {
        t.fail("gravity", e.what());
      }
    }
    if (const std::string problem = gravity_problem(s.gravities); !problem.empty()) t.fail("gravity", problem);
  } else {
    try {
      s.gravities.push_back(study_gravity(std::variant<double, std::string>(config_gravity), "the config's gravity"));
    } catch (const Error& e) {
      t.fail("gravity", fmt::format("{}; give [study] gravity = [...]", e.what()));
    }
    for (const auto& name : gravity_preset_names()) {
      if (same_gravity(*gravity_preset(name), config_gravity)) s.gravities.back().label = name;
    }
  }
  s.scale_speed_with_gravity = t.get_bool("scale_speed_with_gravity", false);
  s.scale_time_with_gravity = t.get_bool("scale_time_with_gravity", false);
  for (const std::string& d : t.get_strings("designs")) {
    fs::path p = d;
    if (p.is_relative()) p = fs::path(config_dir) / p;
    if (!fs::exists(p)) t.fail("designs", fmt::format("design config '{}' does not exist", p.string()));
    s.designs.push_back(fs::absolute(p).lexically_normal().string());
  }
  s.per_design_rpm = t.get_bool("per_design_rpm", false);
  const long long replicates = t.get_int("replicates", 1);
  if (replicates < 1 || replicates > kMaxReplicates) {
    t.fail("replicates", fmt::format("must be in [1, {}] (runs per design, gravity and speed, each on a bed of its own "
                                     "seed)", kMaxReplicates));
  }
  s.replicates = static_cast<int>(replicates);
  s.active_check = t.get_bool("active_check", false);
  for (const ConfigTable& pt : t.table_array("pairs")) {
    StudySpec::Pair pair{pt.require_string("base"), pt.require_string("companion"), pt.where("companion")};
    if (pair.base == pair.companion) pt.fail("companion", fmt::format("'{}' is the base itself", pair.base));
    pt.finish();
    s.pairs.push_back(pair);
  }
  t.finish();
  return s;
}

StudyDesign load_study_design(const std::string& config_path) {
  return design_from(ConfigDocument::from_file(config_path));
}

Study load_study(const std::string& config_path, const std::string& output_override) {
  const ConfigDocument doc = ConfigDocument::from_file(config_path);
  Study study;
  study.designs.push_back(design_from(doc));
  const StudyDesign& own = study.designs.front();
  study.config_path = own.setup.config_path;
  study.config_hash = own.setup.config_hash;
  study.output = output_override.empty() ? own.setup.output.directory
                                         : fs::absolute(output_override).lexically_normal().string();
  const double g = own.setup.model.settings.gravity.norm();
  if (auto st = doc.root().table("study")) {
    study.spec = read_study_spec(*st, doc.directory(), g);
  } else {
    // No [study]: speeds must come from the command line; the gravity is the config's.
    study.spec = read_study_spec(ConfigDocument::from_string("", config_path).root(), doc.directory(), g);
  }
  if (study.spec.per_design_rpm) study.designs.front().own_rpm = study.spec.rpm;
  for (const std::string& path : study.spec.designs) {
    const ConfigDocument design_doc = ConfigDocument::from_file(path);
    StudyDesign d = design_from(design_doc);
    if (study.spec.per_design_rpm) {
      // The design's own [study] rpm; the rest of its [study] is checked but not used.
      const auto st = design_doc.root().table("study");
      if (!st || !st->has("rpm")) {
        throw Error(fmt::format("{}: [study] per_design_rpm = true, but design {} has no [study] rpm = [...] "
                                "(its own speeds)", study.config_path, path));
      }
      d.own_rpm = read_study_spec(*st, design_doc.directory(), d.setup.model.settings.gravity.norm()).rpm;
    }
    for (const auto& other : study.designs) {
      if (other.name == d.name) {
        throw Error(fmt::format("{}: [study] designs: '{}' and '{}' are both named '{}' (designs are named by their "
                                "file stem); rename one", study.config_path, other.setup.config_path,
                                d.setup.config_path, d.name));
      }
    }
    study.designs.push_back(std::move(d));
  }
  for (const auto& pair : study.spec.pairs) {
    std::vector<std::string> names;
    for (const auto& d : study.designs) names.push_back(d.name);
    for (const std::string& n : {pair.base, pair.companion}) {
      if (std::find(names.begin(), names.end(), n) != names.end()) continue;
      const std::string hint = closest_match(n, names);
      throw Error(fmt::format("{}: [[study.pairs]] names no design '{}'{} (designs: {})", pair.where, n,
                              hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint), fmt::join(names, ", ")));
    }
  }
  return study;
}

std::string study_bed_file(const StudyDesign& design, const StudyGravity& gravity) {
  return study_bed_file(design, gravity, design.setup.bed.seed);
}

std::string study_bed_file(const StudyDesign& design, const StudyGravity& gravity, std::uint64_t bed_seed) {
  const fs::path own = design.setup.bed.file;
  std::string stem = own.stem().string();
  if (!same_gravity(design.setup.model.settings.gravity.norm(), gravity.magnitude)) stem += "_" + gravity.label;
  if (bed_seed != design.setup.bed.seed) stem += fmt::format("_seed{}", bed_seed);
  return (own.parent_path() / (stem + own.extension().string())).string();
}

StudyPlan plan_study(const Study& study, const StudyOptions& options) {
  StudyPlan plan;
  plan.rpm = options.rpm.empty() ? study.spec.rpm : options.rpm;
  plan.gravities = options.gravities.empty() ? study.spec.gravities : options.gravities;
  if (plan.rpm.empty()) {
    throw Error(fmt::format("{}: no speeds to study: give [study] rpm = [30, 75] or --rpm 30,75", study.config_path));
  }
  if (const std::string problem = speed_problem(plan.rpm); !problem.empty()) {
    throw Error(fmt::format("{}: {}", study.config_path, problem));
  }
  // --rpm replaces every design's list; per_design_rpm gives each design its own.
  for (const auto& d : study.designs) {
    plan.design_rpm.push_back(options.rpm.empty() && study.spec.per_design_rpm ? d.own_rpm : plan.rpm);
  }
  if (plan.gravities.empty()) throw Error(fmt::format("{}: no gravity to study", study.config_path));
  if (const std::string problem = gravity_problem(plan.gravities); !problem.empty()) {
    throw Error(fmt::format("{}: {}", study.config_path, problem));
  }
  const auto& spec = study.spec;
  const int replicates = options.replicates > 0 ? options.replicates : spec.replicates;
  if (replicates < 1 || replicates > kMaxReplicates) {
    throw Error(fmt::format("{}: {} replicates: give 1 to {}", study.config_path, replicates, kMaxReplicates));
  }
  plan.replicates = static_cast<std::size_t>(replicates);
  for (std::size_t rep = 0; rep < plan.replicates; ++rep) {
    for (std::size_t d = 0; d < study.designs.size(); ++d) {
      const StudyDesign& design = study.designs[d];
      const double earth_duration = options.run.duration_override >= 0 ? options.run.duration_override
                                                                        : design.setup.duration;
      if (!(earth_duration > 0)) {
        throw Error(fmt::format("{}: the runs have no duration: set [simulation] duration or --duration",
                                design.setup.config_path));
      }
      for (std::size_t g = 0; g < plan.gravities.size(); ++g) {
        const StudyGravity& gravity = plan.gravities[g];
        const double ratio = gravity.magnitude / kStudyEarthGravity;
        const double speed_factor = spec.scale_speed_with_gravity ? std::sqrt(ratio) : 1;
        const double time_factor = spec.scale_time_with_gravity ? std::sqrt(1 / ratio) : 1;
        const std::vector<double>& earth_rpm = plan.design_rpm[d];
        std::vector<double> speeds;
        for (double rpm : earth_rpm) speeds.push_back(rpm * speed_factor);
        if (const std::string problem = speed_problem(speeds); !problem.empty()) {
          throw Error(fmt::format("{}: {} at {}: {}", study.config_path, design.name, gravity.label, problem));
        }
        for (std::size_t i = 0; i < speeds.size(); ++i) {
          StudyRun run;
          run.design = d;
          run.gravity = g;
          run.earth_rpm = earth_rpm[i];
          run.rpm = speeds[i];
          run.time_factor = time_factor;
          run.duration = earth_duration * time_factor;
          run.replicate = rep;
          run.bed_seed = design.setup.bed.seed + rep;
          fs::path folder = fs::path(study.output) / design.name / gravity.label / sweep_run_folder(run.rpm);
          if (plan.replicates > 1) folder /= fmt::format("seed_{}", run.bed_seed);
          run.folder = folder.string();
          run.bed_file = study_bed_file(design, gravity, run.bed_seed);
          plan.runs.push_back(run);
        }
      }
    }
  }
  // The active-region check, after the study's own runs: each design's slowest speed at each
  // gravity (replicate 0's bed) with the distance doubled and with no active region.
  if (spec.active_check || options.active_check) {
    const std::size_t own = plan.runs.size();
    for (std::size_t d = 0; d < study.designs.size(); ++d) {
      const double distance = study.designs[d].setup.model.settings.active_distance;
      if (!(distance > 0)) {
        throw Error(fmt::format("{}: [study] active_check needs [simulation] active_distance > 0 in design {} ({})",
                                study.config_path, study.designs[d].name, study.designs[d].setup.config_path));
      }
      for (std::size_t g = 0; g < plan.gravities.size(); ++g) {
        const StudyRun* slowest = nullptr;
        for (std::size_t k = 0; k < own; ++k) {
          const StudyRun& r = plan.runs[k];
          if (r.design == d && r.gravity == g && r.replicate == 0 && (!slowest || r.rpm < slowest->rpm)) slowest = &r;
        }
        if (!slowest) continue;
        const StudyRun base = *slowest;
        for (const auto& [variant, value] : {std::pair<std::string, double>{"2d", 2 * distance}, {"0", 0.0}}) {
          StudyRun run = base;
          run.active_distance = value;
          run.active_variant = variant;
          run.folder = base.folder + "_active_" + variant;
          plan.runs.push_back(run);
        }
      }
    }
  }
  return plan;
}

StudyRunInputs study_run_inputs(const StudyDesign& design, const StudyGravity& gravity, const StudyRun& run) {
  StudyRunInputs in{design.setup, design.vehicle};
  DemSetup& s = in.setup;
  // The magnitude changes, the direction stays the config's (straight down unless it says).
  const Vec3 own = s.model.settings.gravity;
  const double own_g = own.norm();
  s.model.settings.gravity = gravity.magnitude * (own_g > 0 ? Vec3(own / own_g) : Vec3(0, 0, -1));
  // The bed is settled under this gravity: its rest criterion follows sqrt(g d) unless the
  // config fixed it, and a weaker pull gets the same dimensionless time to fall and settle.
  s.bed.file = run.bed_file;
  s.bed.seed = run.bed_seed;
  if (!design.settle_speed_given) s.bed.settle_speed = default_settle_speed(gravity.magnitude, s.medium.mean_size);
  if (!design.active_rest_speed_given) {
    s.model.settings.active_rest_speed = default_active_rest_speed(gravity.magnitude, s.medium.mean_size);
  }
  if (own_g > 0 && gravity.magnitude < own_g) s.bed.settle_time_max *= std::sqrt(own_g / gravity.magnitude);
  s.output.directory = run.folder;
  s.duration = run.duration;
  // A run differs from its config in gravity, speed and times: a plain `helica run --restart`
  // of the config must not continue it, so its hash says so.
  s.config_hash = fmt::format("{}+study:g={},rpm={},time_factor={}", design.setup.config_hash, gravity.magnitude,
                              run.rpm, run.time_factor);
  if (run.bed_seed != design.setup.bed.seed) s.config_hash += fmt::format(",bed_seed={}", run.bed_seed);
  if (run.active_distance >= 0) {
    s.model.settings.active_distance = run.active_distance;
    s.config_hash += fmt::format(",active_distance={}", run.active_distance);
  }
  for (MotorSpec& m : in.vehicle.motors) {
    m.rpm = m.rpm == 0 ? 0.0 : std::copysign(run.rpm, m.rpm);
    m.ramp_time *= run.time_factor;
    m.start_time *= run.time_factor;
  }
  in.vehicle.steady.window_s *= run.time_factor;
  in.vehicle.steady.average_last_s *= run.time_factor;
  return in;
}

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
      base.omega = scaling::rpm_to_rad_s(own_rpm);
      const bool steady = all_steady(earth, other);
      try {
        const scaling::Scalars sc{1.0, 1.0, q};
        const scaling::Comparison c =
            fits ? scaling::compare(base, sc, scaling_runs(earth), scaling_runs(other))
                 : scaling::compare_matched(base, sc, scaling_runs(earth), scaling_runs(other), kMatchedSpeedTolerance);
        for (std::size_t i = 0; i < c.rows.size(); ++i) {
          const scaling::ComparisonRow& r = c.rows[i];
          // Fits: rows follow the base design's speeds, earth_rpm (kept exact, not via rad/s).
          e["rows"].push_back({{"earth_rpm", fits ? own_rpm[i] : scaling::rad_s_to_rpm(r.p.base_omega)},
                               {"rpm", scaling::rad_s_to_rpm(r.p.target_omega)},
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
                 {"base_rpm", scaling::rad_s_to_rpm(r.p.base_omega)},
                 {"companion_rpm", scaling::rad_s_to_rpm(r.p.target_omega)},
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

namespace {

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

}  // namespace

std::vector<StudyPairDesign> study_pair_designs(const Study& study, const StudyPlan& plan) {
  std::vector<StudyPairDesign> out;
  for (std::size_t i = 0; i < study.designs.size(); ++i) {
    const StudyDesign& d = study.designs[i];
    StudyPairDesign p{d.name, d.law_kind, 0.0, d.vehicle.craft_mass(), plan.design_rpm[i], {}};
    const auto& body = d.setup.model.mesh_bodies[d.vehicle.motors.front().mesh_body];
    p.length = body.shape_kind == "screw" ? body.pitch : body.shape_kind == "wheel" ? body.rim_radius : 0.0;
    if (body.shape_kind == "screw" && d.law_kind != scaling::VehicleKind::screw) p.length = 0;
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

std::vector<StudyPoint> study_points(const nlohmann::json& runs) { return finished_points(runs); }

const std::vector<std::string>& active_check_columns() {
  static const std::vector<std::string> columns = {
      "design",        "gravity",        "rpm",          "active_distance_m", "reference_distance_m",
      "status",        "velocity_m_s",   "power_W",      "sinkage_m",         "frozen_grains",
      "wall_s",        "velocity_change", "power_change", "sinkage_change_m", "steady"};
  return columns;
}

nlohmann::json study_active_check(const nlohmann::json& runs) {
  nlohmann::json entries = nlohmann::json::array();
  const auto value = [](const nlohmann::json& run, const char* key) {
    return run.value("status", "") == "ok" ? number_at(run["vehicle"], key) : std::nan("");
  };
  for (const auto& run : runs) {
    const std::string variant = run.value("active_check", std::string());
    if (variant.empty()) continue;
    // The study's own run of this design, gravity and speed on replicate 0's bed.
    const nlohmann::json* reference = nullptr;
    for (const auto& r : runs) {
      if (r.value("active_check", std::string()).empty() && r["design"] == run["design"] &&
          r["gravity"] == run["gravity"] && r["rpm"] == run["rpm"] && r.value("replicate", 0) == 0) {
        reference = &r;
      }
    }
    nlohmann::json e{{"design", run["design"]},
                     {"gravity", run["gravity"]},
                     {"rpm", run["rpm"]},
                     {"variant", variant},
                     {"active_distance_m", run["active_distance_m"]},
                     {"status", run["status"]},
                     {"velocity_m_s", value(run, "velocity_m_s")},
                     {"power_W", value(run, "total_power_W")},
                     {"sinkage_m", value(run, "sinkage_m")},
                     {"frozen_grains", run.value("frozen_grains", -1LL)},
                     {"wall_s", number_at(run, "wall_seconds")},
                     {"steady", run.value("status", "") == "ok" && run["vehicle"].value("steady", false)}};
    if (!reference) {
      e["note"] = "the study's own run at this speed is missing";
    } else {
      e["reference_distance_m"] = (*reference)["active_distance_m"];
      const double v0 = value(*reference, "velocity_m_s"), p0 = value(*reference, "total_power_W");
      const double s0 = value(*reference, "sinkage_m");
      e["reference_velocity_m_s"] = v0;
      e["reference_power_W"] = p0;
      e["reference_sinkage_m"] = s0;
      e["velocity_change"] = e["velocity_m_s"].get<double>() / v0 - 1;
      e["power_change"] = e["power_W"].get<double>() / p0 - 1;
      e["sinkage_change_m"] = e["sinkage_m"].get<double>() - s0;
      e["steady"] = e["steady"].get<bool>() && reference->value("status", "") == "ok" &&
                    (*reference)["vehicle"].value("steady", false);
    }
    entries.push_back(e);
  }
  return {{"entries", entries},
          {"note", "each run against the study's own run at the config's active_distance (same design, gravity, speed "
                   "and bed); a change within the run-to-run scatter of chaotic realisations (docs/mbd.md: about 1 % "
                   "in power, 3 % in velocity, 0.2 mm in sinkage on the reduced S2 craft) is not resolved by one "
                   "pair of runs"}};
}

nlohmann::json run_study(const Study& study, const StudyOptions& options) {
  const StudyPlan plan = plan_study(study, options);
  const fs::path root(study.output);
  fs::create_directories(root);
  nlohmann::json designs = nlohmann::json::array();
  std::vector<std::pair<std::string, scaling::VehicleKind>> kinds;
  for (const auto& d : study.designs) {
    std::vector<std::string> motors;
    for (const auto& m : d.vehicle.motors) motors.push_back(m.body);
    nlohmann::json dj{{"name", d.name},
                      {"config", d.setup.config_path},
                      {"config_hash", d.setup.config_hash},
                      {"craft_mass_kg", d.vehicle.craft_mass()},
                      {"motors", motors},
                      {"law", d.law_kind == scaling::VehicleKind::screw ? "HGSL" : "GSL"}};
    if (!d.law_note.empty()) dj["law_note"] = d.law_note;
    nlohmann::json beds = nlohmann::json::object();
    for (const auto& g : plan.gravities) beds[g.label] = study_bed_file(d, g);
    dj["bed_files"] = beds;  // replicate 0's; each run names its own
    std::vector<std::uint64_t> seeds;
    for (std::size_t r = 0; r < plan.replicates; ++r) seeds.push_back(d.setup.bed.seed + r);
    dj["bed_seeds"] = seeds;
    dj["earth_rpm"] = plan.design_rpm[designs.size()];
    designs.push_back(dj);
    kinds.emplace_back(d.name, d.law_kind);
  }
  nlohmann::json gravities = nlohmann::json::array();
  for (const auto& g : plan.gravities) gravities.push_back({{"label", g.label}, {"magnitude_m_s2", g.magnitude}});
  nlohmann::json result{{"job", "study"},
                        {"config", study.config_path},
                        {"config_hash", study.config_hash},
                        {"output", root.string()},
                        {"earth_rpm", plan.rpm},
                        {"per_design_rpm", study.spec.per_design_rpm},
                        {"replicates", plan.replicates},
                        {"gravities", gravities},
                        {"earth_gravity_m_s2", kStudyEarthGravity},
                        {"scale_speed_with_gravity", study.spec.scale_speed_with_gravity},
                        {"scale_time_with_gravity", study.spec.scale_time_with_gravity},
                        {"designs", designs},
                        {"columns", study_columns(most_motors(study))},
                        {"table", (root / "study.csv").string()},
                        {"comparison_table", (root / "scaling_comparison.csv").string()},
                        {"design_comparison_table",
                         study.spec.pairs.empty() ? std::string() : (root / "design_comparison.csv").string()},
                        {"runs", nlohmann::json::array()}};
  std::set<std::string> rebuilt_beds;
  std::size_t failed = 0;
  for (std::size_t i = 0; i < plan.runs.size(); ++i) {
    const StudyRun& run = plan.runs[i];
    const StudyDesign& design = study.designs[run.design];
    const StudyGravity& gravity = plan.gravities[run.gravity];
    RunOptions ro = options.run;
    ro.duration_override = run.duration;
    ro.rebuild_bed = options.run.rebuild_bed && rebuilt_beds.insert(run.bed_file).second;
    ro.restart = options.run.restart && fs::exists(fs::path(run.folder) / "checkpoint.ckpt");
    if (!ro.quiet) {
      const std::string seed =
          plan.replicates > 1 ? fmt::format(", bed seed {} (replicate {})", run.bed_seed, run.replicate + 1) : "";
      std::fprintf(stderr, "study: run %zu of %zu, %s at %s (%g m/s^2), %g rpm%s -> %s%s\n", i + 1, plan.runs.size(),
                   design.name.c_str(), gravity.label.c_str(), gravity.magnitude, run.rpm, seed.c_str(),
                   run.folder.c_str(), ro.restart ? " (restart)" : "");
    }
    nlohmann::json entry{{"design", design.name},   {"gravity", gravity.label},   {"gravity_m_s2", gravity.magnitude},
                         {"earth_rpm", run.earth_rpm}, {"rpm", run.rpm},           {"duration_s", run.duration},
                         {"time_factor", run.time_factor}, {"folder", run.folder}, {"bed_file", run.bed_file},
                         {"replicate", run.replicate}, {"bed_seed", run.bed_seed}};
    if (!run.active_variant.empty()) {
      entry["active_check"] = run.active_variant;
      entry["active_distance_m"] = run.active_distance;
    } else {
      entry["active_distance_m"] = design.setup.model.settings.active_distance;
    }
    try {
      StudyRunInputs in = study_run_inputs(design, gravity, run);
      std::vector<double> motor_rpm;
      for (const auto& m : in.vehicle.motors) motor_rpm.push_back(m.rpm);
      entry["motor_rpm"] = motor_rpm;
      VehicleCoSimulator cosim(in.vehicle, in.setup);
      nlohmann::json summary = run_dem(in.setup, ro, &cosim);
      // The run's time-series figure (vehicle_series.png/.svg in its folder); a missing
      // matplotlib costs the figure, not the run.
      const std::string figure_note =
          options.run_figures
              ? add_vehicle_figure(summary, run.folder, fmt::format("{} at {} ({:g} m/s^2), {:.4g} rpm", design.name,
                                                                    gravity.label, gravity.magnitude, run.rpm))
              : std::string();
      if (!figure_note.empty() && !ro.quiet) std::fprintf(stderr, "study: no run figure: %s\n", figure_note.c_str());
      entry["restarted"] = summary["restarted"];
      entry["wall_seconds"] = summary["timing"]["wall_seconds"];
      // Since the motors started (a restarted run's own span is only part of it).
      double motion_start = summary["time"]["start_s"].get<double>();
      const nlohmann::json bodies = summary["results"].value("bodies", nlohmann::json::object());
      const std::string& first_motor = in.vehicle.motors.front().body;
      if (bodies.contains(first_motor) && bodies[first_motor].contains("motion_start_s") &&
          bodies[first_motor]["motion_start_s"].is_number()) {
        motion_start = bodies[first_motor]["motion_start_s"].get<double>();
      }
      const double simulated = summary["time"]["end_s"].get<double>() - motion_start;
      entry["simulated_s"] = simulated;
      // Driven: since the last motor started (a settling time before it, start_time, excluded).
      double motors_from = 0;
      for (const MotorSpec& m : in.vehicle.motors) motors_from = std::max(motors_from, m.start_time);
      entry["driven_s"] = std::max(0.0, simulated - motors_from);
      entry["frozen_grains"] = summary["results"].value("frozen_grains", 0LL);
      if (summary.contains("bed")) entry["bed"] = summary["bed"];
      const nlohmann::json vehicle = summary.value("vehicle", nlohmann::json::object());
      if (summary["status"] == "completed" && vehicle.contains("velocity_m_s")) {
        entry["status"] = "ok";
        entry["vehicle"] = vehicle;
        // Ended at the end of its bed: complete, over a shorter drive (simulated_s says how long).
        if (summary.contains("end_reason")) entry["end_reason"] = summary["end_reason"];
        if (vehicle.contains("rft")) entry["rft"] = vehicle["rft"];  // RFT at the run's operating point
      } else {
        entry["status"] = "failed";
        entry["error"] = vehicle.value("error", fmt::format("run {}, no vehicle summary", summary["status"].get<std::string>()));
      }
    } catch (const std::exception& e) {
      entry["status"] = "failed";
      entry["error"] = e.what();
    }
    if (entry["status"] == "failed") {
      ++failed;
      if (!ro.quiet) {
        std::fprintf(stderr, "study: the run of %s at %s, %g rpm failed: %s\n", design.name.c_str(),
                     gravity.label.c_str(), run.rpm, entry["error"].get<std::string>().c_str());
      }
    }
    result["runs"].push_back(entry);
    result["failed_runs"] = failed;
    const std::vector<StudyPoint> points = finished_points(result["runs"]);
    result["scaling_comparison"] = study_scaling_comparison(points, plan.rpm, plan.gravities, kinds, plan.design_rpm);
    write_file_atomic((root / "study.csv").string(), study_table(study, result));
    write_file_atomic((root / "scaling_comparison.csv").string(), comparison_table(result["scaling_comparison"]));
    if (!study.spec.pairs.empty()) {
      result["design_comparison"] =
          study_design_comparison(points, plan.gravities, study_pair_designs(study, plan), study.spec.pairs);
      write_file_atomic((root / "design_comparison.csv").string(), design_comparison_table(result["design_comparison"]));
    }
    if (!plan.runs.empty() && !plan.runs.back().active_variant.empty()) {
      result["active_check"] = study_active_check(result["runs"]);
      result["active_check_table"] = (root / "active_check.csv").string();
      write_file_atomic((root / "active_check.csv").string(), active_check_table(result["active_check"]));
    }
    write_json_atomic((root / "study.json").string(), result);
  }
  // One predicted-against-simulated figure per design and other gravity, and per design pair
  // and gravity (PNG + SVG).
  nlohmann::json plots = nlohmann::json::array();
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
      plots.push_back(prefix + ".png");
      if (!options.run.quiet) std::fprintf(stderr, "study: figure %s.png (and .svg)\n", prefix.c_str());
    } catch (const Error& err) {
      // A missing matplotlib costs the figure, not the study.
      result["plot_note"] = err.what();
      if (!options.run.quiet) std::fprintf(stderr, "study: no plot: %s\n", err.what());
    }
  };
  for (const auto& e : result["scaling_comparison"]["entries"]) {
    if (!e.contains("rows") || e["rows"].empty()) continue;
    const std::string design = e["design"].get<std::string>(), gravity = e["gravity"].get<std::string>();
    plot(e["rows"], "rpm", "predicted_power_W", "simulated_power_W", "predicted_velocity_m_s", "simulated_velocity_m_s",
         fmt::format("scaling_{}_{}", design, gravity),
         fmt::format("{} at {}: {} law from Earth runs vs simulated", design, gravity, e["law"].get<std::string>()));
  }
  if (result.contains("design_comparison")) {
    for (auto& e : result["design_comparison"]["entries"]) {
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
  result["plots"] = plots;
  write_json_atomic((root / "study.json").string(), result);
  return result;
}

}  // namespace helica
