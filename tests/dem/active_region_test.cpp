// The active region's rest rule: a grain beyond the region's distance freezes only once it is
// slower than DemSettings::active_rest_speed (judged at full rebuilds), so grains thrown or
// falling away from a body are not stopped in the air; restarts keep the rule's verdicts.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "dem/checkpoint.hpp"
#include "dem_test_util.hpp"

namespace helica {
namespace {

constexpr double kR = 1e-3;  // m

// A small spinning plate at the origin and, far beyond its reach, a row of grains resting on
// the floor and one falling grain at height z0, moving down at v0.
struct FarGrains {
  DemWorld world;
  std::uint32_t faller;  // persistent id of the falling grain
};

constexpr double kZ0 = 0.02, kV0 = -0.05;  // m, m/s

FarGrains far_grains(double rest_speed, int threads = 1) {
  DemModel m = test::simple_model(1e7, 0.3, 2500, 0.5, 0.5, 0.05, 1e-5);
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;
  m.settings.active_distance = 0.003;
  m.settings.active_rest_speed = rest_speed;
  m.shapes.push_back(sphere_shape(2 * kR));
  TriangleMesh plate;
  const double h = 0.004;
  plate.vertices = {Vec3(-h, -h, 0.0), Vec3(h, -h, 0.0), Vec3(h, h, 0.0), Vec3(-h, h, 0.0)};
  plate.triangles = {{0, 1, 2}, {0, 2, 3}};
  PrescribedMotion motion;
  motion.axis_world = Vec3::UnitZ();
  motion.rpm = 60;
  m.mesh_bodies.push_back(make_mesh_body("plate", plate, 1, Pose{Vec3(0, 0, 0.002), Quat::Identity()}, motion));
  m.walls.push_back(test::floor_plane(0.0));
  DemWorld w(std::move(m));
  // Grains on and just above the plate (active), a row resting on the floor 4-6 cm away.
  for (int i = 0; i < 3; ++i) w.add_body(0, 1.0, 0, Vec3((i - 1) * 2.1 * kR, 0, 0.002 + 1.01 * kR), Quat::Identity());
  for (int i = 0; i < 10; ++i) w.add_body(0, 1.0, 0, Vec3(0.04 + i * 2.1 * kR, 0.0, 0.999 * kR), Quat::Identity());
  const std::uint32_t faller =
      w.add_body(0, 1.0, 0, Vec3(0.05, 0.02, kZ0), Quat::Identity(), Vec3(0.0, 0.0, kV0));
  return {std::move(w), faller};
}

std::size_t slot_of(const DemState& s, std::uint32_t id) {
  for (std::size_t b = 0; b < s.body_count(); ++b) {
    if (s.body_id[b] == id) return b;
  }
  ADD_FAILURE() << "no body with id " << id;
  return 0;
}

// Without the rule the falling grain is frozen at the first rebuild, in mid-air; with it the
// grain falls freely (velocity Verlet is exact under constant gravity) while the resting row
// freezes as before.
TEST(ActiveRegion, GrainsStillMovingBeyondItFallOnAndRestingOnesFreeze) {
  const int steps = 1500;  // 15 ms: the grain falls 0.75 + 1.1 mm, far from the floor
  const double t = steps * 1e-5;
  const double z_free = kZ0 + kV0 * t - 0.5 * 9.81 * t * t;
  for (int threads : {1, 2}) {
    FarGrains off = far_grains(0.0, threads), on = far_grains(0.01, threads);
    off.world.run(steps);
    on.world.run(steps);
    const DemState& a = off.world.state();
    const DemState& b = on.world.state();
    const double z_off = a.body_x[slot_of(a, off.faller)].z(), z_on = b.body_x[slot_of(b, on.faller)].z();
    EXPECT_NEAR(z_off, kZ0, 1e-4) << "frozen in the air within the first skin's travel";
    EXPECT_GT(kZ0 - z_off, -1e-12);
    EXPECT_NEAR(z_on, z_free, 1e-9) << "threads " << threads;
    EXPECT_GE(off.world.stats().frozen_grains, 11);  // the row and the faller
    EXPECT_EQ(on.world.stats().frozen_grains, 10);   // the row only
    EXPECT_GT(b.neighbours.builds, 2) << "the check must span rebuilds";
  }
}

// Verdicts made at a full rebuild are kept in the state: a restart from a checkpoint written
// between rebuilds (grains since slowed or sped up) continues bit for bit, through the
// checkpoint file's bytes.
TEST(ActiveRegion, RestartFromACheckpointKeepsTheVerdicts) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "helica_active_rest_restart.ckpt").string();
  for (int threads : {1, 2}) {
    FarGrains straight = far_grains(0.01, threads);
    straight.world.run(1234);
    ASSERT_FALSE(straight.world.state().neighbours.moving_at_build.empty());
    save_checkpoint(path, {straight.world.state(), straight.world.model().shapes, {"grain", "wall"}, "{}", "", ""});
    FarGrains restarted = far_grains(0.01, threads);
    restarted.world.set_state(load_checkpoint(path).state);
    EXPECT_EQ(restarted.world.stats().frozen_grains, straight.world.stats().frozen_grains);
    // Past the landing (about 60 ms) and the grain's coming to rest on the floor.
    straight.world.run(9000);
    restarted.world.run(9000);
    EXPECT_TRUE(serialize_state(straight.world.state()) == serialize_state(restarted.world.state()))
        << "threads " << threads;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace helica
