#include "mbd/vehicle_spec.hpp"

#include <algorithm>
#include <filesystem>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/config.hpp"

namespace helica {

namespace fs = std::filesystem;

double MotorSpec::set_speed(double t) const {
  const double since = t - start_time;
  if (since <= 0) return 0;
  const double s = ramp_time > 0 ? std::min(since / ramp_time, 1.0) : 1.0;
  return s * omega();
}

Vec3 BoxMass::inertia() const {
  const Vec3 s2 = size.cwiseProduct(size);
  return mass / 12.0 * Vec3(s2.y() + s2.z(), s2.x() + s2.z(), s2.x() + s2.y());
}

double MotorSpec::envelope_radius(const TriangleMesh& mesh) const {
  double r = 0;
  for (const Vec3& v : mesh.vertices) {
    const Vec3 d = v - axis_point_body;
    r = std::max(r, (d - d.dot(axis_body) * axis_body).norm());
  }
  return r;
}

double CraftSpec::craft_mass() const {
  double m = chassis.mass + (weight_box ? weight_box->mass : 0.0);
  for (const auto& mo : motors) m += mo.mass.mass;
  for (const auto& a : attached) m += a.mass.mass;
  return m;
}

namespace {

// Mass properties of a mesh body from its mesh and material, or scaled to an explicit `mass`
// (a printed part is lighter than solid ABS: keep the shape's mass distribution).
SolidMassProperties part_mass(const ConfigTable& t, const MeshBodySpec& mb, double density) {
  SolidMassProperties mp;
  try {
    mp = mesh_mass_properties(*mb.mesh, density);
  } catch (const Error& e) {
    t.fail(t.has("mass") ? "mass" : "body",
           fmt::format("body '{}': {} (its inertia cannot be derived; use a closed mesh)", mb.name, e.what()));
  }
  if (t.has("mass")) {
    const double mass = t.require_positive("mass");
    mp.inertia *= mass / mp.mass;
    mp.mass = mass;
  }
  return mp;
}

BoxMass read_box(const ConfigTable& t, bool need_mass) {
  BoxMass b;
  b.mass = need_mass ? t.require_positive("mass") : t.get_in_range("mass", 0.0, 0.0, 1e6, false, false);
  b.size = t.require_vec3("size");
  if (!(b.size.minCoeff() > 0)) t.fail("size", "all three edge lengths must be > 0");
  b.offset = t.get_vec3("offset", Vec3::Zero());
  return b;
}

}  // namespace

CraftSpec read_craft(const ConfigTable& vt, DemSetup& setup) {
  CraftSpec v;
  auto& bodies = setup.model.mesh_bodies;
  if (vt.has("mjcf")) {
    const fs::path p = vt.get_path("mjcf");
    if (!fs::exists(p)) vt.fail("mjcf", fmt::format("file '{}' does not exist", p.string()));
    v.mjcf_file = fs::absolute(p).lexically_normal().string();
  }
  v.total_mass = vt.get_in_range("mass", 0.0, 0.0, 1e6, false, false);
  v.coupling_interval = vt.get_int_in_range("coupling_interval", 1, 1, 10000);  // DEM steps
  v.servo_time_constant = vt.get_positive("servo_time_constant", 0.01);
  const double dt = setup.model.settings.time_step;
  if (v.servo_time_constant < 10 * dt * v.coupling_interval) {
    vt.fail("servo_time_constant", fmt::format("{:.3g} s is below 10 multibody steps ({:.3g} s): the explicit "
                                               "servo would be unstable", v.servo_time_constant,
                                               10 * dt * v.coupling_interval));
  }
  v.max_motor_torque = vt.get_in_range("max_motor_torque", 0.0, 0.0, 1e6, false, false);
  v.chassis_body = vt.get_string("chassis_body", "chassis");
  v.fixed = vt.get_bool("fixed", false);
  v.container_guard = vt.get_bool("container_guard", true);
  v.end_of_bed_margin = vt.get_in_range("end_of_bed_margin", 0.0, 0.0, 10.0, false, false);
  if (v.end_of_bed_margin > 0 && !v.container_guard) {
    vt.fail("end_of_bed_margin", "needs container_guard = true (it measures the parts against the container walls)");
  }
  if (v.fixed && vt.has("mjcf")) vt.fail("fixed", "applies to the generated vehicle only (fix the chassis in the MJCF)");
  v.steady.window_s = vt.get_positive("steady_window", 1.0);
  v.steady.tolerance = vt.get_positive("steady_tolerance", 0.01);
  v.steady.average_last_s = vt.get_positive("average_last", 2.0);
  read_noise_scaling(vt, v.steady);
  v.forward = vt.get_vec3("forward", Vec3::UnitX());
  if (!(v.forward.norm() > 0)) vt.fail("forward", "must be a non-zero direction");
  v.forward.normalize();

  if (v.mjcf_file.empty()) {
    const ConfigTable ct = vt.require_table("chassis");
    v.chassis = read_box(ct, v.total_mass <= 0);
    v.chassis_position = ct.require_vec3("position");
    ct.finish();
    if (auto wt = vt.table("weight_box")) {
      v.weight_box = read_box(*wt, true);
      wt->finish();
    }
  }

  if (!vt.has("motors") && !vt.has("parts")) {
    vt.fail("motors", "a vehicle needs at least one [[vehicle.motors]] or [[vehicle.parts]] entry");
  }
  auto taken = [&](std::size_t index) {
    for (const auto& o : v.motors) {
      if (o.mesh_body == index) return true;
    }
    for (const auto& o : v.attached) {
      if (o.mesh_body == index) return true;
    }
    return false;
  };
  auto find_body = [&](const ConfigTable& t, const std::string& name) {
    auto it = std::find_if(bodies.begin(), bodies.end(), [&](const MeshBodySpec& b) { return b.name == name; });
    if (it == bodies.end()) t.fail("body", fmt::format("no [[bodies]] entry is named '{}'", name));
    const auto index = static_cast<std::size_t>(it - bodies.begin());
    if (taken(index)) t.fail("body", fmt::format("body '{}' is named by two vehicle entries", name));
    if (it->motion.rpm != 0 || it->motion.velocity.norm() > 0) {
      t.fail("body", fmt::format("body '{}' has a prescribed [bodies.motion]; the vehicle moves it, so remove that "
                                 "table", name));
    }
    return index;
  };
  for (const ConfigTable& pt : vt.has("parts") ? vt.table_array("parts") : std::vector<ConfigTable>{}) {
    AttachedSpec a;
    a.body = pt.require_string("body");
    a.mesh_body = find_body(pt, a.body);
    MeshBodySpec& mb = bodies[a.mesh_body];
    a.mass = part_mass(pt, mb, setup.model.materials[static_cast<std::size_t>(mb.material)].density);
    pt.finish();
    mb.coupled = true;
    v.attached.push_back(std::move(a));
  }
  for (const ConfigTable& mt : vt.has("motors") ? vt.table_array("motors") : std::vector<ConfigTable>{}) {
    MotorSpec m;
    m.body = mt.require_string("body");
    m.mesh_body = find_body(mt, m.body);
    MeshBodySpec& mb = bodies[m.mesh_body];
    m.rpm = mt.require_double("rpm");
    if (std::abs(m.rpm) > 1e5) mt.fail("rpm", "must be within +-1e5");
    m.ramp_time = mt.get_in_range("ramp_time", 0.0, 0.0, 1e4, false, false);
    m.start_time = mt.get_in_range("start_time", 0.0, 0.0, 1e4, false, false);
    m.joint = mt.get_string("joint", m.body + "_motor");
    // The joint axis is the body's spin axis through its axis point, both in the body frame.
    const Quat q0 = mb.initial_pose.orientation;
    m.axis_body = (q0.conjugate() * mb.motion.axis_world).normalized();
    m.axis_point_body = q0.conjugate() * (mb.motion.axis_point - mb.initial_pose.position);
    m.mass = part_mass(mt, mb, setup.model.materials[static_cast<std::size_t>(mb.material)].density);
    mt.finish();
    mb.coupled = true;
    v.motors.push_back(std::move(m));
  }
  if (v.mjcf_file.empty() && v.total_mass > 0) {
    if (vt.table("chassis")->has("mass")) {
      vt.fail("mass", "give either the craft mass [vehicle] mass or [vehicle.chassis] mass, not both");
    }
    const double parts = v.craft_mass() - v.chassis.mass;
    v.chassis.mass = v.total_mass - parts;
    if (!(v.chassis.mass > 0)) {
      vt.fail("mass", fmt::format("the craft mass {:.4g} kg does not exceed its parts ({:.4g} kg: motors' bodies and "
                                  "weight box)", v.total_mass, parts));
    }
  }
  vt.finish();
  return v;
}

}  // namespace helica
