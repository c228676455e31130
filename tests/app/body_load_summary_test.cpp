// Steady-state summary of mesh-body loads (S1 thrust stand): thrust along the spin axis,
// slices over the thrust's samples, rows before the motion start left out, unsteady runs
// flagged; [analysis], [sweep] and top_below_surface read and checked from the config.
#include "app/body_load_summary.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "core/error.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

// A body named "s" spinning about `axis` from t0, with two slices; no mesh is needed here.
MeshBodySpec stand_body(const Vec3& axis, double t0) {
  MeshBodySpec b;
  b.name = std::string("s");  // not = "s": GCC 12 warns falsely (-Wrestrict, PR 105329) on that form
  b.motion.axis_world = axis;
  b.motion.rpm = 60;
  b.motion_start = t0;
  b.slices.count = 2;
  b.slices.axial_min = -0.05;
  b.slices.axial_max = 0.05;
  return b;
}

const std::vector<std::string> kColumns = {"time_s",           "s_fx_N",           "s_fy_N",
                                           "s_fz_N",           "s_axis_torque_Nm", "s_power_W",
                                           "s_slice0_axial_N", "s_slice1_axial_N"};

// Rows of a thrust stand: thrust T(t) along `axis`, a constant 0.5 N along a direction
// perpendicular to it, torque -0.1 T, power = -omega torque; slices 30 % and 70 % of T.
std::vector<std::vector<double>> stand_rows(const Vec3& axis, const Vec3& perp, double t0,
                                            double t1, double dt, double (*thrust)(double)) {
  std::vector<std::vector<double>> rows;
  const double omega = 2 * kPi;
  for (int k = 0;; ++k) {
    const double t = t0 + k * dt;
    if (t > t1 + 1e-12) break;
    const double T = thrust(t - t0);
    const Vec3 f = T * axis + 0.5 * perp;
    rows.push_back({t, f.x(), f.y(), f.z(), -0.1 * T, omega * 0.1 * T, 0.3 * T, 0.7 * T});
  }
  return rows;
}

double first_order(double t) { return 2.0 * (1.0 - std::exp(-t / 0.5)); }
double ramp(double t) { return 1.0 + t; }

TEST(BodySummary, ThrustAlongTheSpinAxisAndSlicesOverTheSameSamples) {
  const Vec3 axis = Vec3(0, 0.6, 0.8), perp = Vec3(0, -0.8, 0.6);
  const double t0 = 0.7;  // the bed settled until 0.7 s, then the motion started
  auto rows = stand_rows(axis, perp, t0, t0 + 7.0, 1e-3, first_order);
  // Rows before the motion start (the body at rest in the bed) must not count.
  rows.insert(rows.begin(), {0.5, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3});
  const SteadyOptions opt{1.0, 0.01, 2.0};
  const auto sum = summarise_body_loads(SeriesRecord{kColumns, rows}, {stand_body(axis, t0)}, opt);
  ASSERT_EQ(sum.size(), 1u);
  const BodyLoadSummary& s = sum[0];
  // Mean of 2 (1 - exp(-t / 0.5)) over t in (5, 7] s: 2 - (2 / 2) 0.5 (e^-10 - e^-14).
  const double expected = 2.0 - 0.5 * (std::exp(-10.0) - std::exp(-14.0));
  EXPECT_TRUE(s.thrust.steady) << s.thrust.note;
  EXPECT_NEAR(s.thrust.mean, expected, 1e-4);
  EXPECT_NEAR(s.thrust.t_end, t0 + 7.0, 1e-9);
  EXPECT_NEAR(s.thrust.average_from, t0 + 5.0, 2e-3);
  // Vertical force = world z of thrust along the axis plus the perpendicular part.
  EXPECT_NEAR(s.vertical_force.mean, 0.8 * s.thrust.mean + 0.5 * 0.6, 1e-9);
  EXPECT_NEAR(s.axis_torque.mean, -0.1 * s.thrust.mean, 1e-9);
  EXPECT_NEAR(s.power.mean, 2 * kPi * 0.1 * s.thrust.mean, 1e-9);
  ASSERT_EQ(s.slice_mean_axial.size(), 2u);
  EXPECT_NEAR(s.slice_mean_axial[0] + s.slice_mean_axial[1], s.thrust.mean, 1e-12);
  EXPECT_NEAR(s.slice_mean_axial[0] / s.thrust.mean, 0.3, 1e-12);
  EXPECT_TRUE(s.steady());
  const nlohmann::json j = body_load_summary_json(s);
  EXPECT_EQ(j["thrust"]["mean_N"].get<double>(), s.thrust.mean);
  EXPECT_EQ(j["axis_torque"]["mean_N_m"].get<double>(), s.axis_torque.mean);
  EXPECT_EQ(j["slices"]["mean_axial_N"].size(), 2u);
  EXPECT_TRUE(s.unsteady_quantities().empty());
  const std::string text = format_body_load_summary(s, "  ");
  EXPECT_NE(text.find("axial thrust"), std::string::npos) << text;
  EXPECT_EQ(text.find("NOT steady"), std::string::npos) << text;
}

