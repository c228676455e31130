#include "app/study_plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "app/sweep_job.hpp"
#include "core/error.hpp"
#include "core/text.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "materials/gravity.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

constexpr long long kMaxReplicates = 100;

bool same_gravity(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b)); }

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
  for (const auto& m : d.vehicle.motors) kinds.insert(body_kind_name(d.setup.model.mesh_bodies[m.mesh_body].shape_kind));
  if (kinds == std::set<std::string>{body_kind_name(BodyKind::screw)}) {
    d.law_kind = scaling::VehicleKind::screw;
  } else if (kinds == std::set<std::string>{body_kind_name(BodyKind::wheel)}) {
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
  d.vehicle = read_craft(*vt, d.setup);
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

}  // namespace

bool same_study_gravity(double a, double b) { return same_gravity(a, b); }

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

StudySpec read_study_spec(const ConfigTable& t, double config_gravity) {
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
  for (const std::string& d : t.get_paths("designs")) {
    const fs::path p = d;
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
    study.spec = read_study_spec(*st, g);
  } else {
    // No [study]: speeds must come from the command line; the gravity is the config's.
    study.spec = read_study_spec(ConfigDocument::from_string("", config_path).root(), g);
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
      d.own_rpm = read_study_spec(*st, d.setup.model.settings.gravity.norm()).rpm;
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

}  // namespace helica
