// Mesh bodies in the DEM engine: resting and sliding on a triangulated plane against the analytic
// wall, torque and drive power on a spinning mesh, rolling-friction share, checkpoint restart.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "dem/checkpoint.hpp"
#include "dem/setup.hpp"
#include "dem_test_util.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

constexpr double kR = 1e-3;  // grain radius, m
constexpr double kE = 1e7;   // Young's modulus, Pa (soft: few steps per contact period)
constexpr double kNu = 0.3;
constexpr double kRho = 2500;  // kg/m^3
constexpr double kG = 9.81;
constexpr double kDt = 1e-5;  // s

// A square [-h, h]^2 at height z, n x n cells, each split along its diagonal, so that every
// interior vertex is shared by six triangles and every interior edge by two.
TriangleMesh grid_plane(double h, int n, double z = 0.0) {
  TriangleMesh m;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) m.vertices.emplace_back(-h + 2 * h * i / n, -h + 2 * h * j / n, z);
  }
  auto v = [&](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      m.triangles.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  }
  return m;
}

double grain_mass() { return kRho * 4.0 / 3.0 * kPi * kR * kR * kR; }

// Hertz equilibrium overlap of the grain on a flat of the same material: (4/3) E* sqrt(R)
// delta^(3/2) = m g, with E* = E / (2 (1 - nu^2)) for two equal materials.
double equilibrium_overlap() {
  const double e_star = kE / (2.0 * (1.0 - kNu * kNu));
  return std::pow(grain_mass() * kG / (4.0 / 3.0 * e_star * std::sqrt(kR)), 2.0 / 3.0);
}

DemModel base_model(double mu, double mu_r, double drag = 0.0) {
  DemModel m = test::simple_model(kE, kNu, kRho, 0.5, mu, mu_r, kDt);
  m.shapes.push_back(sphere_shape(2 * kR));
  m.settings.drag_rate = drag;
  return m;
}

// A mesh plane body (material 1, "wall") spinning at rpm about the world z axis through the origin.
MeshBodySpec plane_body(double rpm, int cells = 40, double half = 0.03) {
  PrescribedMotion motion;
  motion.axis_world = Vec3::UnitZ();
  motion.rpm = rpm;
  return make_mesh_body("plane", grid_plane(half, cells), 1, Pose{}, motion);
}

TEST(MeshWorld, RestingSphereMatchesAnalyticPlane) {
  // Settle with drag (it vanishes at rest) over a face, an edge midpoint and a shared vertex.
  // 40 cells over 6 cm: 1.5 mm cells, so the 1 mm grain's contact is well inside one region.
  const double cell = 0.06 / 40;
  const std::vector<Vec3> spots = {Vec3(0.3 * cell, 0.1 * cell, 0), Vec3(0.5 * cell, 0, 0),
                                   Vec3(0, 0, 0), Vec3(3 * cell, -2 * cell, 0)};
  DemModel wall_model = base_model(0.5, 0.0, 200.0);
  wall_model.walls.push_back(test::floor_plane());
  DemWorld wall(wall_model);
  wall.add_body(0, 1.0, 0, Vec3(0, 0, kR));
  wall.run(20000);
  const double z_wall = wall.state().body_x[0].z();
  const double delta = equilibrium_overlap();
  // The wall itself is at the Hertz equilibrium (sanity of the reference).
  EXPECT_NEAR(kR - z_wall, delta, 1e-6 * delta);
  for (const Vec3& spot : spots) {
    DemModel m = base_model(0.5, 0.0, 200.0);
    m.mesh_bodies.push_back(plane_body(0.0));
    DemWorld w(m);
    w.add_body(0, 1.0, 0, spot + Vec3(0, 0, kR));
    w.run(20000);
    const double z = w.state().body_x[0].z();
    EXPECT_NEAR(z, z_wall, 1e-6 * delta) << "spot " << spot.transpose();
    EXPECT_NEAR(w.state().body_x[0].x(), spot.x(), 1e-12);
    EXPECT_NEAR(w.state().body_x[0].y(), spot.y(), 1e-12);
    EXPECT_EQ(w.stats().mesh_contacts, 1);
    // The reaction on the mesh is the grain's weight, straight down.
    const MeshBodyLoads& loads = w.body_loads().at(0);
    const double weight = grain_mass() * kG;
    EXPECT_NEAR(loads.loads.force_world().z(), -weight, 1e-6 * weight);
    EXPECT_NEAR(loads.loads.force_world().head<2>().norm(), 0.0, 1e-9 * weight);
    EXPECT_EQ(loads.loads.contact_count(), 1u);
  }
}

