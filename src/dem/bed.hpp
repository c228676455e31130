// Granular bed builder: fills a container with grains on a jittered lattice, lets them settle
// under the scenario's gravity until at rest, trims to the target height, and measures the bed.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "dem/setup.hpp"
#include "dem/world.hpp"

namespace helica {

struct BedReport {
  std::size_t grains = 0;
  double solid_fraction = 0;     // in an interior sample region (away from walls and surface)
  double bulk_density = 0;       // kg/m^3, same region
  double surface_mean = 0;       // m, mean over columns of the highest grain top
  double surface_roughness = 0;  // m, standard deviation of the column heights
  std::size_t surface_columns = 0;
  double settle_time = 0;        // simulated s
  std::int64_t steps = 0;
  bool settled = false;
  bool reused = false;          // loaded from its file, settled by an earlier process (the settling
                                // figures below are that process's, as the file records them)
  double rms_speed = 0, max_speed = 0;  // at the end
  double settle_speed = 0;       // the criterion used
  double wall_seconds = 0;
};

// The rest criterion: rms grain speed below settle_speed and the fastest grain below
// 10 x settle_speed, checked every millisecond of simulated time after the free-fall time.
struct SettleProgress {
  double time, rms_speed, max_speed;
  std::int64_t step;
};

// What the bed builder steps while the grains settle: the world itself by default; over MPI
// ranks, one system divided among them, made from the world's grains and gathered back.
class BedSettler {
 public:
  virtual ~BedSettler() = default;
  // A settling phase starts from `world`'s grains and ends with them back in `world` (on every
  // rank the same).
  virtual void begin(DemWorld& world) = 0;
  virtual void end(DemWorld& world) = 0;
  virtual void run(std::int64_t steps) = 0;
  virtual DemStats stats() = 0;  // the whole system's
  virtual double time() const = 0;
  virtual std::int64_t step() const = 0;
  virtual void set_drag_rate(double rate) = 0;
};

// What a config's bed will hold, before any is made: the grain count the bed builder inserts
// (the same number), their spheres, and an upper estimate of the memory a run on them takes
// (state, neighbour lists and contact histories: kBytesPerGrain per grain plus
// kBytesPerSphere per sphere, above the 450-750 B per sphere measured on sphere beds).
struct BedEstimate {
  std::size_t grains = 0;
  std::size_t spheres = 0;
  double bytes = 0;
};
inline constexpr double kBytesPerGrain = 256, kBytesPerSphere = 1024;
BedEstimate estimate_bed(const DemSetup& setup);

// Creates the grains in `world` (which must be empty and built from setup.model) and settles them.
// The lattice batches, the trim and the measurement are made on `world`; the settling phases
// step `settler` (null: the world itself).
BedReport build_bed(DemWorld& world, const DemSetup& setup,
                    const std::function<void(const SettleProgress&)>& progress = {}, BedSettler* settler = nullptr);

// Measures surface height, solid fraction and bulk density of the grains in `world`.
BedReport measure_bed(const DemWorld& world, const ContainerSpec& container, double mean_size,
                      std::uint64_t seed = 12345);

}  // namespace helica
