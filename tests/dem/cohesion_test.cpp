// The simplified JKR cohesion model against its closed forms: the pull k pi a^2 on the
// intersection circle of two spheres and of a sphere and a plane, through the scalar paths and
// the batched law alike; a grain resting on a floor settles at the overlap where Hertz balances
// weight plus pull; two grains brought together slowly stay together; bad inputs are refused.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "dem/contact.hpp"
#include "dem/contact_batch.hpp"
#include "dem/setup.hpp"
#include "dem/world.hpp"
#include "dem_test_util.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

using test::floor_plane;

constexpr double kE = 7e7, kNu = 0.24, kRho = 2500, kCohesion = 2e5;  // J/m^3

DemModel cohesive_model(double dt, Vec3 gravity) {
  MaterialLibrary lib;
  lib.add({"grain", kRho, kE, kNu});
  lib.add({"wall", kRho, kE, kNu});
  lib.set_interaction("grain", "grain", {0.5, 0.3, 0.0, kCohesion});
  lib.set_interaction("grain", "wall", {0.5, 0.3, 0.0, kCohesion});
  DemModel m;
  m.materials = {lib.material("grain"), lib.material("wall")};
  m.build_pair_table(lib);
  m.settings.gravity = gravity;
  m.settings.time_step = dt;
  m.settings.skin = 1e-4;
  m.settings.max_overlap_ratio = 0.5;
  m.settings.rolling = RollingModel::none;
  m.settings.cohesion = CohesionModel::sjkr;
  return m;
}

// Radius^2 of the circle where spheres of radii a and b with centres d apart intersect.
double lens_radius2(double a, double b, double d) {
  return (-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b) / (4 * d * d);
}

TEST(CohesionSjkr, PullIsKTimesTheIntersectionAreaOnBothPaths) {
  const double ri = 1e-3, rj = 0.6e-3, m = 1e-5;
  const PairParams pp = make_pair_params({"g", kRho, kE, kNu}, {"g", kRho, kE, kNu}, {0.5, 0.3, 0.0, kCohesion});
  for (double overlap : {1e-7, 1e-6, 2e-5, 1e-4}) {
    const double d = ri + rj - overlap;
    const double r_eff = ri * rj / (ri + rj);
    // At rest (no damping, no tangential load): F_n = Hertz - k pi a^2.
    const double hertz = 4.0 / 3.0 * pp.e_star * std::sqrt(r_eff) * std::pow(overlap, 1.5);
    const double pull = kCohesion * kPi * lens_radius2(ri, rj, d);
    ContactKinematics k{overlap, Vec3::UnitX(), Vec3::Zero(), Vec3::Zero(), r_eff, m / 2, ri, rj, 0, 0, 1e-6};
    k.radius_i = ri;
    k.radius_j = rj;
    ContactHistory h;
    const ContactResult with = contact_forces<RollingNoneModel, CohesionSjkrModel>(pp, k, h);
    const ContactResult without = contact_forces<RollingNoneModel, CohesionNoneModel>(pp, k, h);
    // Force on i along +x (towards j) = pull - Hertz.
    EXPECT_NEAR(with.force_on_i.x(), pull - hertz, 1e-11 * (pull + hertz)) << overlap;
    EXPECT_NEAR(without.force_on_i.x(), -hertz, 1e-12 * hertz) << overlap;
    // A plane (radius_j = 0): a^2 = delta (2 R_i - delta), the sphere-sphere area as R_j grows.
    ContactKinematics kw = k;
    kw.r_eff = ri;
    kw.radius_j = 0;
    const double plane_pull = kCohesion * kPi * overlap * (2 * ri - overlap);
    const double plane_hertz = 4.0 / 3.0 * pp.e_star * std::sqrt(ri) * std::pow(overlap, 1.5);
    const double plane_force = contact_forces<RollingNoneModel, CohesionSjkrModel>(pp, kw, h).force_on_i.x();
    EXPECT_NEAR(plane_force, plane_pull - plane_hertz, 1e-12 * (plane_pull + plane_hertz));
    EXPECT_NEAR(kPi * lens_radius2(ri, 1e3, ri + 1e3 - overlap), kPi * overlap * (2 * ri - overlap),
                1e-5 * kPi * overlap * (2 * ri - overlap));  // the sphere-sphere area tends to it as R_j / R_i
    // The batched law gives the same force for the same pair (and a pair apart, nothing).
    ContactBatch b;
    b.size = 2;
    for (std::size_t s = 0; s < 2; ++s) {
      const double gap_d = s == 0 ? d : ri + rj + 1e-5;
      b.dx[s] = gap_d, b.dy[s] = 0, b.dz[s] = 0, b.dist2[s] = gap_d * gap_d;
      b.ri[s] = ri, b.rj[s] = rj, b.mi[s] = m, b.mj[s] = m, b.inv_ii[s] = 0, b.inv_ij[s] = 0;
      b.vx[s] = b.vy[s] = b.vz[s] = 0;
      b.wix[s] = b.wiy[s] = b.wiz[s] = b.wjx[s] = b.wjy[s] = b.wjz[s] = 0;
      b.hx[s] = b.hy[s] = b.hz[s] = 0;
      b.e_star[s] = pp.e_star, b.g_star[s] = pp.g_star, b.damping[s] = pp.damping_factor;
      b.friction[s] = pp.friction, b.rolling[s] = 0, b.cohesion[s] = kCohesion;
    }
    hertz_mindlin_batch<false, RollingNoneModel, CohesionSjkrModel>(b, 1e-6);
    EXPECT_NEAR(b.fx[0], pull - hertz, 1e-11 * (pull + hertz)) << overlap;
    EXPECT_EQ(b.fx[1], 0.0);
  }
}