TEST(MeshWorld, SlidingAcrossEdgesAndVerticesKeepsNormalForceContinuous) {
  // Frictionless grain at the equilibrium overlap gliding at 0.3 m/s: one path exactly along
  // a row of vertices and edges (y = 0), one at an angle crossing edges and diagonals. On a
  // flat mesh the distance to the surface never changes, so F_n = m g to round-off; a
  // double-counted or missing contact would show as a jump of 100 % (bound: 1e-9 m g).
  const double weight = grain_mass() * kG;
  const double delta = equilibrium_overlap();
  for (const Vec3& v : {Vec3(0.3, 0, 0), Vec3(0.25, 0.166, 0)}) {
    DemModel m = base_model(0.0, 0.0);
    m.mesh_bodies.push_back(plane_body(0.0));
    DemWorld w(m);
    w.add_body(0, 1.0, 0, Vec3(-0.02, 0, kR - delta), Quat::Identity(), v);
    double worst = 0;
    for (int s = 0; s < 12000; ++s) {  // 3 to 3.6 cm: 20 to 24 cells, many edge crossings
      w.step();
      worst = std::max(worst, std::abs(-w.body_loads()[0].loads.force_world().z() - weight));
      ASSERT_EQ(w.stats().mesh_contacts, 1) << "step " << s;
    }
    EXPECT_LT(worst, 1e-9 * weight) << "velocity " << v.transpose();
    EXPECT_NEAR(w.state().body_v[0].x(), v.x(), 1e-12);  // no spurious horizontal push
    EXPECT_GT(w.state().body_x[0].x(), 0.009);           // crossed at least 19 cells
  }
}

TEST(MeshWorld, SpinningPlaneTorqueAndDrivePower) {
  // A grain resting at radius r0 on a plane spinning at omega about z slides (mu m g reaches
  // the spring limit within the first step). Friction on the body opposes its surface motion
  // omega r0 y-hat at (r0, 0): F = -mu m g y-hat, torque about z = r0 x F = -mu m g r0, and the
  // motor power P = -omega T = mu m g omega r0 > 0. Evaluated after 5 steps the grain has
  // moved ~1e-9 m and reached ~2e-4 m/s against the surface's 2 m/s: relative error ~1e-4;
  // bound 1e-3.
  const double mu = 0.5, r0 = 0.02, rpm = 100.0 * 60.0 / (2.0 * kPi);  // omega = 100 rad/s
  const double omega = 100.0, weight = grain_mass() * kG;
  DemModel m = base_model(mu, 0.0);
  m.mesh_bodies.push_back(plane_body(rpm));
  DemWorld w(m);
  w.add_body(0, 1.0, 0, Vec3(r0, 0, kR - equilibrium_overlap()));
  w.run(5);
  const MeshBodyLoads& l = w.body_loads()[0];
  EXPECT_NEAR(l.omega, omega, 1e-12);
  EXPECT_NEAR(l.loads.force_world().y(), -mu * weight, 1e-3 * mu * weight);
  EXPECT_NEAR(l.axis_torque, -mu * weight * r0, 1e-3 * mu * weight * r0);
  EXPECT_NEAR(l.loads.torque_world(Vec3::Zero()).z(), l.axis_torque, 1e-15);
  EXPECT_NEAR(l.drive_power, mu * weight * omega * r0, 1e-3 * mu * weight * omega * r0);
  EXPECT_GT(l.drive_power, 0.0);
  EXPECT_NEAR(l.rolling_drive_power, 0.0, 1e-18);
  // The grain is dragged along +y by the surface.
  EXPECT_GT(w.state().body_v[0].y(), 0.0);
  // Body frame: the plane has turned by omega t about z.
  const double angle = omega * w.state().time;
  EXPECT_NEAR(l.loads.force_body().x(), -mu * weight * std::sin(angle), 1e-3 * mu * weight);
  EXPECT_NEAR(l.loads.force_body().y(), -mu * weight * std::cos(angle), 1e-3 * mu * weight);
  // Keep going: the grain speeds up, mesh caching and rebuilds must keep one contact.
  w.run(300);
  EXPECT_EQ(w.stats().mesh_contacts, 1);
}

