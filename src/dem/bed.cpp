#include "dem/bed.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <unordered_map>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/step_count.hpp"

namespace helica {

namespace {

double uniform01(std::mt19937_64& rng) { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; }

// Uniformly distributed random rotation (Shoemake's method).
Quat random_rotation(std::mt19937_64& rng) {
  const double u1 = uniform01(rng), u2 = uniform01(rng), u3 = uniform01(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3),
              b * std::cos(2 * kPi * u3))
      .normalized();
}

std::size_t pick_component(const MediumSpec& m, std::mt19937_64& rng) {
  const double u = uniform01(rng);
  double acc = 0;
  for (std::size_t i = 0; i < m.components.size(); ++i) {
    acc += m.components[i].fraction;
    if (u <= acc) return i;
  }
  return m.components.size() - 1;
}

// The free fall from the lattice always gets this long, even where settle_time_max is shorter
// (a pour that is not to settle); beyond it, settle_time_max bounds it.
constexpr double kMaxUnboundedFall = 1.0;  // s

// The world stepped in place.
class WorldSettler final : public BedSettler {
 public:
  void begin(DemWorld& world) override { world_ = &world; }
  void end(DemWorld&) override {}
  void run(std::int64_t steps) override { world_->run(steps); }
  DemStats stats() override { return world_->stats(); }
  double time() const override { return world_->state().time; }
  std::int64_t step() const override { return world_->state().step; }
  void set_drag_rate(double rate) override { world_->set_drag_rate(rate); }

 private:
  DemWorld* world_ = nullptr;
};

void settle_until_rest(BedSettler& world, const DemSetup& setup, double dt, double min_time, double max_time,
                       BedReport& rep, const std::function<void(const SettleProgress&)>& progress) {
  const auto check_steps = std::max<std::int64_t>(1, static_cast<std::int64_t>(1e-3 / dt));
  const double t0 = world.time();
  while (true) {
    world.run(check_steps);
    const DemStats st = world.stats();
    const double t = world.time() - t0;
    if (progress) progress({world.time(), st.rms_speed, st.max_speed, world.step()});
    rep.rms_speed = st.rms_speed;
    rep.max_speed = st.max_speed;
    if (t >= min_time && st.rms_speed < setup.bed.settle_speed && st.max_speed < 10 * setup.bed.settle_speed) {
      rep.settled = true;
      return;
    }
    if (t >= max_time) {
      rep.settled = false;
      return;
    }
  }
}

// Free fall, then (optionally) drag until at rest, then without drag until at rest again, so
// the reported state is at rest under the real contact law alone.
void settle_phases(BedSettler& world, const DemSetup& setup, double dt, double min_time, double max_time,
                   BedReport& rep, const std::function<void(const SettleProgress&)>& progress) {
  const double t0 = world.time();
  // Without gravity (or nearly) the free fall before drag settling would last for ever: it
  // lasts at most settle_time_max, or kMaxUnboundedFall where that is longer.
  min_time = std::min(min_time, std::max(max_time, kMaxUnboundedFall));
  if (setup.bed.settle_drag_rate > 0) {
    world.set_drag_rate(0);
    world.run(static_cast<std::int64_t>(min_time / dt));
    world.set_drag_rate(setup.bed.settle_drag_rate);
    settle_until_rest(world, setup, dt, 0, max_time - (world.time() - t0), rep, progress);
    world.set_drag_rate(0);
    if (!rep.settled) return;
    min_time = 0.01;
  }
  settle_until_rest(world, setup, dt, min_time, std::max(0.0, max_time - (world.time() - t0)), rep, progress);
}

// One settling of `world`'s grains, stepped by `settler`.
void settle(DemWorld& world, BedSettler& settler, const DemSetup& setup, double min_time, double max_time,
            BedReport& rep, const std::function<void(const SettleProgress&)>& progress) {
  settler.begin(world);
  settle_phases(settler, setup, world.model().settings.time_step, min_time, max_time, rep, progress);
  settler.end(world);
}

}  // namespace