// A grain at rest on a floor: Hertz (4/3) E* sqrt(R) delta^3/2 = m g + k pi delta (2 R - delta).
TEST(CohesionSjkr, AGrainOnAFloorRestsWhereHertzBalancesWeightAndPull) {
  const double R = 1e-3, g = 9.81;
  const Material mat{"grain", kRho, kE, kNu};
  const double dt = rayleigh_time(R, mat) / 50;
  DemModel m = cohesive_model(dt, Vec3(0, 0, -g));
  m.walls.push_back(floor_plane());
  m.shapes.push_back(sphere_shape(2 * R));
  m.settings.drag_rate = 2000;  // settle quickly (drag vanishes at rest, so it does not move the balance)
  DemWorld w(std::move(m));
  w.add_body(0, 1.0, 0, Vec3(0, 0, R + 1e-6));
  w.run(40000);
  const double overlap = R - w.state().body_x[0].z();
  const double mass = kRho * 4.0 / 3.0 * kPi * R * R * R;
  const double e_star = kE / (2 * (1 - kNu * kNu));  // grain and wall of the same material
  const auto residual = [&](double d) {
    return 4.0 / 3.0 * e_star * std::sqrt(R) * std::pow(d, 1.5) - mass * g - kCohesion * kPi * d * (2 * R - d);
  };
  double lo = 1e-12, hi = 0.2 * R;  // bisection for the root (residual < 0 below, > 0 above)
  ASSERT_LT(residual(lo), 0);
  ASSERT_GT(residual(hi), 0);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (residual(mid) < 0 ? lo : hi) = mid;
  }
  // The same balance without cohesion sits far shallower: the pull, not the weight, sets it.
  const double no_pull = std::pow(mass * g / (4.0 / 3.0 * e_star * std::sqrt(R)), 2.0 / 3.0);
  EXPECT_GT(lo, 3 * no_pull);
  EXPECT_NEAR(overlap, lo, 1e-4 * lo);
  EXPECT_LT(w.state().body_v[0].norm(), 1e-7);
}