TEST(MeshWorld, RollingFrictionShareReportedSeparately) {
  // Frictionless sliding, rolling friction mu_r = 0.1: the plane spins under a grain at rest,
  // w_rel = -omega z-hat, so the grain gets lever mu_r m g z-hat (lever = R - delta/2) and the
  // body the opposite; it is part of the axis torque and of the drive power, and reported alone.
  const double mu_r = 0.1, omega = 100.0, rpm = omega * 60.0 / (2.0 * kPi),
               weight = grain_mass() * kG;
  const double delta = equilibrium_overlap();
  DemModel m = base_model(0.0, mu_r);
  m.mesh_bodies.push_back(plane_body(rpm));
  DemWorld w(m);
  w.add_body(0, 1.0, 0, Vec3(0.01, 0, kR - delta));
  w.run(3);
  const MeshBodyLoads& l = w.body_loads()[0];
  const double expected = -(kR - 0.5 * delta) * mu_r * weight;  // on the body, about z
  EXPECT_NEAR(l.loads.rolling_torque_world().z(), expected, 1e-6 * std::abs(expected));
  EXPECT_NEAR(l.loads.rolling_torque_world().head<2>().norm(), 0.0, 1e-12 * std::abs(expected));
  EXPECT_NEAR(l.axis_torque, expected, 1e-6 * std::abs(expected));
  EXPECT_NEAR(l.rolling_drive_power, -omega * expected, 1e-6 * omega * std::abs(expected));
  EXPECT_NEAR(l.drive_power, l.rolling_drive_power, 1e-9 * omega * std::abs(expected));
  // The grain is spun up about +z by the reaction.
  EXPECT_GT(w.state().body_w[0].z(), 0.0);
}

DemWorld grains_on_spinning_plane(int threads) {
  DemModel m = base_model(0.5, 0.05);
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;  // a real team of two on these few grains
  m.mesh_bodies.push_back(plane_body(30.0, 20, 0.02));
  DemWorld w(m);
  for (int k = 0; k < 12; ++k) {
    const double a = 0.5 * k;
    w.add_body(0, 1.0, 0,
               Vec3((0.004 + 0.001 * k) * std::cos(a), (0.004 + 0.001 * k) * std::sin(a),
                    1.2 * kR + 1e-4 * k));
  }
  return w;
}

TEST(MeshWorld, CheckpointRoundTripContinuesBitIdentically) {
  DemWorld a = grains_on_spinning_plane(2);
  a.run(3000);
  ASSERT_GT(a.stats().mesh_contacts, 0);
  const fs::path path =
      fs::path(HELICA_BINARY_DIR) / "test_scratch" / "dem" / "mesh_roundtrip.ckpt";
  fs::create_directories(path.parent_path());
  save_checkpoint(path.string(), {a.state(), a.model().shapes, {"grain", "wall"}, "{}", "", ""});
  DemWorld b(a.model());
  b.set_state(load_checkpoint(path.string()).state);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  a.run(3000);
  b.run(3000);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  const auto& la = a.body_loads()[0].loads;
  const auto& lb = b.body_loads()[0].loads;
  EXPECT_EQ(la.force_world(), lb.force_world());
  EXPECT_EQ(la.torque_world(Vec3::Zero()), lb.torque_world(Vec3::Zero()));
  // Tangential history is live (friction on a spinning plane) and was carried over.
  bool live = false;
  for (const auto& s : b.state().neighbours.mesh_slots) live = live || !s.tangential.isZero(0.0);
  EXPECT_TRUE(live);
}