BedEstimate estimate_bed(const DemSetup& setup) {
  const ContainerSpec& c = setup.container;
  const MediumSpec& m = setup.medium;
  // Mean grain volume and sphere count (number-weighted, over the size distributions).
  double mean_volume = 0, mean_spheres = 0;
  {
    std::mt19937_64 probe(setup.bed.seed ^ 0x9e3779b97f4a7c15ULL);
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
      const auto& comp = m.components[pick_component(m, probe)];
      const double s = comp.size.sample(probe) / comp.nominal_size;
      mean_volume += setup.model.shapes[comp.shape].volume * s * s * s / n;
      mean_spheres += static_cast<double>(setup.model.shapes[comp.shape].spheres.size()) / n;
    }
  }
  // Container volume below the fill height, by sampling a regular grid.
  const Vec3 lo = c.bbox_min(), hi = c.bbox_max();
  const double top = setup.bed.fill_height;
  double fill_volume = 0;
  if (c.kind == ContainerSpec::Kind::box) {
    fill_volume = (hi.x() - lo.x()) * (hi.y() - lo.y()) * (top - lo.z());
  } else {
    const int n = 80;
    const Vec3 span(hi.x() - lo.x(), hi.y() - lo.y(), top - lo.z());
    std::size_t inside = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
          const Vec3 p = lo + Vec3((i + 0.5) / n * span.x(), (j + 0.5) / n * span.y(), (k + 0.5) / n * span.z());
          if (c.contains(p, 0)) ++inside;
        }
    fill_volume = span.prod() * static_cast<double>(inside) / (static_cast<double>(n) * n * n);
  }
  BedEstimate e;
  const double grains = setup.bed.insertion_fraction * fill_volume / mean_volume;
  // Counts past 1e15 are reported as such (their bytes are what the refusal quotes).
  e.grains = static_cast<std::size_t>(std::min(grains, 1e15));
  e.spheres = static_cast<std::size_t>(std::min(grains * mean_spheres, 1e15));
  e.bytes = grains * kBytesPerGrain + grains * mean_spheres * kBytesPerSphere;
  return e;
}

