// RFT beside a screw craft: its loads against the RFT module's own roll sweep of a screw at the
// same pose, the free-running speed, and when it does (not) apply.
#include <gtest/gtest.h>

#include <cmath>

#include "geometry/screw.hpp"
#include "io/config.hpp"
#include "app/rft_beside_vehicle.hpp"
#include "app/vehicle_result.hpp"
#include "rft/analysis.hpp"
#include "rft/coefficients.hpp"
#include "rft/surface.hpp"
#include "tiny_craft_config.hpp"

namespace helica {
namespace {

ScrewParams s2_screw() {
  ScrewParams s;
  s.pitch = 0.06;
  s.outer_radius = 0.025;
  s.inner_radius = 0.005;
  s.length = 0.10;
  s.blades = 2;
  s.segments_per_turn = 48;
  s.radial_segments = 3;
  return s;
}

RftSettings glass_beads() {
  RftSettings r;
  r.coefficients = li2013_generic();
  r.zeta = *rft_zeta_preset("glass_beads");
  return r;
}

// The screw's body +z axis along world +x, the body origin (on the axis) at `origin`.
RftCraftScrew craft_screw(const std::shared_ptr<const TriangleMesh>& mesh, const Vec3& origin) {
  RftCraftScrew s;
  s.body = "screw";
  s.mesh = mesh;
  s.axis_body = Vec3::UnitZ();
  s.start_pose.position = origin;
  s.start_pose.orientation = Quat::FromTwoVectors(Vec3::UnitZ(), Vec3::UnitX());
  for (const Vec3& v : mesh->vertices) s.envelope_radius = std::max(s.envelope_radius, v.head<2>().norm());
  return s;
}

// One screw of the reduced S2 craft at 15 mm sinkage, 60 rpm, 3 cm/s: the craft's loads equal
// the turn average of the RFT module's screw sweep at the same pose and motion (the same plate
// sum, so to round-off), level and pitched 5 degrees nose up.
TEST(RftBeside, OneScrewMatchesTheRftModulesRollSweep) {
  const ScrewParams params = s2_screw();
  const auto mesh = std::make_shared<const TriangleMesh>(make_screw_mesh(params));
  const double surface = 0.07, sinkage = 0.015, omega = 2 * kPi, speed = 0.03;
  const RftCraftScrew screw = craft_screw(mesh, Vec3(0.2, 0.1, 0.5));
  const RftCraft craft({screw}, Vec3::UnitX(), surface, glass_beads(), 24);
  for (double pitch_deg : {0.0, 5.0}) {
    const double pitch = pitch_deg * kPi / 180;
    RftCraftState state;
    state.sinkage = {sinkage};
    state.omega = {omega};
    state.pitch_rad = pitch;
    state.velocity = speed;
    const RftCraftLoads loads = craft.loads(state);

    // The same pose built by hand: nose up by the pitch, axis lowered to the sinkage.
    const Vec3 axis(std::cos(pitch), 0, std::sin(pitch));
    Pose pose;
    pose.orientation = Quat::FromTwoVectors(Vec3::UnitZ(), axis);
    const double axis_z = surface - sinkage + screw.envelope_radius * std::sqrt(1 - axis.z() * axis.z());
    pose.position = Vec3(0.2, 0.1, axis_z);
    const RftBody full(*mesh);
    TriangleMesh blades;
    for (int b = 0; b < params.blades; ++b) blades.append(make_screw_blade_surface(params, b));
    const RftBody blade_body(blades, true);
    ScrewSweepInput in;
    in.full_body = &full;
    in.blade_body = &blade_body;
    in.pose = pose;
    in.motion.axis = axis;
    in.motion.omega = omega;
    in.motion.velocity = Vec3(speed, 0, 0);
    in.surface = FreeSurface::plane(surface);
    in.settings = glass_beads();
    in.half_length = 0.5 * params.length;
    in.roll_steps = 24;
    const ScrewCurve curve = screw_roll_sweep(in);
    const AxisLoad& ref = curve.full_mean;
    ASSERT_GT(std::abs(ref.force.x()), 1e-3) << "the screw must be loaded for the check to mean anything";
    EXPECT_NEAR(loads.forward_force, ref.force.x(), 1e-9 * ref.force.norm()) << pitch_deg;
    EXPECT_NEAR(loads.vertical_force, ref.force.z(), 1e-9 * ref.force.norm()) << pitch_deg;
    EXPECT_NEAR(loads.lateral_force, ref.force.y(), 1e-9 * ref.force.norm()) << pitch_deg;
    EXPECT_NEAR(loads.power, ref.spin_power, 1e-9 * std::abs(ref.spin_power)) << pitch_deg;
    EXPECT_GT(loads.power, 0.0);
  }
}

// The free-running speed zeroes the forward force; below it the screws push the craft on,
// above it they hold it back; deeper screws are carried more.
TEST(RftBeside, FreeVelocityBalancesTheForwardForce) {
  const auto mesh = std::make_shared<const TriangleMesh>(make_screw_mesh(s2_screw()));
  const RftCraft craft({craft_screw(mesh, Vec3(0.1, 0.12, 0.1)), craft_screw(mesh, Vec3(0.1, 0.04, 0.1))},
                       Vec3::UnitX(), 0.07, glass_beads(), 12);
  RftCraftState state;
  state.sinkage = {0.02, 0.02};
  state.omega = {2 * kPi, 2 * kPi};  // both one way: the pair's lateral forces add, not cancel
  const double no_slip = 0.06;
  const auto v = craft.free_velocity(state, no_slip);
  ASSERT_TRUE(v.has_value());
  EXPECT_GT(*v, -no_slip);
  EXPECT_LT(*v, 2 * no_slip);
  state.velocity = 0;
  const double f0 = craft.loads(state).forward_force;
  state.velocity = *v;
  EXPECT_LT(std::abs(craft.loads(state).forward_force), 1e-3 * std::abs(f0));
  state.velocity = *v - 0.01;
  EXPECT_GT(craft.loads(state).forward_force, 0.0);
  state.velocity = *v + 0.01;
  EXPECT_LT(craft.loads(state).forward_force, 0.0);
  double last = -1;
  for (double s : {0.01, 0.02, 0.03}) {
    state.sinkage = {s, s};
    const double fz = craft.loads(state).vertical_force;
    EXPECT_GT(fz, last) << s;
    last = fz;
  }
}

// From a config: a twin-screw craft in glass beads gets RFT at a run's operating point (the
// numbers of a summary "vehicle" object); the zeta follows gravity; a wheeled craft, and a
// summary without per-motor results, are skipped with the reason.
TEST(RftBeside, AppliesToScrewCraftsInGlassBeads) {
  const char* twin = R"(
[[bodies]]
name = "left"
[bodies.screw]
pitch = 0.02
outer_radius = 0.008
length = 0.03
segments_per_turn = 24
[bodies.pose]
position = [0.02, 0.03, 0.05]
axis = [1, 0, 0]
[[bodies]]
name = "right"
[bodies.screw]
pitch = 0.02
outer_radius = 0.008
length = 0.03
handedness = "left"
segments_per_turn = 24
[bodies.pose]
position = [0.02, 0.01, 0.05]
axis = [1, 0, 0]
[vehicle]
mass = 0.3
container_guard = false
[vehicle.chassis]
size = [0.05, 0.04, 0.01]
position = [0.025, 0.02, 0.06]
[[vehicle.motors]]
body = "left"
rpm = 120
[[vehicle.motors]]
body = "right"
rpm = -120
)";
  for (const char* gravity : {"earth", "moon"}) {
    test::TinyBed bed;
    bed.gravity = gravity;
    ConfigDocument doc = ConfigDocument::from_string(test::tiny_bed_toml(bed) + twin, "./twin.toml");
    DemSetup setup = read_dem_setup(doc);
    const CraftSpec vehicle = read_craft(*doc.root().table("vehicle"), setup);
    const RftBesideInputs in = rft_beside_inputs(setup, vehicle);
    ASSERT_TRUE(in.skip_reason.empty()) << in.skip_reason;
    ASSERT_EQ(in.screws.size(), 2u);
    EXPECT_NEAR(in.zeta, *rft_zeta_preset("glass_beads") * setup.model.settings.gravity.norm() / 9.81, 1e-6);
    const double w = 120 * 2 * kPi / 60;
    VehicleResult run;
    run.velocity = 0.02;
    run.no_slip_velocity = 0.04;
    run.pitch_deg = 1.0;
    run.bed_surface_z = 0.02;
    run.craft_mass = 0.3;
    run.total_power = 0.05;
    for (const double speed : {w, -w}) {
      VehicleMotorResult m;
      m.sinkage = 0.006;
      m.speed = speed;
      m.set_speed = speed;
      run.motors.push_back(m);
    }
    const nlohmann::json r = vehicle_rft_json(rft_beside_vehicle_run(in, run));
    ASSERT_EQ(r["status"], "ok") << r.dump();
    EXPECT_GT(r["vertical_force_N"].get<double>(), 0.0);
    EXPECT_GT(r["power_W"].get<double>(), 0.0);
    EXPECT_NEAR(r["weight_N"].get<double>(), 0.3 * setup.model.settings.gravity.norm(), 1e-12);
    // Mirrored screws turning opposite ways: their lateral forces cancel.
    EXPECT_LT(std::abs(r["lateral_force_N"].get<double>()), 1e-6 * std::abs(r["vertical_force_N"].get<double>()));
    EXPECT_TRUE(r.contains("free_velocity_m_s")) << r.dump();
    run.motors.clear();
    EXPECT_EQ(rft_beside_vehicle_run(in, run).status, "skipped");
  }
  RftBesideInputs none;
  none.skip_reason = "no motor turns a screw";
  const nlohmann::json r = vehicle_rft_json(rft_beside_vehicle_run(none, VehicleResult{}));
  EXPECT_EQ(r["status"], "skipped");
  EXPECT_EQ(r["reason"], "no motor turns a screw");
}

}  // namespace
}  // namespace helica