TEST(BodySummary, RunThatNeverSettlesIsFlaggedAndStillAveraged) {
  const Vec3 axis = Vec3::UnitX();
  const auto rows = stand_rows(axis, Vec3::UnitY(), 0.0, 3.0, 1e-3, ramp);
  const auto sum = summarise_body_loads(SeriesRecord{kColumns, rows}, {stand_body(axis, 0.0)}, {1.0, 0.01, 2.0});
  const BodyLoadSummary& s = sum[0];
  EXPECT_FALSE(s.thrust.steady);
  EXPECT_FALSE(s.steady());
  EXPECT_NEAR(s.thrust.mean, 1.0 + 2.0, 2e-3);  // mean of 1 + t over the last 2 s of 3 s
  const nlohmann::json j = body_load_summary_json(s);
  EXPECT_FALSE(j["steady"].get<bool>());
  // The vertical force is zero throughout here (thrust along x, side force along y): steady.
  EXPECT_EQ(s.unsteady_quantities(), (std::vector<std::string>{"thrust", "axis_torque", "power"}));
  EXPECT_NE(format_body_load_summary(s, "").find("NOT steady"), std::string::npos);
}

TEST(BodySummary, SeriesOfOtherBodiesIsRefusedNamingTheColumn) {
  const auto rows = stand_rows(Vec3::UnitX(), Vec3::UnitY(), 0.0, 1.0, 1e-2, ramp);
  MeshBodySpec other = stand_body(Vec3::UnitX(), 0.0);
  other.name = "wheel";
  try {
    summarise_body_loads(SeriesRecord{kColumns, rows}, {other}, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_fx_N"), std::string::npos) << e.what();
  }
}

std::string stand_config(const std::string& extra_body, const std::string& extra_tables) {
  return R"(
[medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.004
[container]
type = "box"
max = [0.2, 0.1, 0.2]
material = "abs"
[bed]
fill_height = 0.08
[simulation]
threads = 1
[[bodies]]
name = "screw"
)" + extra_body +
         R"(
[bodies.screw]
pitch = 0.04
outer_radius = 0.025
length = 0.1
[bodies.pose]
position = [0.1, 0.05, 0.05]
axis = [1, 0, 0]
[bodies.motion]
rpm = 60
)" + extra_tables;
}