// Two grains meeting at 1 mm/s: with cohesion they stay joined, without it they part again
// (restitution 0.5). The pull wins only below the overlap where it balances Hertz,
// (3 k pi R / (4 E* sqrt(R*)))^2 = 0.31 um here, a well of ~6e-12 J: a rebound of 0.5 mm/s
// (6.5e-13 J) cannot leave it, one of 10 mm/s would.
TEST(CohesionSjkr, SlowGrainsStickTogetherOnlyWithCohesion) {
  const double R = 1e-3;
  const Material mat{"grain", kRho, kE, kNu};
  const double dt = rayleigh_time(R, mat) / 50;
  for (const bool cohesive : {true, false}) {
    DemModel m = cohesive_model(dt, Vec3::Zero());
    if (!cohesive) {
      m.settings.cohesion = CohesionModel::none;
      for (auto& p : m.pair_table) p.cohesion_energy_density = 0;
    }
    m.shapes.push_back(sphere_shape(2 * R));
    DemWorld w(std::move(m));
    const double v = 0.0005;  // m/s each, head-on
    w.add_body(0, 1.0, 0, Vec3(-R - 1e-7, 0, 0), Quat::Identity(), Vec3(v, 0, 0));
    w.add_body(0, 1.0, 0, Vec3(R + 1e-7, 0, 0), Quat::Identity(), Vec3(-v, 0, 0));
    w.run(20000);
    const double gap = (w.state().body_x[1] - w.state().body_x[0]).norm() - 2 * R;
    if (cohesive) {
      EXPECT_LT(gap, 0.0);  // still overlapping
      EXPECT_LT(std::abs(w.state().body_v[1].x() - w.state().body_v[0].x()), 0.1 * v);
    } else {
      EXPECT_GT(gap, 0.0);
    }
  }
}

std::string setup_error(const std::string& extra_interaction, const std::string& simulation) {
  const std::string text = R"([medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.004
[container]
type = "box"
max = [0.05, 0.04, 0.2]
material = "abs"
[bed]
fill_height = 0.02
[interactions.glass_beads-glass_beads]
restitution = 0.9
friction = 0.16
rolling_friction = 0.0
)" + extra_interaction + "[simulation]\n" + simulation;
  try {
    read_dem_setup(ConfigDocument::from_string(text, "c.toml"));
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(CohesionSjkr, ConfigNamesTheModelAndItsParameterAndRefusesEitherAlone) {
  const DemSetup s = read_dem_setup(ConfigDocument::from_string(R"([medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.004
[container]
type = "box"
max = [0.05, 0.04, 0.2]
material = "abs"
[bed]
fill_height = 0.02
[interactions.glass_beads-glass_beads]
restitution = 0.9
friction = 0.16
rolling_friction = 0.0
cohesion_energy_density = 3e5
[simulation]
cohesion_model = "sjkr"
)",
                                                                "c.toml"));
  EXPECT_EQ(s.model.settings.cohesion, CohesionModel::sjkr);
  EXPECT_EQ(s.model.pair(0, 0).cohesion_energy_density, 3e5);
  std::string e = setup_error("cohesion_energy_density = 3e5\n", "");
  EXPECT_NE(e.find("cohesion_model = \"sjkr\""), std::string::npos) << e;
  e = setup_error("", "cohesion_model = \"sjkr\"\n");
  EXPECT_NE(e.find("none gives one > 0"), std::string::npos) << e;
  e = setup_error("cohesion_energy_density = -1\n", "cohesion_model = \"sjkr\"\n");
  EXPECT_NE(e.find("cohesion_energy_density"), std::string::npos) << e;
  e = setup_error("cohesion_energy_density = 3e5\n", "cohesion_model = \"sjrk\"\n");
  EXPECT_NE(e.find("did you mean 'sjkr'"), std::string::npos) << e;
}

}  // namespace
}  // namespace helica
