// The clump rotation step (dem/clump_rotation.hpp) against closed forms: torque-free
// precession of a symmetric top, spin-up under a constant torque; and the vectorised block
// against the one-body path, bit for bit.
#include "dem/clump_rotation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace helica {
namespace {


Vec3 angular_momentum(const Quat& q, const Vec3& inertia, const Vec3& w) {
  const Mat3 r = q.toRotationMatrix();
  return r * (r.transpose() * w).cwiseProduct(inertia);
}

TEST(ClumpRotation, BlockGivesTheOneBodyBits) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double dt = 5e-6;
  ClumpBlock block;
  block.size = kClumpBlock;
  std::vector<Quat> q(kClumpBlock);
  std::vector<Vec3> w(kClumpBlock), t(kClumpBlock), inertia(kClumpBlock);
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    q[k] = Quat(u(rng), u(rng), u(rng), u(rng)).normalized();
    // |w| dt up to ~0.017 rad: some bodies beyond the series' range (0.01 rad), most within.
    w[k] = Vec3(u(rng), u(rng), u(rng)) * 2000.0;
    t[k] = Vec3(u(rng), u(rng), u(rng)) * 1e-6;
    inertia[k] = Vec3(1.0 + 0.5 * u(rng), 1.0 + 0.5 * u(rng), 1.0 + 0.5 * u(rng)) * 1e-10;
    block.qw[k] = q[k].w(), block.qx[k] = q[k].x(), block.qy[k] = q[k].y(), block.qz[k] = q[k].z();
    block.wx[k] = w[k].x(), block.wy[k] = w[k].y(), block.wz[k] = w[k].z();
    block.tx[k] = t[k].x(), block.ty[k] = t[k].y(), block.tz[k] = t[k].z();
    block.ix[k] = inertia[k].x(), block.iy[k] = inertia[k].y(), block.iz[k] = inertia[k].z();
  }
  rotate_clumps(block, dt);
  int large = 0, exact = 0;
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    Quat qk = q[k];
    Vec3 wk = w[k];
    Mat3 r1;
    rotate_clump(qk, wk, t[k], inertia[k], dt, r1);
    if (block.large[k]) {
      ++large;
      continue;
    }
    ++exact;
    EXPECT_EQ(block.qw[k], qk.w());
    EXPECT_EQ(block.qx[k], qk.x());
    EXPECT_EQ(block.qy[k], qk.y());
    EXPECT_EQ(block.qz[k], qk.z());
    EXPECT_EQ(block.wx[k], wk.x());
    EXPECT_EQ(block.wy[k], wk.y());
    EXPECT_EQ(block.wz[k], wk.z());
    for (int e = 0; e < 9; ++e) EXPECT_EQ(block.r[e][k], r1(e / 3, e % 3));
    EXPECT_NEAR((r1 - qk.toRotationMatrix()).norm(), 0.0, 1e-15);
  }
  // Flagged exactly where a step's rotation reaches the series' range.
  EXPECT_GT(large, 0);
  EXPECT_GT(exact, 0);
}

TEST(ClumpRotation, KickAndRotateInOneLoopGivesTheBitsOfBoth) {
  // The finish's fused loop (a half kick, then the next step's rotation) against kick_clumps
  // then rotate_clumps on the same block, and kick_clump against kick_clumps, bit for bit.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double dt = 5e-6;
  ClumpBlock fused, apart;
  fused.size = kClumpBlock;
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    const Quat q = Quat(u(rng), u(rng), u(rng), u(rng)).normalized();
    fused.qw[k] = q.w(), fused.qx[k] = q.x(), fused.qy[k] = q.y(), fused.qz[k] = q.z();
    fused.wx[k] = 2000.0 * u(rng), fused.wy[k] = 2000.0 * u(rng), fused.wz[k] = 2000.0 * u(rng);
    fused.tx[k] = 1e-6 * u(rng), fused.ty[k] = 1e-6 * u(rng), fused.tz[k] = 1e-6 * u(rng);
    fused.ix[k] = (1.0 + 0.5 * u(rng)) * 1e-10, fused.iy[k] = (1.0 + 0.5 * u(rng)) * 1e-10;
    fused.iz[k] = (1.0 + 0.5 * u(rng)) * 1e-10;
  }
  apart = fused;
  kick_clumps(apart, 0.5 * dt);
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    Vec3 w(fused.wx[k], fused.wy[k], fused.wz[k]);
    kick_clump(Quat(fused.qw[k], fused.qx[k], fused.qy[k], fused.qz[k]), w, Vec3(fused.tx[k], fused.ty[k], fused.tz[k]),
               Vec3(fused.ix[k], fused.iy[k], fused.iz[k]), 0.5 * dt);
    EXPECT_EQ(w.x(), apart.wx[k]);
    EXPECT_EQ(w.y(), apart.wy[k]);
    EXPECT_EQ(w.z(), apart.wz[k]);
  }
  rotate_clumps(apart, dt);
  kick_and_rotate_clumps(fused, dt);
  int large = 0;
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    EXPECT_EQ(fused.large[k], apart.large[k]);
    if (apart.large[k]) {
      ++large;
      continue;
    }
    EXPECT_EQ(fused.qw[k], apart.qw[k]);
    EXPECT_EQ(fused.qx[k], apart.qx[k]);
    EXPECT_EQ(fused.qy[k], apart.qy[k]);
    EXPECT_EQ(fused.qz[k], apart.qz[k]);
    EXPECT_EQ(fused.wx[k], apart.wx[k]);
    EXPECT_EQ(fused.wy[k], apart.wy[k]);
    EXPECT_EQ(fused.wz[k], apart.wz[k]);
    for (int e = 0; e < 9; ++e) EXPECT_EQ(fused.r[e][k], apart.r[e][k]);
  }
  EXPECT_GT(large, 0);
  EXPECT_LT(large, static_cast<int>(kClumpBlock));
}

