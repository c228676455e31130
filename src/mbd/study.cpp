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
#include "scaling/compare.hpp"
#include "scaling/plot.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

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

std::size_t distinct_speeds(const std::vector<StudyPoint>& points) {
  std::set<double> s;
  for (const auto& p : points) s.insert(p.rpm);
  return s.size();
}

// The runs' results as the scaling comparison takes them.
std::vector<StudyPoint> finished_points(const nlohmann::json& runs) {
  std::vector<StudyPoint> points;
  for (const auto& run : runs) {
    if (run["status"] != "ok") continue;
    const auto& v = run["vehicle"];
    points.push_back({run["design"].get<std::string>(), run["gravity"].get<std::string>(),
                      run["gravity_m_s2"].get<double>(), run["rpm"].get<double>(), number_at(v, "total_power_W"),
                      number_at(v, "velocity_m_s"), v.value("steady", false)});
  }
  return points;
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
  for (const std::string& path : study.spec.designs) {
    StudyDesign d = load_study_design(path);
    for (const auto& other : study.designs) {
      if (other.name == d.name) {
        throw Error(fmt::format("{}: [study] designs: '{}' and '{}' are both named '{}' (designs are named by their "
                                "file stem); rename one", study.config_path, other.setup.config_path,
                                d.setup.config_path, d.name));
      }
    }
    study.designs.push_back(std::move(d));
  }
  return study;
}

