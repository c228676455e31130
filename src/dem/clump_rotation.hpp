// The rotation half of a clump's first kick and drift (implicit midpoint at constant angular
// momentum, second order) for a block of bodies as structure of arrays, so that it vectorises.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/types.hpp"

namespace helica {

// 16 bodies (a 2.9 KB block), the fastest size measured for the finish's walk, whose loops take
// the same bodies' lines one after the other (bisphere bed, finish and drift per 500 steps on 1
// thread: 0.45 s at 16, 0.50 at 32, 0.58 at 8; at 64 and 128 slower than 32).
inline constexpr std::size_t kClumpBlock = 16;

// Inputs per body: orientation q (body -> world, principal axes), angular velocity w (world)
// and torque t at the step's start, principal moments i. Outputs: q and w after the step
// (w before the second half kick) and the rotation matrix r of the new q, row-major.
struct ClumpBlock {
  std::size_t size = 0;
  alignas(64) double qw[kClumpBlock], qx[kClumpBlock], qy[kClumpBlock], qz[kClumpBlock];
  alignas(64) double wx[kClumpBlock], wy[kClumpBlock], wz[kClumpBlock];
  alignas(64) double tx[kClumpBlock], ty[kClumpBlock], tz[kClumpBlock];
  alignas(64) double ix[kClumpBlock], iy[kClumpBlock], iz[kClumpBlock];
  alignas(64) double r[9][kClumpBlock];
  // Set where a rotation in the step exceeds the series' range (|angle| >= 0.01 rad): that
  // body's outputs are not valid and it must go through rotate_clump() instead. The narrowest
  // type in rotate_clumps' loop sets how many bodies GCC vectorises at once: 4 bytes make it
  // two vectors of doubles per value, whose chains of divisions and square roots overlap; 1
  // byte made it 32 bodies at once, whose live values spilled. Bisphere drift per 500 steps,
  // 1 thread: 0.78 s (1 byte), 0.61 (8 bytes), 0.54 (4 bytes).
  alignas(64) std::uint32_t large[kClumpBlock];
};
static_assert(sizeof(ClumpBlock::large[0]) * 2 == sizeof(double), "two vectors of doubles per flag vector");

// Advances every body of the block by dt. Same formulas as rotate_clump() but the rotation's
// exp map by its Taylor series only (exact to round-off below 0.01 rad, flagged above).
void rotate_clumps(ClumpBlock& block, double dt);

// The second half kick of the angular velocity, w += R I^-1 R^T (t dt / 2), for every body of
// the block (reads q, w, t, i; writes w).
void kick_clumps(ClumpBlock& block, double half_dt);

// kick_clumps(block, dt / 2) then rotate_clumps(block, dt), in one loop: the same bits, fewer
// operations (their common part is evaluated once). Flagged bodies have neither done.
void kick_and_rotate_clumps(ClumpBlock& block, double dt);

// kick_clumps for one body, with the same bits (for the bodies the fused block flags).
void kick_clump(const Quat& q, Vec3& w, const Vec3& torque, const Vec3& inertia, double half_dt);

// One body, any angle (sin and cos beyond the series' range): q and w in, q and w out; r1 is
// the new orientation's rotation matrix.
void rotate_clump(Quat& q, Vec3& w, const Vec3& torque, const Vec3& inertia, double dt, Mat3& r1);

}  // namespace helica
