// Cost of the vectorised Hertz-Mindlin law on one core: one full batch of grain pairs (two in
// three touching, some sliding), per contact, with the batch's copy-in measured apart.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "dem/contact_batch.hpp"
#include "dem/contact_models.hpp"

namespace {

using namespace helica;

// Pairs of ~1 mm glass beads as in the reference bed: overlaps of ~1e-3 R, every third pair
// just apart, every fifth nearly frictionless (so it slides), random spins and histories.
ContactBatch reference_batch(bool clumps) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ContactBatch b{};
  for (std::size_t k = 0; k < kContactBatch; ++k) {
    const double ri = 1e-3 * (1 + 0.05 * u(rng)), rj = 1e-3 * (1 + 0.05 * u(rng));
    const double gap = 1e-3 * (0.5 + 0.5 * u(rng)) * (k % 3 != 0 ? 1.0 : -1.0);
    const double dist = (ri + rj) * (1 - gap);
    double nx = u(rng), ny = u(rng), nz = u(rng);
    const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
    nx /= len, ny /= len, nz /= len;
    b.dx[k] = dist * nx, b.dy[k] = dist * ny, b.dz[k] = dist * nz;
    b.dist2[k] = (b.dx[k] * b.dx[k] + b.dy[k] * b.dy[k]) + b.dz[k] * b.dz[k];
    b.ri[k] = ri, b.rj[k] = rj;
    b.mi[k] = 1.0e-5, b.mj[k] = 1.1e-5;
    b.inv_ii[k] = 2.5e5, b.inv_ij[k] = 2.4e5;
    b.vx[k] = 1e-3 * u(rng), b.vy[k] = 1e-3 * u(rng), b.vz[k] = 1e-3 * u(rng);
    b.wix[k] = u(rng), b.wiy[k] = u(rng), b.wiz[k] = u(rng);
    b.wjx[k] = u(rng), b.wjy[k] = u(rng), b.wjz[k] = u(rng);
    if (clumps) {
      b.oix[k] = 5e-4 * u(rng), b.oiy[k] = 5e-4 * u(rng), b.oiz[k] = 5e-4 * u(rng);
      b.ojx[k] = 5e-4 * u(rng), b.ojy[k] = 5e-4 * u(rng), b.ojz[k] = 5e-4 * u(rng);
    }
    b.hx[k] = 1e-7 * u(rng), b.hy[k] = 1e-7 * u(rng), b.hz[k] = 1e-7 * u(rng);
    b.e_star[k] = 3.8e7, b.g_star[k] = 1.5e7, b.damping[k] = 0.02;
    b.friction[k] = k % 5 == 0 ? 0.001 : 0.16;
    b.rolling[k] = 2.5e-5;
    b.cohesion[k] = 0.0;
  }
  b.size = kContactBatch;
  return b;
}

// The law changes the histories it reads, so each pass starts from a copy of the inputs:
// BM_BatchCopy is that copy alone, to subtract.
template <bool Clumps, bool WithLaw>
void BM_Batch(benchmark::State& state) {
  const ContactBatch input = reference_batch(Clumps);
  ContactBatch b;
  for (auto _ : state) {
    b = input;
    benchmark::DoNotOptimize(b);
    if constexpr (WithLaw) {
      hertz_mindlin_batch<Clumps, RollingConstantTorqueModel, CohesionNoneModel>(b, 5e-6);
      benchmark::DoNotOptimize(b);
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(kContactBatch));
}
BENCHMARK(BM_Batch<false, false>)->Name("BM_BatchCopy");
BENCHMARK(BM_Batch<false, true>)->Name("BM_BatchLawSpheresRolling");
BENCHMARK(BM_Batch<true, true>)->Name("BM_BatchLawClumpsRolling");

}  // namespace
