// RFT beside a prescribed DEM body (app/rft_beside_body.hpp) on the CI-sized S1 stand config:
// the gravity scaling of zeta, the speed independence, and each case RFT is skipped with a reason.
#include <gtest/gtest.h>

#include <cmath>

#include "app/rft_beside_body.hpp"
#include "io/config.hpp"
#include "rft/coefficients.hpp"

namespace helica {
namespace {

DemSetup stand_setup() {
  return read_dem_setup(ConfigDocument::from_file(std::string(HELICA_SOURCE_DIR) + "/examples/s1/p4_ci.toml"));
}

// The screw's top at the surface (as the config places it): with the body at its config pose,
// a surface just above its axis buries about half of it.
double surface_over_axis(const MeshBodySpec& b) { return b.motion.axis_point.z() + 0.005; }

TEST(RftBesideBody, LoadsScaleWithGravityAndNotWithSpeed) {
  DemSetup setup = stand_setup();
  const MeshBodySpec body = setup.model.mesh_bodies.at(0);
  const double surface = surface_over_axis(body);
  const nlohmann::json earth = rft_beside_body_json(rft_beside_body(setup, body, surface));
  ASSERT_EQ(earth["status"], "ok") << earth.dump();
  const double thrust = earth["thrust_N"].get<double>();
  ASSERT_GT(std::abs(thrust), 1e-3) << "the screw must be loaded for the checks to mean anything";
  EXPECT_NEAR(earth["zeta_N_m3"].get<double>(), *rft_zeta_preset("glass_beads") * setup.model.settings.gravity.norm() / 9.81,
              1e-9);
  // Power is the spin drive's: minus the axis torque times the spin rate.
  EXPECT_NEAR(earth["power_W"].get<double>(), -earth["axis_torque_N_m"].get<double>() * body.motion.omega(), 1e-12);
  EXPECT_GT(earth["power_W"].get<double>(), 0.0);
  // Lunar gravity: RFT is linear in zeta, so every load shrinks by the gravity ratio.
  setup.model.settings.gravity = Vec3(0, 0, -1.62);
  const nlohmann::json moon = rft_beside_body_json(rft_beside_body(setup, body, surface));
  ASSERT_EQ(moon["status"], "ok");
  const double ratio = 1.62 / 9.81;
  EXPECT_NEAR(moon["thrust_N"].get<double>(), ratio * thrust, 1e-9 * std::abs(thrust));
  EXPECT_NEAR(moon["vertical_force_N"].get<double>(), ratio * earth["vertical_force_N"].get<double>(),
              1e-9 * std::abs(earth["vertical_force_N"].get<double>()));
  // Twice the speed: the same forces, twice the power.
  MeshBodySpec faster = body;
  faster.motion.rpm *= 2;
  const nlohmann::json fast = rft_beside_body_json(rft_beside_body(stand_setup(), faster, surface));
  EXPECT_NEAR(fast["thrust_N"].get<double>(), thrust, 1e-9 * std::abs(thrust));
  EXPECT_NEAR(fast["power_W"].get<double>(), 2 * earth["power_W"].get<double>(), 1e-9 * earth["power_W"].get<double>());
  // Reversed spin: the thrust turns round, to within the roll sampling (the screw's two-fold
  // symmetry maps one spin's roll angles onto the other's only approximately: 0.9 % here).
  MeshBodySpec reversed = body;
  reversed.motion.rpm = -body.motion.rpm;
  EXPECT_NEAR(rft_beside_body_json(rft_beside_body(stand_setup(), reversed, surface))["thrust_N"].get<double>(), -thrust,
              0.03 * std::abs(thrust));
  // Out of the bed (surface below the whole screw): no load.
  const nlohmann::json above = rft_beside_body_json(rft_beside_body(stand_setup(), body, body.motion.axis_point.z() - 0.1));
  EXPECT_EQ(above["thrust_N"].get<double>(), 0.0);
}

TEST(RftBesideBody, SkippedWithAReason) {
  const DemSetup setup = stand_setup();
  const MeshBodySpec body = setup.model.mesh_bodies.at(0);
  const double surface = surface_over_axis(body);
  auto reason = [](const nlohmann::json& j) {
    EXPECT_EQ(j["status"], "skipped");
    return j.value("reason", std::string());
  };
  DemSetup no_gravity = setup;
  no_gravity.model.settings.gravity = Vec3::Zero();
  EXPECT_EQ(reason(rft_beside_body_json(rft_beside_body(no_gravity, body, surface))), "no gravity");
  MeshBodySpec still = body;
  still.motion.rpm = 0;
  EXPECT_EQ(reason(rft_beside_body_json(rft_beside_body(setup, still, surface))), "the body neither spins nor moves");
  MeshBodySpec coupled = body;
  coupled.coupled = true;
  EXPECT_NE(reason(rft_beside_body_json(rft_beside_body(setup, coupled, surface))).find("vehicle"), std::string::npos);
  EXPECT_NE(reason(rft_beside_body_json(rft_beside_body(setup, body, std::nan("")))).find("surface"), std::string::npos);
  DemSetup other = setup;
  other.model.materials.at(other.medium.components.at(0).material).name = "quartz_like_sand";
  EXPECT_NE(reason(rft_beside_body_json(rft_beside_body(other, body, surface))).find("no RFT zeta"), std::string::npos);
}

}  // namespace
}  // namespace helica