std::string error_of(const std::string& text) {
  try {
    read_dem_setup(ConfigDocument::from_string(text, "stand.toml"));
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(BodySummary, AnalysisAndSweepTablesAreReadAndChecked) {
  const DemSetup defaults =
      read_dem_setup(ConfigDocument::from_string(stand_config("", ""), "stand.toml"));
  EXPECT_EQ(defaults.steady.window_s, 1.0);  // SPEC section 8 and S1
  EXPECT_EQ(defaults.steady.tolerance, 0.01);
  EXPECT_EQ(defaults.steady.average_last_s, 2.0);
  EXPECT_TRUE(defaults.sweep.rpm.empty());
  const DemSetup s = read_dem_setup(ConfigDocument::from_string(
      stand_config("",
                   "[analysis]\nsteady_window = 0.25\nsteady_tolerance = 0.02\naverage_last = 0.5\n"
                   "[sweep]\nrpm = [30, 45.5]\nbody = \"screw\"\n"),
      "stand.toml"));
  EXPECT_EQ(s.steady.window_s, 0.25);
  EXPECT_EQ(s.steady.tolerance, 0.02);
  EXPECT_EQ(s.steady.average_last_s, 0.5);
  EXPECT_EQ(s.sweep.rpm, (std::vector<double>{30, 45.5}));
  EXPECT_EQ(s.sweep.body, "screw");
  const std::string typo = error_of(stand_config("", "[analysis]\nsteady_windw = 0.2\n"));
  EXPECT_NE(typo.find("steady_windw"), std::string::npos) << typo;
  EXPECT_NE(typo.find("steady_window"), std::string::npos) << typo;  // the suggestion
  EXPECT_EQ(s.steady.noise_sigmas, 0.0);
  const DemSetup scaled = read_dem_setup(ConfigDocument::from_string(
      stand_config("", "[analysis]\nsteady_noise_sigmas = 2.5\nsteady_max_tolerance = 0.08\n"), "stand.toml"));
  EXPECT_EQ(scaled.steady.noise_sigmas, 2.5);
  EXPECT_EQ(scaled.steady.max_tolerance, 0.08);
  const std::string cap = error_of(stand_config("", "[analysis]\nsteady_max_tolerance = 0.08\n"));
  EXPECT_NE(cap.find("steady_noise_sigmas > 0"), std::string::npos) << cap;
  const std::string negative = error_of(stand_config("", "[analysis]\naverage_last = -1\n"));
  EXPECT_NE(negative.find("average_last"), std::string::npos) << negative;
  const std::string body = error_of(stand_config("", "[sweep]\nrpm = [30]\nbody = \"wheel\"\n"));
  EXPECT_NE(body.find("wheel"), std::string::npos) << body;
  const std::string scalar = error_of(stand_config("", "[sweep]\nrpm = 30\n"));
  EXPECT_NE(scalar.find("rpm"), std::string::npos) << scalar;
}

TEST(BodySummary, TopBelowSurfacePlacesTheBodyFromTheMeasuredSurface) {
  DemSetup s = read_dem_setup(
      ConfigDocument::from_string(stand_config("top_below_surface = 0.04", ""), "stand.toml"));
  ASSERT_EQ(s.body_top_below_surface.size(), 1u);
  EXPECT_EQ(s.body_top_below_surface[0], 0.04);
  const double surface = 0.0812;
  const std::vector<double> dz = place_bodies_below_surface(s, surface);
  const MeshBodySpec& b = s.model.mesh_bodies[0];
  double top = -1e300;
  for (const Vec3& v : b.mesh->vertices) top = std::max(top, b.initial_pose.to_world(v).z());
  EXPECT_NEAR(top, surface - 0.04, 1e-12);
  // The spin axis moves with the body (the screw's axis is its pose position here).
  EXPECT_NEAR(b.motion.axis_point.z(), b.initial_pose.position.z(), 1e-12);
  EXPECT_NEAR(b.initial_pose.position.z(), 0.05 + dz[0], 1e-12);
  // Without the key the pose is absolute.
  DemSetup absolute =
      read_dem_setup(ConfigDocument::from_string(stand_config("", ""), "stand.toml"));
  EXPECT_TRUE(std::isnan(absolute.body_top_below_surface[0]));
  EXPECT_EQ(place_bodies_below_surface(absolute, surface)[0], 0.0);
  EXPECT_NE(error_of(stand_config("top_below_surface = 20", "")).find("top_below_surface"),
            std::string::npos);
}

}  // namespace
}  // namespace helica