TEST(MeshWorld, TwelveGrainsOnOnePlateAgreeForOneAndTwoThreads) {
  // Exact here: the few grains touch only the plate, so no load crosses a thread seam.
  DemWorld a = grains_on_spinning_plane(1), b = grains_on_spinning_plane(2);
  a.run(3000);
  b.run(3000);
  // Spheres of both halves hold mesh entries, so the two-thread build joins the lists of
  // several blocks made by either thread.
  const auto& ms = b.state().neighbours.mesh_start;
  ASSERT_EQ(ms.size(), 13u);
  EXPECT_GT(ms[6], 0u);
  EXPECT_GT(ms[12], ms[6]);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  EXPECT_EQ(a.body_loads()[0].loads.force_world(), b.body_loads()[0].loads.force_world());
}

TEST(MeshWorld, RejectsInvalidBodies) {
  DemModel m = base_model(0.5, 0.0);
  m.mesh_bodies.push_back(plane_body(0.0));
  m.mesh_bodies[0].material = 7;
  EXPECT_THROW(DemWorld{m}, Error);
  m.mesh_bodies[0].material = 1;
  m.mesh_bodies[0].collider.reset();
  EXPECT_THROW(DemWorld{m}, Error);
}

std::string bodies_config(const std::string& body_extra) {
  return R"(
[medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.002
[container]
type = "box"
max = [0.1, 0.1, 0.1]
material = "abs"
[bed]
fill_height = 0.02
[simulation]
threads = 1
[[bodies]]
name = "wheel"
slices = 4
)" + body_extra +
         R"(
[bodies.wheel]
diameter = 0.075
width = 0.03
[bodies.pose]
position = [0.05, 0.05, 0.06]
[bodies.motion]
rpm = 30
)";
}

TEST(MeshWorld, BodiesReadFromConfig) {
  const DemSetup s = read_dem_setup(ConfigDocument::from_string(bodies_config(""), "bodies.toml"));
  ASSERT_EQ(s.model.mesh_bodies.size(), 1u);
  const MeshBodySpec& b = s.model.mesh_bodies[0];
  EXPECT_EQ(b.name, "wheel");
  EXPECT_EQ(s.model.materials[b.material].name, "abs");
  EXPECT_NEAR(b.motion.omega(), 30 * 2 * kPi / 60, 1e-12);
  EXPECT_NEAR((b.initial_pose.position - Vec3(0.05, 0.05, 0.06)).norm(), 0.0, 1e-15);
  EXPECT_EQ(b.slices.count, 4u);
  EXPECT_GT(b.slices.axial_max, b.slices.axial_min);
  EXPECT_GT(b.collider->triangle_count(), 100u);
  EXPECT_GE(b.bound_radius, 0.0375);  // at least the rim radius
  DemWorld w(s.model);                // accepted by the engine
  EXPECT_EQ(w.body_loads().size(), 1u);
  // Unknown keys and unknown materials are rejected with the key named.
  auto error_of = [](const std::string& extra) {
    try {
      read_dem_setup(ConfigDocument::from_string(bodies_config(extra), "bad.toml"));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string unknown = error_of("colour = 3"), cheese = error_of("material = \"cheese\"");
  EXPECT_NE(unknown.find("colour"), std::string::npos) << unknown;
  EXPECT_NE(cheese.find("cheese"), std::string::npos) << cheese;
}

}  // namespace
}  // namespace helica
