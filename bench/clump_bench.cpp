// Clump rotation cost on one core: one block of kClumpBlock bodies advanced by one step
// (rotate_clumps, the drift's rotation) and one second half kick (kick_clumps), per body.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "dem/clump_rotation.hpp"

namespace {

using namespace helica;

// Bisphere-like bodies (two equal moments, one smaller), random orientations, spins and
// torques of a settled bed's size (|w| dt well inside the series' range).
ClumpBlock random_block() {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  ClumpBlock b;
  b.size = kClumpBlock;
  for (std::size_t k = 0; k < kClumpBlock; ++k) {
    double q[4] = {n(rng), n(rng), n(rng), n(rng)};
    const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    b.qw[k] = q[0] / len, b.qx[k] = q[1] / len, b.qy[k] = q[2] / len, b.qz[k] = q[3] / len;
    b.wx[k] = 5 * n(rng), b.wy[k] = 5 * n(rng), b.wz[k] = 5 * n(rng);
    b.tx[k] = 1e-7 * n(rng), b.ty[k] = 1e-7 * n(rng), b.tz[k] = 1e-7 * n(rng);
    b.ix[k] = 2.0e-11, b.iy[k] = 2.4e-11, b.iz[k] = 2.4e-11;
  }
  return b;
}

void BM_RotateClumps(benchmark::State& state) {
  ClumpBlock b = random_block();
  for (auto _ : state) {
    rotate_clumps(b, 1e-5);
    benchmark::DoNotOptimize(b.r[0][0]);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(kClumpBlock));
}
BENCHMARK(BM_RotateClumps);

void BM_KickClumps(benchmark::State& state) {
  ClumpBlock b = random_block();
  for (auto _ : state) {
    kick_clumps(b, 0.5e-5);
    benchmark::DoNotOptimize(b.wx[0]);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(kClumpBlock));
}
BENCHMARK(BM_KickClumps);

}  // namespace
