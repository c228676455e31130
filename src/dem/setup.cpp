#include "dem/setup.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.hpp"
#include "core/machine_memory.hpp"
#include "core/text.hpp"
#include "dem/bed.hpp"
#include "io/config.hpp"
#include "geometry/body.hpp"
#include "materials/gravity.hpp"

namespace helica {

namespace fs = std::filesystem;

Vec3 ContainerSpec::bbox_min() const {
  if (kind == Kind::box) return min;
  const Vec3 a = axis * (length / 2);
  Vec3 r;
  for (int k = 0; k < 3; ++k) {
    const double ext = radius * std::sqrt(std::max(0.0, 1.0 - axis[k] * axis[k]));
    r[k] = centre[k] - std::abs(a[k]) - ext;
  }
  return r;
}

Vec3 ContainerSpec::bbox_max() const {
  if (kind == Kind::box) return max;
  const Vec3 a = axis * (length / 2);
  Vec3 r;
  for (int k = 0; k < 3; ++k) {
    const double ext = radius * std::sqrt(std::max(0.0, 1.0 - axis[k] * axis[k]));
    r[k] = centre[k] + std::abs(a[k]) + ext;
  }
  return r;
}

bool ContainerSpec::contains(const Vec3& x, double margin) const {
  if (kind == Kind::box) {
    return (x.array() >= min.array() + margin).all() && (x.array() <= max.array() - margin).all();
  }
  const Vec3 d = x - centre;
  const double along = d.dot(axis);
  const double radial = (d - along * axis).norm();
  return std::abs(along) <= length / 2 - margin && radial <= radius - margin;
}

double ContainerSpec::floor_z() const { return bbox_min().z(); }

void add_container_walls(const ContainerSpec& c, DemModel& model) {
  auto plane = [&](const std::string& name, const Vec3& p, const Vec3& n) {
    Wall w;
    w.kind = Wall::Kind::plane;
    w.name = name;
    w.point = p;
    w.normal = n.normalized();
    w.material = c.material;
    model.walls.push_back(w);
  };
  if (c.kind == ContainerSpec::Kind::box) {
    plane("box_x_min", c.min, Vec3::UnitX());
    plane("box_x_max", c.max, -Vec3::UnitX());
    plane("box_y_min", c.min, Vec3::UnitY());
    plane("box_y_max", c.max, -Vec3::UnitY());
    plane("box_z_min", c.min, Vec3::UnitZ());
    if (!c.open_top) plane("box_z_max", c.max, -Vec3::UnitZ());
    return;
  }
  Wall w;
  w.kind = Wall::Kind::cylinder;
  w.name = "cylinder";
  w.point = c.centre;
  w.axis = c.axis;
  w.radius = c.radius;
  w.material = c.material;
  model.walls.push_back(w);
  plane("cylinder_end_min", c.centre - c.axis * (c.length / 2), c.axis);
  plane("cylinder_end_max", c.centre + c.axis * (c.length / 2), -c.axis);
}

std::vector<double> place_bodies_below_surface(DemSetup& setup, double surface_z) {
  std::vector<double> dz(setup.model.mesh_bodies.size(), 0.0);
  for (std::size_t b = 0; b < dz.size() && b < setup.body_top_below_surface.size(); ++b) {
    const double depth = setup.body_top_below_surface[b];
    if (std::isnan(depth)) continue;
    const MeshBodySpec& body = setup.model.mesh_bodies[b];
    double top = -std::numeric_limits<double>::infinity();
    for (const Vec3& v : body.mesh->vertices) top = std::max(top, body.initial_pose.to_world(v).z());
    dz[b] = (surface_z - depth) - top;
  }
  shift_bodies(setup, dz);
  return dz;
}

void shift_bodies(DemSetup& setup, const std::vector<double>& dz) {
  if (dz.size() != setup.model.mesh_bodies.size()) {
    throw Error(fmt::format("{}: {} body shifts for {} mesh bodies (a checkpoint of another config?)",
                            setup.config_path, dz.size(), setup.model.mesh_bodies.size()));
  }
  for (std::size_t b = 0; b < dz.size(); ++b) {
    setup.model.mesh_bodies[b].initial_pose.position.z() += dz[b];
    setup.model.mesh_bodies[b].motion.axis_point.z() += dz[b];
  }
}

void read_noise_scaling(const ConfigTable& t, SteadyOptions& o) {
  o.noise_sigmas = t.get_in_range("steady_noise_sigmas", 0.0, 0.0, 10.0, false, false);
  o.max_tolerance = t.get_in_range("steady_max_tolerance", std::max(0.05, o.tolerance), 0.0, 1.0, true, false);
  if (o.noise_sigmas > 0 && o.max_tolerance < o.tolerance) {
    t.fail("steady_max_tolerance", fmt::format("{:g} is below steady_tolerance = {:g}", o.max_tolerance, o.tolerance));
  }
  if (o.noise_sigmas == 0 && t.has("steady_max_tolerance")) {
    t.fail("steady_max_tolerance", "applies only with steady_noise_sigmas > 0 (the noise-scaled tolerance)");
  }
}

namespace {

std::string resolve(const std::string& dir, const std::string& p) {
  if (p.empty()) return p;
  fs::path path(p);
  return path.is_absolute() ? path.string() : (fs::path(dir) / path).lexically_normal().string();
}

GrainComponent read_component(const ConfigTable& t, DemModel& model, const MaterialLibrary& lib,
                              const std::string& default_material) {
  GrainComponent c;
  const std::string material = t.get_string("material", default_material);
  if (material.empty()) t.fail("material", "is required (e.g. \"glass_beads\")");
  if (!lib.has(material)) {
    try {
      lib.material(material);
    } catch (const Error& e) {
      t.fail("material", e.what());
    }
  }
  int index = -1;
  for (std::size_t i = 0; i < model.materials.size(); ++i) {
    if (model.materials[i].name == material) index = static_cast<int>(i);
  }
  if (index < 0) {
    model.materials.push_back(lib.material(material));
    index = static_cast<int>(model.materials.size() - 1);
  }
  c.material = index;

  const std::string shape = t.get_string("shape", "sphere");
  const double size = t.require_positive("diameter");
  if (size > 1.0) t.fail("diameter", fmt::format("{} m is not a grain size (SI units: 2 mm is 0.002)", size));
  ParticleShape ps;
  if (shape == "sphere") {
    ps = sphere_shape(size);
  } else if (shape == "bisphere") {
    const double ar = t.get_in_range("aspect_ratio", 1.1, 1.0, 3.0, false, false);
    ps = bisphere_shape(size, ar);
  } else if (shape == "tetrasphere") {
    ps = tetrasphere_shape(size);
  } else if (shape == "clump") {
    // spheres = [[x, y, z, r], ...] in metres, for a grain of nominal size `diameter`.
    if (!t.is_array("spheres")) t.fail("spheres", "clump needs spheres = [[x, y, z, r], ...] (m)");
    std::vector<ClumpSphere> list;
    for (const auto& row : t.get_double_rows("spheres", 4)) {
      if (!(row[3] > 0)) t.fail("spheres", fmt::format("sphere radius must be > 0, got {}", row[3]));
      list.push_back({Vec3(row[0], row[1], row[2]), row[3]});
    }
    if (list.empty()) t.fail("spheres", "needs at least one sphere");
    ps = make_shape("clump", list);
  } else {
    t.fail("shape", fmt::format("unknown shape '{}' (sphere, bisphere, tetrasphere, clump)", shape));
  }
  ps.name = shape;
  c.shape = static_cast<std::uint32_t>(model.shapes.size());
  model.shapes.push_back(ps);
  c.nominal_size = size;
  c.size.mean = size;
  if (t.has("sizes")) {
    c.size.kind = SizeDistribution::Kind::list;
    c.size.sizes = t.get_doubles("sizes");
    c.size.fractions = t.get_doubles("size_fractions");
    if (c.size.sizes.empty()) t.fail("sizes", "must not be empty");
    if (c.size.fractions.empty()) c.size.fractions.assign(c.size.sizes.size(), 1.0);
    if (c.size.fractions.size() != c.size.sizes.size()) {
      t.fail("size_fractions", fmt::format("has {} entries but sizes has {}", c.size.fractions.size(),
                                           c.size.sizes.size()));
    }
    double sum = 0;
    for (std::size_t i = 0; i < c.size.sizes.size(); ++i) {
      if (!(c.size.sizes[i] > 0)) t.fail("sizes", "sizes must be > 0");
      if (!(c.size.fractions[i] >= 0)) t.fail("size_fractions", "fractions must be >= 0");
      sum += c.size.fractions[i];
    }
    if (!(sum > 0)) t.fail("size_fractions", "fractions must not all be zero");
    for (auto& f : c.size.fractions) f /= sum;
  } else if (t.has("size_sd")) {
    c.size.kind = SizeDistribution::Kind::normal;
    c.size.sd = t.get_in_range("size_sd", 0, 0, size / 3, false, false);
    c.size.clip_sd = t.get_in_range("size_clip_sd", 2.5, 0.1, 6, false, false);
    if (c.size.sd == 0) c.size.kind = SizeDistribution::Kind::fixed;
  }
  return c;
}

// [analysis]: steady_window (s), steady_tolerance (relative), average_last (s), the
// steady-state test of SPEC section 8 applied to the body loads at the end of a run, and the
// optional noise-scaled tolerance (steady_noise_sigmas, steady_max_tolerance).
SteadyOptions read_analysis(const ConfigTable& root) {
  SteadyOptions o;
  if (auto at = root.table("analysis")) {
    o.window_s = at->get_in_range("steady_window", o.window_s, 0.0, 1e6, true, false);
    o.tolerance = at->get_in_range("steady_tolerance", o.tolerance, 0.0, 1.0, true, false);
    o.average_last_s = at->get_in_range("average_last", o.average_last_s, 0.0, 1e6, true, false);
    read_noise_scaling(*at, o);
    at->finish();
  }
  return o;
}

// [sweep]: rpm = [...] (signed, replacing the body's [bodies.motion] rpm), body = "name".
SweepSpec read_sweep(const ConfigTable& root, const DemModel& model) {
  SweepSpec sw;
  if (auto st = root.table("sweep")) {
    if (st->has("rpm")) {
      if (!st->is_array("rpm")) st->fail("rpm", "must be a list of speeds, e.g. rpm = [30, 45, 60]");
      sw.rpm = st->get_doubles("rpm");
      if (sw.rpm.empty()) st->fail("rpm", "must list at least one speed");
      for (double r : sw.rpm) {
        if (!std::isfinite(r) || std::abs(r) > 1e5) st->fail("rpm", fmt::format("{} is not a usable speed", r));
      }
    }
    sw.body = st->get_string("body", "");
    if (!sw.body.empty()) {
      std::vector<std::string> names;
      for (const auto& b : model.mesh_bodies) names.push_back(b.name);
      if (std::find(names.begin(), names.end(), sw.body) == names.end()) {
        st->fail("body", fmt::format("no [[bodies]] entry is named '{}' (bodies: {})", sw.body,
                                     names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "))));
      }
    }
    st->finish();
  }
  return sw;
}

}  // namespace

double default_settle_speed(double gravity, double mean_grain_size) {
  return 0.01 * std::sqrt(std::max(gravity, 0.01) * mean_grain_size);
}

double default_active_rest_speed(double gravity, double mean_grain_size) {
  return 10 * default_settle_speed(gravity, mean_grain_size);
}

DemSetup read_dem_setup(const ConfigDocument& doc, const std::string& output_override) {
  const ConfigTable& root = doc.root();
  DemSetup s;
  s.config_path = root.file();
  s.config_hash = doc.content_hash();
  const std::string dir = doc.directory();

  s.library = MaterialLibrary::presets();
  s.library.read_config(root);

  // [environment]
  if (auto env = root.table("environment")) {
    s.model.settings.gravity = gravity_from_config(*env, "gravity");
    env->finish();
  }

  // [medium]: one grain kind, or [[medium.components]] with number fractions.
  ConfigTable medium = root.require_table("medium");
  const std::string default_material = medium.get_string("material", "");
  if (medium.has("components")) {
    double total = 0;
    for (const ConfigTable& ct : medium.table_array("components")) {
      GrainComponent c = read_component(ct, s.model, s.library, default_material);
      c.fraction = ct.get_in_range("fraction", 1.0, 0.0, 1e9, true, false);
      total += c.fraction;
      ct.finish();
      s.medium.components.push_back(c);
    }
    if (s.medium.components.empty()) medium.fail("components", "needs at least one [[medium.components]]");
    for (auto& c : s.medium.components) c.fraction /= total;
  } else {
    s.medium.components.push_back(read_component(medium, s.model, s.library, default_material));
  }
  medium.finish();
  for (const auto& c : s.medium.components) {
    s.medium.mean_size += c.fraction * c.nominal_size;
    const double scale = c.size.max_size() / c.nominal_size;
    s.medium.max_extent = std::max(s.medium.max_extent, 2 * s.model.shapes[c.shape].bounding_radius * scale);
  }

  // [container]
  ConfigTable ct = root.require_table("container");
  const std::string kind = ct.get_string("type", "box");
  const std::string cmat = ct.require_string("material");
  if (!s.library.has(cmat)) {
    try {
      s.library.material(cmat);
    } catch (const Error& e) {
      ct.fail("material", e.what());
    }
  }
  auto& cs = s.container;
  {
    int index = -1;
    for (std::size_t i = 0; i < s.model.materials.size(); ++i) {
      if (s.model.materials[i].name == cmat) index = static_cast<int>(i);
    }
    if (index < 0) {
      s.model.materials.push_back(s.library.material(cmat));
      index = static_cast<int>(s.model.materials.size() - 1);
    }
    cs.material = index;
  }
  if (kind == "box") {
    cs.kind = ContainerSpec::Kind::box;
    cs.min = ct.get_vec3("min", Vec3::Zero());
    cs.max = ct.require_vec3("max");
    cs.open_top = ct.get_bool("open_top", true);
    if (!((cs.max - cs.min).array() > 0).all()) ct.fail("max", "must exceed min in every coordinate");
  } else if (kind == "cylinder") {
    cs.kind = ContainerSpec::Kind::cylinder;
    cs.centre = ct.get_vec3("centre", Vec3::Zero());
    cs.axis = ct.get_vec3("axis", Vec3::UnitZ());
    if (!(cs.axis.norm() > 0)) ct.fail("axis", "must be a non-zero vector");
    cs.axis.normalize();
    cs.radius = ct.require_positive("radius");
    cs.length = ct.require_positive("length");
  } else {
    ct.fail("type", fmt::format("unknown container type '{}' (box, cylinder)", kind));
  }
  ct.finish();
  add_container_walls(cs, s.model);

  // Every grain material must be able to touch every grain material and the walls.
  for (const auto& a : s.medium.components) {
    for (const auto& b : s.medium.components) {
      const std::string& na = s.model.materials[a.material].name;
      const std::string& nb = s.model.materials[b.material].name;
      if (!s.library.has_interaction(na, nb)) {
        medium.fail("material", fmt::format("no interaction defined for '{}'-'{}': add [interactions.{}-{}] with "
                                            "restitution, friction and rolling_friction",
                                            na, nb, na, nb));
      }
    }
    const std::string& na = s.model.materials[a.material].name;
    const std::string& nw = s.model.materials[cs.material].name;
    if (!s.library.has_interaction(na, nw)) {
      ct.fail("material", fmt::format("no interaction defined for '{}'-'{}': add [interactions.{}-{}] with "
                                      "restitution, friction and rolling_friction",
                                      na, nw, na, nw));
    }
  }
  // [[bodies]]: triangle-mesh bodies with prescribed motion (docs/dem_mesh.md). Each holds one
  // shape table ([bodies.screw], [bodies.wheel] or [bodies.mesh], as read_body_shape), name,
  // material (default "abs", the study's geometry), slices (default 0) with slice_min /
  // slice_max (body-frame coordinate along the spin axis, default: the mesh's extent),
  // [bodies.pose] (read_pose) and [bodies.motion] (read_motion; default: at rest).
  if (root.has("bodies")) {
    for (const ConfigTable& bt : root.table_array("bodies")) {
      const std::string name = bt.get_string("name", fmt::format("body{}", s.model.mesh_bodies.size()));
      for (const auto& other : s.model.mesh_bodies) {
        if (other.name == name) bt.fail("name", fmt::format("two bodies are named '{}'", name));
      }
      const std::string bmat = bt.get_string("material", "abs");
      try {
        s.library.material(bmat);
      } catch (const Error& e) {
        bt.fail("material", e.what());
      }
      int index = -1;
      for (std::size_t i = 0; i < s.model.materials.size(); ++i) {
        if (s.model.materials[i].name == bmat) index = static_cast<int>(i);
      }
      if (index < 0) {
        s.model.materials.push_back(s.library.material(bmat));
        index = static_cast<int>(s.model.materials.size() - 1);
      }
      for (const auto& c : s.medium.components) {
        const std::string& na = s.model.materials[c.material].name;
        if (!s.library.has_interaction(na, bmat)) {
          bt.fail("material", fmt::format("no interaction defined for '{}'-'{}': add [interactions.{}-{}] with "
                                          "restitution, friction and rolling_friction",
                                          na, bmat, na, bmat));
        }
      }
      const BodyShape shape = read_body_shape(bt);
      Pose pose;
      if (auto pt = bt.table("pose")) pose = read_pose(*pt, shape.spin_axis);
      PrescribedMotion motion;
      if (auto mt = bt.table("motion")) {
        motion = read_motion(*mt, pose, shape.spin_axis);
      } else {
        motion.axis_world = pose.rotate(shape.spin_axis).normalized();
        motion.axis_point = pose.position;
      }
      // The study places the screw relative to the bed surface (blade tops level with it, or
      // buried 4 cm), which is only known once the bed has settled: the runner moves the body.
      const double nan = std::numeric_limits<double>::quiet_NaN();
      s.body_top_below_surface.push_back(bt.has("top_below_surface")
                                             ? bt.get_in_range("top_below_surface", 0.0, -1.0, 10.0, false, false)
                                             : nan);
      SliceSpec slices;
      slices.count = static_cast<std::size_t>(bt.get_in_range("slices", 0.0, 0.0, 1e6, false, false));
      slices.axis_body = shape.spin_axis;
      double lo = 1e300, hi = -1e300;
      for (const Vec3& v : shape.mesh.vertices) {
        lo = std::min(lo, v.dot(shape.spin_axis));
        hi = std::max(hi, v.dot(shape.spin_axis));
      }
      slices.axial_min = bt.get_double("slice_min", lo);
      slices.axial_max = bt.get_double("slice_max", hi);
      if (slices.count > 0 && !(slices.axial_max > slices.axial_min)) {
        bt.fail("slice_max", "must exceed slice_min");
      }
      bt.finish();
      s.model.mesh_bodies.push_back(make_mesh_body(name, shape.mesh, index, pose, motion, slices));
      s.model.mesh_bodies.back().shape_kind = shape.kind;
      if (shape.screw) s.model.mesh_bodies.back().pitch = shape.screw->pitch;
      if (shape.wheel) s.model.mesh_bodies.back().rim_radius = shape.wheel->radius();
    }
  }
  s.model.build_pair_table(s.library);

  // [simulation]
  ConfigTable sim = root.require_table("simulation");
  auto& ts = s.time_step;
  ts.smallest_radius = 1e300;
  for (const auto& c : s.medium.components) {
    const double r = s.model.shapes[c.shape].min_sphere_radius * c.size.min_size() / c.nominal_size;
    const double tr = rayleigh_time(r, s.model.materials[c.material]);
    if (ts.rayleigh_time == 0 || tr < ts.rayleigh_time) {
      ts.rayleigh_time = tr;
      ts.smallest_radius = r;
      ts.material = s.model.materials[c.material].name;
    }
  }
  const double fraction = sim.get_in_range("time_step_fraction", 0.2, 0.0, 1.0, true, false);
  ts.max_fraction = 0.4;
  ts.unsafe_allowed = sim.get_bool("allow_unsafe_time_step", false);
  ts.time_step = sim.has("time_step") ? sim.require_positive("time_step") : fraction * ts.rayleigh_time;
  ts.fraction = ts.time_step / ts.rayleigh_time;
  if (ts.fraction > ts.max_fraction && !ts.unsafe_allowed) {
    sim.fail(sim.has("time_step") ? "time_step" : "time_step_fraction",
             fmt::format("time step {:.4g} s is {:.1f} % of the Rayleigh time {:.4g} s of the smallest grain "
                         "sphere (radius {:.4g} m, {}); the safe bound is {:.0f} %. Use a step <= {:.4g} s, or set "
                         "allow_unsafe_time_step = true",
                         ts.time_step, 100 * ts.fraction, ts.rayleigh_time, ts.smallest_radius, ts.material,
                         100 * ts.max_fraction, ts.max_fraction * ts.rayleigh_time));
  }
  ts.impact_speed = sim.get_positive("impact_speed", 1.0);
  {
    const auto& m = s.model.materials[s.medium.components[0].material];
    const double r = ts.smallest_radius;
    const double mass = m.density * 4.0 / 3.0 * kPi * r * r * r;
    const double e_star = m.youngs_modulus / (2 * (1 - m.poisson_ratio * m.poisson_ratio));
    ts.hertz_time = hertz_contact_time(mass / 2, r / 2, e_star, ts.impact_speed);
  }
  auto& set = s.model.settings;
  set.time_step = ts.time_step;
  set.active_distance = sim.get_in_range("active_distance", 0.0, 0.0, 1e3, false, false);
  // With an active region a rebuild walks every grain while only the active ones have
  // candidates to evaluate, so fewer rebuilds for a few more candidates pay (docs/dem.md).
  set.skin = sim.get_positive("skin", (set.active_distance > 0 ? kActiveRegionSkin : kDefaultSkin) * s.medium.mean_size);
  set.active_rest_speed = sim.get_in_range(
      "active_rest_speed", default_active_rest_speed(set.gravity.norm(), s.medium.mean_size), 0.0, 1e3, false, false);
  set.threads = sim.get_int_in_range("threads", 1, 1, 1024);
  const std::string rolling = sim.get_string("rolling_model", rolling_model_name(RollingModel::constant_torque));
  if (const auto m = rolling_model_named(rolling)) {
    set.rolling = *m;
  } else {
    sim.fail("rolling_model", fmt::format("unknown rolling model '{}' ({})", rolling, fmt::join(rolling_model_names(), ", ")));
  }
  const std::string cohesion = sim.get_string("cohesion_model", cohesion_model_name(CohesionModel::none));
  if (const auto m = cohesion_model_named(cohesion)) {
    set.cohesion = *m;
  } else {
    const std::string hint = closest_match(cohesion, cohesion_model_names());
    sim.fail("cohesion_model", fmt::format("unknown cohesion model '{}'{} ({})", cohesion,
                                           hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint),
                                           fmt::join(cohesion_model_names(), ", ")));
  }
  // A cohesion energy density is a parameter of the SJKR model: given without it, it would do
  // nothing, and the model without one pulls nothing.
  double most_cohesion = 0;
  for (const PairParams& p : s.model.pair_table) most_cohesion = std::max(most_cohesion, p.cohesion_energy_density);
  if (set.cohesion == CohesionModel::none && most_cohesion > 0) {
    sim.fail("cohesion_model", "an [interactions] pair gives cohesion_energy_density > 0, which only the "
                               "cohesion model \"sjkr\" uses: set cohesion_model = \"sjkr\" (or remove it)");
  }
  if (set.cohesion == CohesionModel::sjkr && !(most_cohesion > 0)) {
    sim.fail("cohesion_model", "\"sjkr\" pulls with each [interactions] pair's cohesion_energy_density (J/m^3), "
                               "and none gives one > 0");
  }
  const std::string kernel = sim.get_string("force_kernel", "fast");
  if (kernel == "fast") {
    set.kernel = ForceKernel::fast;
  } else if (kernel == "reference") {
    set.kernel = ForceKernel::reference;
  } else {
    sim.fail("force_kernel", fmt::format("unknown force kernel '{}' (fast, reference)", kernel));
  }
  const std::string prefetch = sim.get_string("prefetch", "auto");
  if (prefetch == "auto") {
    set.prefetch = PartnerPrefetch::automatic;
  } else if (prefetch == "on") {
    set.prefetch = PartnerPrefetch::on;
  } else if (prefetch == "off") {
    set.prefetch = PartnerPrefetch::off;
  } else {
    sim.fail("prefetch", fmt::format("unknown prefetch setting '{}' (auto, on, off)", prefetch));
  }
  set.max_overlap_ratio = sim.get_in_range("max_overlap_ratio", 0.2, 0.0, 1.0, true, false);
  set.check_interval = sim.get_int_in_range("check_interval", 100, 1, 1000000);
  s.duration = sim.get_in_range("duration", 0.0, 0.0, 1e6, false, false);
  sim.finish();
  {
    const Vec3 lo = cs.bbox_min(), hi = cs.bbox_max();
    const Vec3 margin = 0.25 * (hi - lo) + Vec3::Constant(0.05);
    set.domain_lo = lo - margin;
    set.domain_hi = hi + margin + Vec3(0, 0, 1.0);  // open tops: grains may be thrown upwards
  }

  // [output]
  const std::string stem = fs::path(root.file()).stem().string();
  auto& out = s.output;
  if (auto ot = root.table("output")) {
    out.directory = ot->get_path("directory", "out/" + stem);
    out.series_interval = ot->get_in_range("series_interval", 1e-3, 0, 1e6, true, false);
    out.vtk_interval = ot->get_in_range("vtk_interval", 0, 0, 1e6, false, false);
    out.checkpoint_interval = ot->get_in_range("checkpoint_interval", 0.05, 0, 1e6, false, false);
    out.progress_interval = ot->get_in_range("progress_interval", 5, 0, 1e6, false, false);
    ot->finish();
  } else {
    out.directory = resolve(dir, "out/" + stem);
  }

  // [bed]
  ConfigTable bt = root.require_table("bed");
  auto& bed = s.bed;
  bed.fill_height = bt.require_double("fill_height");
  if (!(bed.fill_height > cs.floor_z()) || bed.fill_height > cs.bbox_max().z()) {
    bt.fail("fill_height", fmt::format("must lie between the container floor z = {:.4g} m and its top z = {:.4g} m",
                                       cs.floor_z(), cs.bbox_max().z()));
  }
  // The default bed lives in the config's own output folder, so runs sent elsewhere with
  // --output still share (and reuse) one settled bed.
  bed.file = bt.has("file") ? bt.get_path("file") : (fs::path(out.directory) / "bed.ckpt").string();
  const long long seed = bt.get_int("seed", 1);
  if (seed < 0) bt.fail("seed", "must be >= 0");
  bed.seed = static_cast<std::uint64_t>(seed);
  bed.settle_time_max = bt.get_in_range("settle_time_max", 3.0, 0, 1e4, true, false);
  const double g = set.gravity.norm();
  bed.settle_speed = bt.get_positive("settle_speed", default_settle_speed(g, s.medium.mean_size));
  bed.lattice_spacing = bt.get_in_range("lattice_spacing", 1.1, 1.0, 3.0, false, false);
  bed.insertion_fraction = bt.get_in_range("insertion_fraction", 0.62, 0.3, 0.74, false, false);
  bed.settle_drag_rate = bt.get_in_range("settle_drag_rate", 0.0, 0.0, 1e5, false, false);
  // The bed's size is known before a grain is made: one that cannot fit in memory is refused
  // here, with the estimate, instead of allocating until the machine runs out.
  {
    const BedEstimate est = estimate_bed(s);
    const double usable = static_cast<double>(usable_memory_bytes());
    if (!(est.bytes <= usable)) {
      bt.fail("fill_height",
              fmt::format("the bed would hold about {:.3g} grains ({:.3g} spheres of {:.3g} m mean size), a run on "
                          "them about {:.3g} GB, more than the {:.3g} GB of memory this process may use: use larger "
                          "grains, a smaller container or a lower fill_height",
                          static_cast<double>(est.grains), static_cast<double>(est.spheres), s.medium.mean_size,
                          est.bytes / 1e9, usable / 1e9));
    }
  }
  bt.finish();
  s.steady = read_analysis(root);
  s.sweep = read_sweep(root, s.model);
  if (!output_override.empty()) out.directory = fs::absolute(output_override).lexically_normal().string();
  return s;
}

}  // namespace helica