TEST(ClumpRotation, StepKeepsTheQuaternionUnit) {
  // The normalisation by one Newton step (near unit) keeps |q| at 1 to round-off over many
  // steps; a quaternion far from unit goes through the square root.
  Quat q(0.3, -0.5, 0.7, 0.1);
  q.normalize();
  Vec3 w(150.0, -80.0, 40.0);
  const Vec3 inertia(2e-10, 1.5e-10, 1e-10), torque(1e-7, 0.0, -2e-7);
  Mat3 r1;
  double worst = 0;
  for (int s = 0; s < 100000; ++s) {
    rotate_clump(q, w, torque, inertia, 5e-6, r1);
    worst = std::max(worst, std::abs(q.squaredNorm() - 1.0));
  }
  EXPECT_LT(worst, 1e-14);
  Quat far(1.5, 0.0, 0.0, 0.0);
  Vec3 w0 = Vec3::Zero();
  rotate_clump(far, w0, Vec3::Zero(), inertia, 5e-6, r1);
  EXPECT_NEAR(far.squaredNorm(), 1.0, 1e-15);
}

// A symmetric top (I1 = I2 != I3) without torque: L is fixed in space; the symmetry axis
// cones about L at the rate |L| / I1; the body-frame spin about it stays constant. The step
// is second order: halving dt quarters the errors.
struct TopErrors {
  double momentum, energy, axis, spin;  // relative, relative, m/m, relative
};

TopErrors run_symmetric_top(double dt) {
  const Vec3 inertia(2e-10, 2e-10, 1e-10);
  Quat q = Quat::Identity();
  // Spin about an axis 30 degrees off the symmetry axis (body z = world z at the start).
  const double spin0 = 300.0 * std::cos(kPi / 6);
  Vec3 w = Vec3(0.0, std::sin(kPi / 6), std::cos(kPi / 6)) * 300.0;
  const Vec3 L0 = angular_momentum(q, inertia, w);
  const double rate = L0.norm() / inertia.x();  // rad/s of the axis about L
  const double e0 = 0.5 * w.dot(L0);
  const double t = 0.6 * 2 * kPi / rate;  // 0.6 of a turn of the cone
  const int steps = static_cast<int>(std::round(t / dt));
  const Vec3 zero = Vec3::Zero();
  Mat3 r1;
  for (int s = 0; s < steps; ++s) rotate_clump(q, w, zero, inertia, dt, r1);
  const Vec3 L = angular_momentum(q, inertia, w);
  const Vec3 expected_axis = Eigen::AngleAxisd(rate * steps * dt, L0.normalized()) * Vec3::UnitZ();
  return {(L - L0).norm() / L0.norm(), std::abs(0.5 * w.dot(L) - e0) / e0, (q * Vec3::UnitZ() - expected_axis).norm(),
          std::abs((q.conjugate() * w).z() - spin0) / spin0};
}

TEST(ClumpRotation, TorqueFreeSymmetricTopPrecessesAtTheClosedFormRate) {
  const TopErrors coarse = run_symmetric_top(4e-5), fine = run_symmetric_top(2e-5);
  // L to round-off (the step keeps it by construction).
  EXPECT_LT(fine.momentum, 1e-12);
  EXPECT_LT(coarse.momentum, 1e-12);
  // The axis where the closed form puts it (4.8e-6 at dt = 2e-5 s), the spin and energy
  // nearly kept (7e-9, 4e-9)...
  EXPECT_LT(fine.axis, 1e-5);
  EXPECT_LT(fine.spin, 2e-8);
  EXPECT_LT(fine.energy, 2e-8);
  // ...with the axis error of second order, the spin's and energy's at least (measured: third).
  EXPECT_NEAR(coarse.axis / fine.axis, 4.0, 0.6);
  EXPECT_GT(coarse.spin / fine.spin, 3.5);
  EXPECT_GT(coarse.energy / fine.energy, 3.5);
}

// From rest under a constant torque along a principal axis: w = T t / I and the angle
// turned is T t^2 / (2 I), whatever the other moments.
TEST(ClumpRotation, ConstantTorqueSpinsUpAsTheClosedForm) {
  const Vec3 inertia(3e-10, 1e-10, 2e-10);
  Quat q = Quat::Identity();
  Vec3 w = Vec3::Zero();
  const Vec3 torque(0.0, 4e-8, 0.0);  // along body y, which stays the world y axis
  const double dt = 1e-5;
  Mat3 r1;
  const int steps = 2000;
  for (int s = 0; s < steps; ++s) {
    rotate_clump(q, w, torque, inertia, dt, r1);
    // The second half kick, as the world applies it: w += R I^-1 R^T (T dt / 2).
    const Mat3 r = q.toRotationMatrix();
    w += r * (r.transpose() * (0.5 * dt * torque)).cwiseQuotient(inertia);
  }
  const double t = steps * dt;
  EXPECT_NEAR(w.y(), torque.y() * t / inertia.y(), 1e-9 * torque.y() * t / inertia.y());
  EXPECT_NEAR(w.x(), 0.0, 1e-9);
  EXPECT_NEAR(w.z(), 0.0, 1e-9);
  const Eigen::AngleAxisd turned(q);
  EXPECT_NEAR(turned.angle(), torque.y() * t * t / (2 * inertia.y()), 1e-6);
  EXPECT_NEAR(std::abs(turned.axis().y()), 1.0, 1e-12);
}

}  // namespace
}  // namespace helica