BedReport build_bed(DemWorld& world, const DemSetup& setup, const std::function<void(const SettleProgress&)>& progress,
                    BedSettler* settler) {
  const auto wall0 = std::chrono::steady_clock::now();
  WorldSettler in_place;
  BedSettler& stepper = settler ? *settler : in_place;
  if (world.state().body_count() != 0) throw Error("build_bed: the world already holds grains");
  // Each settling phase is bounded by settle_time_max, so that bound bounds the steps.
  steps_in(setup.bed.settle_time_max, world.model().settings.time_step, "[bed] settle_time_max");
  std::mt19937_64 rng(setup.bed.seed);

  const ContainerSpec& c = setup.container;
  const MediumSpec& m = setup.medium;
  const Vec3 lo = c.bbox_min(), hi = c.bbox_max();
  const double top = setup.bed.fill_height;
  const std::size_t target = estimate_bed(setup).grains;
  if (target == 0) throw Error("bed: the fill region holds no grains (fill_height too low?)");

  // Jittered lattice from the floor up, only inside the container. A lattice holds grains at
  // about half their settled density, so a closed container (the study's horizontal cylinder)
  // may not take them all at once: then the batch that fits falls and comes to rest, and the
  // next batch goes on the lattice layers above it, until all are in.
  const double spacing = setup.bed.lattice_spacing * m.max_extent;
  const double margin = 0.5 * m.max_extent + 0.02 * spacing;
  const double jitter = 0.5 * (spacing - m.max_extent);
  std::size_t placed = 0;
  double highest = lo.z();
  const int nx = static_cast<int>((hi.x() - lo.x()) / spacing), ny = static_cast<int>((hi.y() - lo.y()) / spacing);
  const double g = std::max(world.model().settings.gravity.norm(), 1e-6);
  BedReport rep;
  rep.settle_speed = setup.bed.settle_speed;
  const std::int64_t step0 = world.state().step;
  double lattice_floor = lo.z();  // first batch: the container floor; later: above the grains at rest
  for (int batch = 1;; ++batch) {
    const std::size_t before = placed;
    const int nz = static_cast<int>((hi.z() - lattice_floor) / spacing);
    const Vec3 origin(lo.x(), lo.y(), lattice_floor);
    for (int k = 0; k < nz && placed < target; ++k) {
      for (int j = 0; j < ny && placed < target; ++j) {
        for (int i = 0; i < nx && placed < target; ++i) {
          Vec3 p = origin + spacing * Vec3(i + 0.5, j + 0.5, k + 0.5);
          p += jitter * Vec3(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
          if (!c.contains(p, margin)) continue;
          const auto& comp = m.components[pick_component(m, rng)];
          const double scale = comp.size.sample(rng) / comp.nominal_size;
          world.add_body(comp.shape, scale, comp.material, p, random_rotation(rng));
          highest = std::max(highest, p.z());
          ++placed;
        }
      }
    }
    if (placed == target) break;
    if (placed == before) {
      throw Error(fmt::format("bed: the container holds only {} of the {} grains needed for fill_height {:.4g} m "
                              "on the insertion lattice (spacing {:.3g} m, {} batches); make the container taller",
                              placed, target, top, spacing, batch));
    }
    settle(world, stepper, setup, std::sqrt(2 * (highest - lo.z()) / g), setup.bed.settle_time_max, rep, progress);
    double poured_top = lo.z();
    for (std::size_t s = 0; s < world.state().sphere_count(); ++s) {
      poured_top = std::max(poured_top, world.state().sphere_x[s].z() + world.state().sphere_radius[s]);
    }
    // A grain's lowest point lies at most spacing / 2 below its lattice point (half its extent
    // plus the jitter), so layers from here up cannot touch the grains at rest.
    lattice_floor = poured_top + 0.02 * spacing;
    highest = poured_top;
  }
  {
    std::ostringstream os;
    os << rng;
    world.set_rng_state(os.str());
  }

  const double fall = std::sqrt(2 * (highest - lo.z()) / g);
  settle(world, stepper, setup, fall, setup.bed.settle_time_max, rep, progress);
  // Trim grains whose centre lies above the target height, then let the rest come to rest.
  {
    const auto& st = world.state();
    std::vector<bool> keep(st.body_count());
    std::size_t removed = 0;
    for (std::size_t b = 0; b < st.body_count(); ++b) {
      keep[b] = st.body_x[b].z() <= top;
      removed += keep[b] ? 0 : 1;
    }
    if (removed > 0) {
      world.remove_bodies(keep);
      settle(world, stepper, setup, std::min(0.05, setup.bed.settle_time_max), setup.bed.settle_time_max, rep, progress);
    }
  }
  BedReport measured = measure_bed(world, c, m.mean_size, setup.bed.seed);
  measured.settled = rep.settled;
  measured.rms_speed = rep.rms_speed;
  measured.max_speed = rep.max_speed;
  measured.settle_speed = rep.settle_speed;
  measured.settle_time = world.state().time;
  measured.steps = world.state().step - step0;
  measured.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return measured;
}

BedReport measure_bed(const DemWorld& world, const ContainerSpec& c, double d, std::uint64_t seed) {
  const DemState& st = world.state();
  BedReport rep;
  rep.grains = st.body_count();
  if (rep.grains == 0) return rep;
  const Vec3 lo = c.bbox_min(), hi = c.bbox_max();
  // Surface: highest grain top per column of width 2 d, columns at least d inside the walls.
  const double col = 2 * d;
  const int cx = std::max(1, static_cast<int>((hi.x() - lo.x()) / col));
  const int cy = std::max(1, static_cast<int>((hi.y() - lo.y()) / col));
  std::vector<double> top(static_cast<std::size_t>(cx) * cy, -1e300);
  for (std::size_t s = 0; s < st.sphere_count(); ++s) {
    const Vec3& x = st.sphere_x[s];
    const int i = static_cast<int>((x.x() - lo.x()) / col), j = static_cast<int>((x.y() - lo.y()) / col);
    if (i < 0 || j < 0 || i >= cx || j >= cy) continue;
    double& t = top[static_cast<std::size_t>(j) * cx + i];
    t = std::max(t, x.z() + st.sphere_radius[s]);
  }
  std::vector<double> heights;
  for (int j = 0; j < cy; ++j) {
    for (int i = 0; i < cx; ++i) {
      const double h = top[static_cast<std::size_t>(j) * cx + i];
      if (h < -1e299) continue;
      const Vec3 centre(lo.x() + (i + 0.5) * col, lo.y() + (j + 0.5) * col, h - d);
      if (!c.contains(centre, d + col / 2)) continue;
      heights.push_back(h);
    }
  }
  if (!heights.empty()) {
    double sum = 0, sum2 = 0;
    for (double h : heights) sum += h;
    rep.surface_mean = sum / heights.size();
    for (double h : heights) sum2 += (h - rep.surface_mean) * (h - rep.surface_mean);
    rep.surface_roughness = std::sqrt(sum2 / heights.size());
    rep.surface_columns = heights.size();
  }
  // Solid fraction: random points in the interior region, tested against the spheres.
  const double z0 = lo.z() + 2 * d, z1 = rep.surface_mean - 2 * d;
  if (z1 <= z0) return rep;
  double rmax = 0;
  for (double r : st.sphere_radius) rmax = std::max(rmax, r);
  const double h = 2 * rmax;
  auto cell_key = [&](const Vec3& x) {
    const auto i = static_cast<std::int64_t>(std::floor((x.x() - lo.x()) / h));
    const auto j = static_cast<std::int64_t>(std::floor((x.y() - lo.y()) / h));
    const auto k = static_cast<std::int64_t>(std::floor((x.z() - lo.z()) / h));
    return (k * 100003 + j) * 100003 + i;
  };
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells;
  for (std::size_t s = 0; s < st.sphere_count(); ++s) cells[cell_key(st.sphere_x[s])].push_back(static_cast<std::uint32_t>(s));
  std::mt19937_64 rng(seed);
  const int samples = 200000;
  int tried = 0, hits = 0;
  double mass_hits = 0;
  std::vector<double> density(world.model().materials.size());
  for (std::size_t k = 0; k < density.size(); ++k) density[k] = world.model().materials[k].density;
  while (tried < samples) {
    const Vec3 p(lo.x() + uniform01(rng) * (hi.x() - lo.x()), lo.y() + uniform01(rng) * (hi.y() - lo.y()),
                 z0 + uniform01(rng) * (z1 - z0));
    if (!c.contains(p, 2 * d)) continue;
    ++tried;
    bool inside = false;
    int mat = 0;
    for (int dz = -1; dz <= 1 && !inside; ++dz)
      for (int dy = -1; dy <= 1 && !inside; ++dy)
        for (int dx = -1; dx <= 1 && !inside; ++dx) {
          auto it = cells.find(cell_key(p + h * Vec3(dx, dy, dz)));
          if (it == cells.end()) continue;
          for (std::uint32_t s : it->second) {
            if ((st.sphere_x[s] - p).squaredNorm() < st.sphere_radius[s] * st.sphere_radius[s]) {
              inside = true;
              mat = st.sphere_material[s];
              break;
            }
          }
        }
    if (inside) {
      ++hits;
      mass_hits += density[mat];
    }
  }
  rep.solid_fraction = static_cast<double>(hits) / tried;
  rep.bulk_density = mass_hits / tried;
  return rep;
}

}  // namespace helica