std::string study_bed_file(const StudyDesign& design, const StudyGravity& gravity) {
  const fs::path own = design.setup.bed.file;
  if (same_gravity(design.setup.model.settings.gravity.norm(), gravity.magnitude)) return own.string();
  return (own.parent_path() / (own.stem().string() + "_" + gravity.label + own.extension().string())).string();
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
  if (plan.gravities.empty()) throw Error(fmt::format("{}: no gravity to study", study.config_path));
  if (const std::string problem = gravity_problem(plan.gravities); !problem.empty()) {
    throw Error(fmt::format("{}: {}", study.config_path, problem));
  }
  const auto& spec = study.spec;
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
      const double speed_factor = spec.scale_speed_with_gravity ? std::sqrt(gravity.magnitude / kStudyEarthGravity) : 1;
      const double time_factor = spec.scale_time_with_gravity ? std::sqrt(kStudyEarthGravity / gravity.magnitude) : 1;
      std::vector<double> speeds;
      for (double rpm : plan.rpm) speeds.push_back(rpm * speed_factor);
      if (const std::string problem = speed_problem(speeds); !problem.empty()) {
        throw Error(fmt::format("{}: {} at {}: {}", study.config_path, design.name, gravity.label, problem));
      }
      for (std::size_t i = 0; i < speeds.size(); ++i) {
        StudyRun run;
        run.design = d;
        run.gravity = g;
        run.earth_rpm = plan.rpm[i];
        run.rpm = speeds[i];
        run.time_factor = time_factor;
        run.duration = earth_duration * time_factor;
        run.folder = (fs::path(study.output) / design.name / gravity.label / sweep_run_folder(run.rpm)).string();
        run.bed_file = study_bed_file(design, gravity);
        plan.runs.push_back(run);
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
  if (!design.settle_speed_given) s.bed.settle_speed = default_settle_speed(gravity.magnitude, s.medium.mean_size);
  if (own_g > 0 && gravity.magnitude < own_g) s.bed.settle_time_max *= std::sqrt(own_g / gravity.magnitude);
  s.output.directory = run.folder;
  s.duration = run.duration;
  // A run differs from its config in gravity, speed and times: a plain `helica run --restart`
  // of the config must not continue it, so its hash says so.
  s.config_hash = fmt::format("{}+study:g={},rpm={},time_factor={}", design.setup.config_hash, gravity.magnitude,
                              run.rpm, run.time_factor);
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
  c.insert(c.end(), {"steady", "simulated_s", "wall_s"});
  return c;
}

const std::vector<std::string>& scaling_comparison_columns() {
  static const std::vector<std::string> columns = {
      "design",           "gravity",         "gravity_m_s2",        "law",
      "earth_rpm",        "rpm",             "earth_power_W",       "predicted_power_W",
      "simulated_power_W", "power_error",    "earth_velocity_m_s",  "predicted_velocity_m_s",
      "simulated_velocity_m_s", "velocity_error", "extrapolated",   "steady"};
  return columns;
}

nlohmann::json study_scaling_comparison(const std::vector<StudyPoint>& points, const std::vector<double>& earth_rpm,
                                        const std::vector<StudyGravity>& gravities,
                                        const std::vector<std::pair<std::string, scaling::VehicleKind>>& designs) {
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
  for (const auto& [name, kind] : designs) {
    std::vector<StudyPoint> earth;
    for (const auto& p : points) {
      if (p.design == name && is_earth(p.gravity)) earth.push_back(p);
    }
    for (const StudyGravity& g : gravities) {
      if (is_earth(g.magnitude)) continue;
      std::vector<StudyPoint> other;
      for (const auto& p : points) {
        if (p.design == name && same_gravity(p.gravity, g.magnitude)) other.push_back(p);
      }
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
      if (earth_speeds < 2 || other_speeds < 2) {
        e["note"] = fmt::format(
            "not compared: the law is applied through linear fits of power and velocity against speed, which need "
            "finished runs at two or more speeds at each gravity; there are {} at Earth gravity and {} at {}",
            earth_speeds, other_speeds, g.label);
        out["entries"].push_back(e);
        continue;
      }
      scaling::Design base;
      base.kind = kind;
      base.name = name;
      base.gravity = kStudyEarthGravity;
      base.omega = scaling::rpm_to_rad_s(earth_rpm);
      const auto runs_of = [&](const std::vector<StudyPoint>& pts) {
        std::vector<scaling::Run> runs;
        for (const auto& p : pts) {
          runs.push_back({p.design, scaling::rpm_to_rad_s(p.rpm), p.power_W, p.velocity_m_s, "",
                          fmt::format("{} at {}, {:g} rpm", p.design, p.gravity_label, p.rpm)});
        }
        return runs;
      };
      const bool steady = std::all_of(earth.begin(), earth.end(), [](const StudyPoint& p) { return p.steady; }) &&
                          std::all_of(other.begin(), other.end(), [](const StudyPoint& p) { return p.steady; });
      try {
        const scaling::Comparison c =
            scaling::compare(base, scaling::Scalars{1.0, 1.0, q}, runs_of(earth), runs_of(other));
        for (std::size_t i = 0; i < c.rows.size(); ++i) {
          const scaling::ComparisonRow& r = c.rows[i];
          // Rows follow the base design's speeds, which are earth_rpm (kept exact, not via rad/s).
          e["rows"].push_back({{"earth_rpm", earth_rpm[i]},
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
        e["earth_fit"] = fits_json(c.prediction.base_fit);
        e["fit"] = fits_json(c.companion_fit);
        if (!steady) e["warning"] = "some of the runs compared did not reach steady state: for information only";
      } catch (const Error& err) {
        e["note"] = fmt::format("not compared: {}", err.what());
      }
      out["entries"].push_back(e);
    }
  }
  return out;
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
    dj["bed_files"] = beds;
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
                        {"gravities", gravities},
                        {"earth_gravity_m_s2", kStudyEarthGravity},
                        {"scale_speed_with_gravity", study.spec.scale_speed_with_gravity},
                        {"scale_time_with_gravity", study.spec.scale_time_with_gravity},
                        {"designs", designs},
                        {"columns", study_columns(most_motors(study))},
                        {"table", (root / "study.csv").string()},
                        {"comparison_table", (root / "scaling_comparison.csv").string()},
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
      std::fprintf(stderr, "study: run %zu of %zu, %s at %s (%g m/s^2), %g rpm -> %s%s\n", i + 1, plan.runs.size(),
                   design.name.c_str(), gravity.label.c_str(), gravity.magnitude, run.rpm, run.folder.c_str(),
                   ro.restart ? " (restart)" : "");
    }
    nlohmann::json entry{{"design", design.name},   {"gravity", gravity.label},   {"gravity_m_s2", gravity.magnitude},
                         {"earth_rpm", run.earth_rpm}, {"rpm", run.rpm},           {"duration_s", run.duration},
                         {"time_factor", run.time_factor}, {"folder", run.folder}, {"bed_file", run.bed_file}};
    try {
      StudyRunInputs in = study_run_inputs(design, gravity, run);
      std::vector<double> motor_rpm;
      for (const auto& m : in.vehicle.motors) motor_rpm.push_back(m.rpm);
      entry["motor_rpm"] = motor_rpm;
      VehicleCoSimulator cosim(in.vehicle, in.setup);
      const nlohmann::json summary = run_dem(in.setup, ro, &cosim);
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
      entry["simulated_s"] = summary["time"]["end_s"].get<double>() - motion_start;
      if (summary.contains("bed")) entry["bed"] = summary["bed"];
      const nlohmann::json vehicle = summary.value("vehicle", nlohmann::json::object());
      if (summary["status"] == "completed" && vehicle.contains("velocity_m_s")) {
        entry["status"] = "ok";
        entry["vehicle"] = vehicle;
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
    result["scaling_comparison"] = study_scaling_comparison(finished_points(result["runs"]), plan.rpm,
                                                            plan.gravities, kinds);
    write_file_atomic((root / "study.csv").string(), study_table(study, result));
    write_file_atomic((root / "scaling_comparison.csv").string(), comparison_table(result["scaling_comparison"]));
    write_json_atomic((root / "study.json").string(), result);
  }
  // One predicted-against-simulated figure per design and other gravity (PNG + SVG).
  nlohmann::json plots = nlohmann::json::array();
  for (const auto& e : result["scaling_comparison"]["entries"]) {
    if (!e.contains("rows") || e["rows"].empty()) continue;
    std::vector<scaling::PlotPoint> points;
    for (const auto& r : e["rows"]) {
      const std::string label = fmt::format("{:.3g} rpm", number_at(r, "rpm"));
      const double pp = number_at(r, "predicted_power_W"), ps = number_at(r, "simulated_power_W");
      if (std::isfinite(pp) && std::isfinite(ps)) points.push_back({"power", "W", label, pp, ps});
      const double vp = number_at(r, "predicted_velocity_m_s"), vs = number_at(r, "simulated_velocity_m_s");
      if (std::isfinite(vp) && std::isfinite(vs)) points.push_back({"velocity", "m/s", label, vp, vs});
    }
    if (points.empty()) continue;
    const std::string prefix =
        (root / fmt::format("scaling_{}_{}", e["design"].get<std::string>(), e["gravity"].get<std::string>())).string();
    try {
      scaling::write_comparison_plot(prefix, points,
                                     fmt::format("{} at {}: {} law from Earth runs vs simulated",
                                                 e["design"].get<std::string>(), e["gravity"].get<std::string>(),
                                                 e["law"].get<std::string>()));
      plots.push_back(prefix + ".png");
      if (!options.run.quiet) std::fprintf(stderr, "study: figure %s.png (and .svg)\n", prefix.c_str());
    } catch (const Error& err) {
      // A missing matplotlib costs the figure, not the study.
      result["plot_note"] = err.what();
      if (!options.run.quiet) std::fprintf(stderr, "study: no plot: %s\n", err.what());
    }
  }
  result["plots"] = plots;
  write_json_atomic((root / "study.json").string(), result);
  return result;
}

}  // namespace helica
