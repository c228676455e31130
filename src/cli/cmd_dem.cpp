// DEM subcommands: `info` (time step and model report), `bed` (build and settle a bed),
// `run` (run a DEM simulation with outputs and checkpoints), `sweep` (one run per speed),
// `bench` (LAMMPS-data benchmark).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "app/body_load_summary.hpp"
#include "app/run_job.hpp"
#include "app/sweep_job.hpp"
#include "app/vehicle_figure.hpp"
#include "dem/checkpoint.hpp"
#include "dem/lammps_data.hpp"
#include "dem/setup.hpp"
#include "domain/distributed_world.hpp"
#include "geometry/body_kind.hpp"
#include "geometry/screw.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "cli/vehicle_cli.hpp"

namespace helica::cli {

namespace {

struct DemArgs {
  std::string config;
  std::string output;
  int threads = 0;
  double duration = -1;
  double stop_after = -1;
  bool restart = false;
  bool rebuild_bed = false;
  bool quiet = false;
  bool resolved = false;  // info: print the config with its bases merged in
};

// With [vehicle], its motors' bodies become co-simulated and `vehicle` receives it.
DemSetup load_setup(const DemArgs& a, std::optional<CraftSpec>* vehicle = nullptr) {
  ConfigDocument doc = ConfigDocument::from_file(a.config);
  DemSetup s = read_dem_setup(doc, a.output);
  std::optional<CraftSpec> v = read_vehicle_section(doc, s);
  if (vehicle) *vehicle = std::move(v);
  check_top_level(doc.root());
  return s;
}

int info(const DemArgs& a) {
  std::optional<CraftSpec> vehicle;
  const DemSetup s = load_setup(a, &vehicle);
  if (a.resolved) {
    // The config as it runs: its bases (`extends`) merged in, as TOML; checked first, as above.
    const ConfigDocument doc = ConfigDocument::from_file(a.config);
    fmt::print("# {} resolved from {}\n", a.config, fmt::join(doc.files(), " <- "));
    fmt::print("{}", doc.resolved_toml());
    return 0;
  }
  const auto& ts = s.time_step;
  fmt::print("config            {}\n", s.config_path);
  fmt::print("gravity           ({:.4g}, {:.4g}, {:.4g}) m/s^2\n", s.model.settings.gravity.x(),
             s.model.settings.gravity.y(), s.model.settings.gravity.z());
  fmt::print("materials:\n");
  for (const auto& m : s.model.materials) {
    fmt::print("  {:<14} rho {:8.1f} kg/m^3  E {:10.4g} Pa  nu {:.3f}\n", m.name, m.density, m.youngs_modulus,
               m.poisson_ratio);
  }
  fmt::print("grains:\n");
  for (const auto& c : s.medium.components) {
    const auto& sh = s.model.shapes[c.shape];
    fmt::print("  {:<12} size {:.4g} m (min {:.4g}, max {:.4g})  spheres {}  fraction {:.3f}  material {}\n",
               sh.name, c.nominal_size, c.size.min_size(), c.size.max_size(), sh.spheres.size(), c.fraction,
               s.model.materials[c.material].name);
  }
  fmt::print("time step:\n");
  fmt::print("  Rayleigh time   {:.4g} s (smallest sphere radius {:.4g} m, {})\n", ts.rayleigh_time,
             ts.smallest_radius, ts.material);
  fmt::print("  time step       {:.4g} s = {:.1f} % of T_R (safe bound {:.0f} % = {:.4g} s){}\n", ts.time_step,
             100 * ts.fraction, 100 * ts.max_fraction, ts.max_fraction * ts.rayleigh_time,
             ts.fraction > ts.max_fraction ? "  UNSAFE (allowed by allow_unsafe_time_step)" : "");
  fmt::print("  Hertz contact   {:.4g} s at {:.3g} m/s impact = {:.0f} steps per contact\n", ts.hertz_time,
             ts.impact_speed, ts.hertz_time / ts.time_step);
  fmt::print("  neighbour skin  {:.4g} m\n", s.model.settings.skin);
  fmt::print("bed: fill height {:.4g} m, file {}\n", s.bed.fill_height, s.bed.file);
  fmt::print("output: {}\n", s.output.directory);
  fmt::print("threads: {}{}\n", a.threads > 0 ? a.threads : s.model.settings.threads,
             a.threads > 0 ? " (-t)" : " ([simulation] threads)");
  if (vehicle) print_vehicle_info(*vehicle);
  return 0;
}

int bed(const DemArgs& a, const Ranks& ranks) {
  const DemSetup s = load_setup(a);
  RunOptions o;
  o.threads_override = a.threads;
  o.quiet = a.quiet;
  o.ranks = &ranks;
  const BedJobResult job = bed_job(s, o);
  if (!ranks.root()) return job.bed.settled ? 0 : kExitSimulation;
  const BedReport& b = job.bed;
  fmt::print("bed {}{}\n", s.bed.file, ranks.size() > 1 ? fmt::format(" (settled on {} MPI ranks)", ranks.size()) : "");
  fmt::print("  grains            {}\n", b.grains);
  fmt::print("  solid fraction    {:.4f}\n", b.solid_fraction);
  fmt::print("  bulk density      {:.1f} kg/m^3\n", b.bulk_density);
  fmt::print("  surface height    {:.5g} m (roughness {:.3g} m over {} columns)\n", b.surface_mean,
             b.surface_roughness, b.surface_columns);
  fmt::print("  settled           {} (rms speed < {:.4g} m/s and max speed < {:.4g} m/s; final rms {:.3g} m/s)\n",
             b.settled ? "yes" : "NO", b.settle_speed, 10 * b.settle_speed, b.rms_speed);
  fmt::print("  simulated         {:.4g} s in {} steps, {:.1f} s wall\n", b.settle_time, b.steps, b.wall_seconds);
  if (!b.settled) {
    std::fprintf(stderr, "helica: warning: the bed did not come to rest within settle_time_max; raise it or "
                         "relax settle_speed\n");
    return kExitSimulation;
  }
  return 0;
}

RunOptions run_options(const DemArgs& a) {
  RunOptions o;
  o.threads_override = a.threads;
  o.duration_override = a.duration;
  o.stop_after = a.stop_after;
  o.restart = a.restart;
  o.rebuild_bed = a.rebuild_bed;
  o.quiet = a.quiet;
  return o;
}

// The steady-state summary of each mesh body's loads (results.bodies of summary.json), with a
// warning for every quantity that did not settle.
void print_body_loads(const RunResult& r) {
  if (!r.bodies_error.empty()) {
    std::fprintf(stderr, "helica: warning: no body-load summary: %s\n", r.bodies_error.c_str());
  }
  if (!r.has_bodies || !r.bodies_error.empty()) return;
  const SteadyOptions& o = r.steady_analysis;
  fmt::print("  body loads (steady: {:g} s running mean within {:g} % of the previous one; mean over the last {:g} s):\n",
             o.window_s, 100 * o.tolerance, o.average_last_s);
  // In name order, as summary.json lists them.
  std::vector<const BodyLoadSummary*> bodies;
  for (const BodyLoadSummary& b : r.bodies) bodies.push_back(&b);
  std::sort(bodies.begin(), bodies.end(), [](const auto* a, const auto* b) { return a->name < b->name; });
  for (const BodyLoadSummary* b : bodies) {
    fmt::print("{}", format_body_load_summary(*b, "  "));
    const auto unsteady = b->unsteady_quantities();
    if (!unsteady.empty()) {
      std::fprintf(stderr,
                   "helica: warning: body %s: %s did not reach steady state; the means shown cover the last "
                   "window, for information only (see the notes in summary.json)\n",
                   b->name.c_str(), fmt::format("{}", fmt::join(unsteady, ", ")).c_str());
    }
  }
}

int run(const DemArgs& a, const Ranks& ranks) {
  std::optional<CraftSpec> vehicle;
  const DemSetup s = load_setup(a, &vehicle);
  RunResult r;
  RunOptions options = run_options(a);
  options.ranks = &ranks;
  // Over several ranks one system is divided among them (docs/cluster.md); rank 0 writes and
  // prints, the others end with the run's status.
  if (vehicle) {
    VehicleCoSimulator cosim(*vehicle, s);
    r = run_vehicle_job(s, cosim, options);
    if (!ranks.root()) return r.status == RunStatus::interrupted ? kExitInterrupted : 0;
    // The vehicle's time-series figure; a missing matplotlib costs the figure, not the run.
    const std::string figure_note =
        add_vehicle_figure(r, fmt::format("helica run {}", std::filesystem::path(s.config_path).filename().string()));
    if (!figure_note.empty()) std::fprintf(stderr, "helica: warning: no vehicle figure: %s\n", figure_note.c_str());
  } else {
    r = run_job(s, options);
    if (!ranks.root()) return r.status == RunStatus::interrupted ? kExitInterrupted : 0;
  }
  const RunTiming& t = r.timing;
  fmt::print("run {} ({})\n", s.config_path, run_status_name(r.status));
  fmt::print("  grains {}  spheres {}  threads {}{}\n", r.grains, r.spheres, r.threads,
             ranks.size() > 1 ? fmt::format(" on each of {} ranks", ranks.size()) : std::string());
  fmt::print("  simulated {:.4g} s -> {:.4g} s in {} steps of {:.4g} s\n", r.start_time, r.end_time, r.steps,
             s.time_step.time_step);
  fmt::print("  wall {:.2f} s, {:.3g} particle-steps/s\n", t.wall_seconds, t.particle_steps_per_second);
  fmt::print("  kinetic energy {:.4g} J, rms speed {:.3g} m/s, contacts {}\n", r.final_stats.kinetic_energy,
             r.final_stats.rms_speed, r.final_stats.contacts);
  if (r.bed) {
    fmt::print("  bed: {} grains, solid fraction {:.4f}, surface {:.5g} m\n", r.bed->grains, r.bed->solid_fraction,
               r.bed->surface_mean);
  }
  print_body_loads(r);
  if (r.has_vehicle) print_vehicle_results(r.vehicle ? &*r.vehicle : nullptr, r.vehicle_error);
  if (r.vehicle && !r.vehicle->figures.empty()) fmt::print("  figure {} (and .svg)\n", r.vehicle->figures[0]);
  if (r.status == RunStatus::stopped) fmt::print("  stopped early (--stop-after); continue with --restart\n");
  if (!r.end_reason.empty()) fmt::print("  ended early, complete: {}\n", r.end_reason);
  fmt::print("  outputs in {}\n", s.output.directory);
  if (r.status == RunStatus::interrupted) {
    std::fprintf(stderr, "helica: interrupted: checkpoint written at t = %.6g s; continue with --restart\n", r.end_time);
    return kExitInterrupted;
  }
  if (r.status == RunStatus::failed) {
    throw SimulationError(fmt::format("{} (the outputs up to then, and the last checkpoint, are in {})", r.error,
                                      s.output.directory));
  }
  return 0;
}

struct SweepArgs {
  DemArgs dem;
  std::vector<double> rpm;
  std::string body;
};

int sweep(const SweepArgs& a, const Ranks& ranks) {
  std::optional<CraftSpec> vehicle;
  const DemSetup s = load_setup(a.dem, &vehicle);
  if (vehicle) {
    throw Error(fmt::format("{}: sweep turns a prescribed body; this config drives its bodies with [vehicle] motors, "
                            "so run it with `helica run` (one speed per config)", s.config_path));
  }
  SweepOptions o;
  o.rpm = a.rpm;
  o.body = a.body;
  o.run = run_options(a.dem);
  o.run.ranks = &ranks;
  const SweepResult result = run_sweep(s, o);
  if (!ranks.root()) return result.failed_runs > 0 ? kExitSimulation : 0;
  fmt::print("sweep {} (body {}) -> {}/sweep.csv\n", s.config_path, result.body, result.output);
  fmt::print("  {:>8} {:>11} {:>10} {:>12} {:>12} {:>10} {:>7} {:>8}\n", "rpm", "thrust N", "sd N", "vertical N",
             "torque N m", "power W", "steady", "wall s");
  for (const SweepRun& run : result.runs) {
    if (!run.body) {
      fmt::print("  {:>8g} failed: {}\n", run.rpm, run.error.empty() ? std::string("?") : run.error);
      continue;
    }
    const BodyLoadSummary& b = *run.body;
    fmt::print("  {:>8g} {:>11.5g} {:>10.4g} {:>12.5g} {:>12.5g} {:>10.5g} {:>7} {:>8.1f}\n", run.rpm, b.thrust.mean,
               b.thrust.stddev, b.vertical_force.mean, b.axis_torque.mean, b.power.mean, b.steady() ? "yes" : "NO",
               run.wall_seconds);
  }
  // RFT beside the DEM: the same body at its start pose and speed (docs/s1.md).
  bool rft_header = false;
  for (const SweepRun& run : result.runs) {
    if (!run.body) continue;
    const BodyLoadSummary& b = *run.body;
    if (!b.rft || !b.rft->ok) {
      fmt::print("  RFT beside at {:g} rpm: skipped ({})\n", run.rpm,
                 b.rft ? b.rft->reason : std::string("no RFT entry in the run's summary"));
      continue;
    }
    const RftBesideBody& rft = *b.rft;
    if (!rft_header) {
      fmt::print("  RFT beside ({}, zeta {:.4g} N/m^3, the body at its start pose; DEM / RFT in brackets):\n",
                 rft.medium, rft.zeta);
      fmt::print("  {:>8} {:>18} {:>18} {:>20} {:>18}\n", "rpm", "thrust N", "vertical N", "torque N m", "power W");
      rft_header = true;
    }
    const auto cell = [](double rft_value, double dem_value) {
      return fmt::format("{:.4g} ({:.2f})", rft_value, dem_value / rft_value);
    };
    fmt::print("  {:>8g} {:>18} {:>18} {:>20} {:>18}\n", run.rpm, cell(rft.thrust, b.thrust.mean),
               cell(rft.vertical_force, b.vertical_force.mean), cell(rft.axis_torque, b.axis_torque.mean),
               cell(rft.power, b.power.mean));
  }
  if (result.failed_runs > 0) {
    throw SimulationError(fmt::format("{} of {} sweep runs failed (errors in {}/sweep.json)", result.failed_runs,
                            result.runs.size(), s.output.directory));
  }
  return 0;
}

// A field of /proc/self/status in bytes ("VmHWM": peak resident set, "VmRSS": current).
long status_bytes(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1)) * 1024;
  }
  return -1;
}
long peak_rss_bytes() { return status_bytes("VmHWM"); }
// Restarts the peak count at the current resident set (Linux clear_refs "5"); false if refused.
bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

struct BenchArgs {
  std::string data;
  long steps = 5000, warmup = 500;
  int threads = 1;
  double skin = 2e-4, dt = 5e-6;
  std::string rolling = "constant_torque";
  std::string kernel = "fast";
  std::string prefetch = "auto";
  std::string shape = "sphere";
  double screw_rpm = 0;  // > 0: a spinning P6 screw mesh in the bed (what a mesh body costs)
  // A bed relaxed once and reused (the bisphere bed needs ~10^4 steps to come to rest):
  double relax_drag = 0;    // 1/s, velocity drag during the warm-up only
  std::string save_state;   // checkpoint written after the warm-up
  std::string start_state;  // grains taken from this checkpoint instead of the data file's
};

// The reference bed of ../shared/bench: walls at x = 0, xhi, y = 0, yhi, z = 0 (top open),
// one material for grains and walls with the model of bench/RESULTS.md.
int bench_on_ranks(const BenchArgs& a, const DemWorld& whole, const Ranks& ranks);

int bench(const BenchArgs& a, const Ranks& ranks) {
  const auto t0 = std::chrono::steady_clock::now();
  // The file's arrays are freed before the run, so the peak RSS counts the engine's memory.
  auto build = [&a]() {
    const LammpsSphereData d = read_lammps_sphere_data(a.data);
    MaterialLibrary lib;
    lib.add({"bench_glass", d.densities.empty() ? 2500.0 : d.densities[0], 7.0e7, 0.24});
    lib.set_interaction("bench_glass", "bench_glass", {0.97, 0.16, 2.5e-5});
    DemModel m;
    m.materials = {lib.material("bench_glass")};
    m.build_pair_table(lib);
    // The bisphere variant (what clumps cost): every grain becomes a randomly oriented
    // bisphere of aspect 1.1 inscribed in it (length d, width d / 1.1), so that the bed starts
    // without overlaps, about 14 % looser by volume, and comes to rest after short falls. (A
    // bisphere of the sphere's volume pokes 0.024 d out of it at each end: that bed starts
    // compressed and was still far from rest after 4000 steps.)
    m.shapes.push_back(a.shape == "bisphere" ? bisphere_shape(2e-3 / 1.1, 1.1) : sphere_shape(2e-3));
    m.settings.time_step = a.dt;
    m.settings.skin = a.skin;
    m.settings.threads = a.threads;
    m.settings.rolling = *rolling_model_named(a.rolling);
    m.settings.kernel = a.kernel == "reference" ? ForceKernel::reference : ForceKernel::fast;
    m.settings.prefetch = a.prefetch == "on"    ? PartnerPrefetch::on
                          : a.prefetch == "off" ? PartnerPrefetch::off
                                                : PartnerPrefetch::automatic;
    m.settings.domain_lo = d.box_lo - Vec3::Constant(0.1);
    m.settings.domain_hi = d.box_hi + Vec3::Constant(1.0);
    ContainerSpec box;
    box.min = Vec3(0, 0, 0);
    box.max = Vec3(d.box_hi.x(), d.box_hi.y(), d.box_hi.z());
    box.open_top = true;
    add_container_walls(box, m);
    // The mesh variant: a double-blade P6 screw (5 cm across, 7 cm long) along x through the
    // box centre, 2.5 cm above the floor, spinning at screw_rpm; grains that overlap the
    // blades or hub are left out, so the screw turns inside the settled bed from the start.
    const Vec3 screw_centre(0.5 * d.box_hi.x(), 0.5 * d.box_hi.y(), 0.025);
    ScrewParams screw;
    screw.pitch = 0.06;
    screw.outer_radius = 0.025;
    screw.inner_radius = 0.005;
    screw.length = std::min(0.07, d.box_hi.x() - 0.01);
    screw.segments_per_turn = 144;
    screw.radial_segments = 8;
    if (a.screw_rpm > 0) {
      PrescribedMotion motion;
      motion.axis_world = Vec3::UnitX();
      motion.axis_point = screw_centre;
      motion.rpm = a.screw_rpm;
      Pose pose;
      pose.position = screw_centre;
      pose.orientation = Quat::FromTwoVectors(Vec3::UnitZ(), Vec3::UnitX());
      m.mesh_bodies.push_back(make_mesh_body(body_kind_name(BodyKind::screw), make_screw_mesh(screw), 0, pose, motion));
    }
    DemWorld w(std::move(m));
    std::mt19937_64 rng(1);
    std::normal_distribution<double> gauss;
    std::vector<std::uint32_t> tris;
    std::vector<MeshContact> touching;
    for (std::size_t i = 0; i < d.positions.size(); ++i) {
      if (std::abs(d.densities[i] - d.densities[0]) > 1e-9 * d.densities[0]) {
        throw Error(fmt::format("{}: bench expects one density for all grains", a.data));
      }
      if (a.screw_rpm > 0) {
        const MeshBodySpec& body = w.model().mesh_bodies[0];
        const Vec3 c = body.initial_pose.orientation.conjugate() * (d.positions[i] - body.initial_pose.position);
        const double r = 0.5 * d.diameters[i];
        body.collider->candidates(c, r, tris);
        body.collider->query(c, r, tris, touching);
        if (!touching.empty()) continue;
      }
      Quat q = Quat::Identity();
      if (a.shape == "bisphere") q = Quat(gauss(rng), gauss(rng), gauss(rng), gauss(rng)).normalized();
      w.add_body(0, d.diameters[i] / 2e-3, 0, d.positions[i], q);
    }
    if (!a.start_state.empty()) {
      CheckpointData c = load_checkpoint(a.start_state);
      if (c.shapes.size() != w.model().shapes.size() || c.shapes[0].name != w.model().shapes[0].name ||
          c.shapes[0].spheres.size() != w.model().shapes[0].spheres.size()) {
        throw Error(fmt::format("{}: --start-state holds {} grains, not the --shape {} this bench runs",
                                a.start_state, c.shapes.empty() ? std::string("no") : c.shapes[0].name, a.shape));
      }
      if (a.screw_rpm > 0) throw Error("--start-state: not with --screw-rpm (the screw's grains are carved at start)");
      // The neighbour list (with the contact histories) is kept, so it must have been made
      // with this skin; the time step must match for the state to be the relaxed one.
      const nlohmann::json meta = nlohmann::json::parse(c.metadata_json, nullptr, false);
      if (meta.is_discarded() || !meta.contains("skin") || meta["skin"] != a.skin || meta["dt"] != a.dt) {
        throw Error(fmt::format("{}: --start-state was saved with another --skin or --dt (or not by helica bench)",
                                a.start_state));
      }
      c.state.time = 0;
      c.state.step = 0;
      w.set_state(std::move(c.state));
    }
    return w;
  };
  DemWorld w = build();
  if (ranks.size() > 1) return bench_on_ranks(a, w, ranks);
  // Peak of the setup (file parsing, the grains' arrays growing) apart from the run's own.
  const long setup_peak = peak_rss_bytes();
  const bool run_peak_known = reset_peak_rss();
  w.set_drag_rate(a.relax_drag);
  w.run(a.warmup);
  w.set_drag_rate(0);
  if (!a.save_state.empty()) {
    const std::string metadata = nlohmann::json{{"bench_data", a.data}, {"shape", a.shape},       {"warmup", a.warmup},
                                                {"relax_drag", a.relax_drag}, {"skin", a.skin}, {"dt", a.dt}}
                                     .dump();
    save_checkpoint(a.save_state, w.state(), w.model().shapes, {"bench_glass"}, metadata, "");
  }
  const std::int64_t builds0 = w.state().neighbours.builds;
  std::printf("BENCH-TIMED-RUN-BEGIN\n");
  std::fflush(stdout);
  const double rebuild0 = w.rebuild_wall_seconds();
  const DemWorld::PhaseSeconds phases0 = w.phase_seconds();
  const std::int64_t mesh_rebuilds0 = w.mesh_only_rebuilds();
  const std::int64_t ahead0 = w.drifts_ahead();
  const auto t1 = std::chrono::steady_clock::now();
  w.run(a.steps);
  const double loop = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const DemStats st = w.stats();
  const double n = static_cast<double>(w.state().body_count());
  std::printf("Loop time of %.6f on %d procs for %ld steps with %zu atoms\n", loop, a.threads, a.steps,
              w.state().body_count());
  std::printf("particle_steps_per_second = %.6g\n", n * a.steps / loop);
  std::printf("contacts_per_particle = %.4f\n", 2.0 * st.contacts / n);
  std::printf("Ave neighs/atom = %.4f\n", st.neighbour_pairs / n);
  std::printf("Neighbor list builds = %ld\n", static_cast<long>(w.state().neighbours.builds - builds0));
  std::printf("kinetic_energy = %.6g J\n", st.kinetic_energy);
  std::printf("rebuild_seconds = %.3f\n", w.rebuild_wall_seconds() - rebuild0);
  std::printf("mesh_only_rebuilds = %ld\n", static_cast<long>(w.mesh_only_rebuilds() - mesh_rebuilds0));
  // Where the loop's time went (wall seconds); the force chunks' busy times show the balance.
  const DemWorld::PhaseSeconds& phases = w.phase_seconds();
  std::printf("drift_seconds = %.3f\nforce_seconds = %.3f\nfinish_seconds = %.3f\n", phases.drift - phases0.drift,
              phases.forces - phases0.forces, phases.finish - phases0.finish);
  // Steps whose first kick and drift the step before made in its finish (their time is there).
  std::printf("drifts_in_finish = %ld\n", static_cast<long>(w.drifts_ahead() - ahead0));
  std::string busy;
  for (std::size_t c = 0; c < phases.chunk_forces.size(); ++c) {
    const double before = c < phases0.chunk_forces.size() ? phases0.chunk_forces[c] : 0.0;
    busy += fmt::format("{}{:.3f}", c ? " " : "", phases.chunk_forces[c] - before);
  }
  std::printf("force_chunk_busy_seconds = %s\n", busy.c_str());
  if (a.screw_rpm > 0) {
    std::printf("mesh_triangles = %zu\nmesh_contacts = %ld\nscrew_axis_torque = %.6g N m\n",
                w.model().mesh_bodies[0].collider->triangle_count(), static_cast<long>(st.mesh_contacts),
                w.body_loads()[0].axis_torque);
  }
  const long rss = std::max(setup_peak, peak_rss_bytes());
  std::printf("peak_rss_bytes = %ld\nbytes_per_particle = %.1f\n", rss, rss / n);
  // The run alone (warm-up and timed steps, neighbour rebuilds included) and what stays
  // resident at the end: the figures the engine's data structures decide.
  if (run_peak_known) {
    const long run_peak = peak_rss_bytes();
    std::printf("run_peak_rss_bytes = %ld\nrun_bytes_per_particle = %.1f\n", run_peak, run_peak / n);
  }
  const long now = status_bytes("VmRSS");
  std::printf("end_rss_bytes = %ld\nend_bytes_per_particle = %.1f\n", now, now / n);
  std::printf("whole_process_seconds = %.3f\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

// The same bed as one system over the ranks (src/domain): every rank reads the data file, keeps
// its brick's grains and ghosts; the figures are the whole system's, the loop's wall time rank
// 0's, and the share of the loop each rank spent exchanging and summing.
int bench_on_ranks(const BenchArgs& a, const DemWorld& whole, const Ranks& ranks) {
  if (a.relax_drag > 0 || !a.save_state.empty()) {
    throw Error("bench on several ranks: --relax-drag and --save-state are for one process (make the relaxed state "
                "once without mpirun, then give it as --start-state)");
  }
  DistributedWorld w(ranks, whole.model(), whole.state());
  w.run(a.warmup);
  const std::int64_t builds0 = w.local().state().neighbours.builds;
  const DecompositionCounters c0 = w.counters();
  if (ranks.root()) {
    std::printf("BENCH-TIMED-RUN-BEGIN\n");
    std::fflush(stdout);
  }
  ranks.barrier();
  const auto t1 = std::chrono::steady_clock::now();
  w.run(a.steps);
  const double my_loop = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const double my_exchange = w.counters().exchange_seconds - c0.exchange_seconds;
  const std::int64_t moved = w.counters().grains_moved - c0.grains_moved;
  const double my_migration = w.counters().migration_seconds - c0.migration_seconds;
  const double my_rebuild = w.local().rebuild_wall_seconds();
  std::fprintf(stderr, "rank %d: migrations %.3f s, rebuilds %.3f s (all), loop %.3f s\n", ranks.rank(), my_migration,
               my_rebuild, my_loop);
  const std::string mine = fmt::format("{} {} {} {} {}", my_loop, my_exchange, w.local().owned_bodies(),
                                       w.local().state().body_count() - w.local().owned_bodies(), moved);
  const std::vector<std::string> per_rank = ranks.gather(mine);
  const DemStats st = w.stats();
  const std::int64_t grains = w.grain_count();
  if (!ranks.root()) return 0;
  double loop = 0;
  std::string shares, owned, ghosts;
  std::int64_t migrated = 0;
  for (std::size_t r = 0; r < per_rank.size(); ++r) {
    double l = 0, x = 0;
    long o = 0, g = 0, m = 0;
    std::sscanf(per_rank[r].c_str(), "%lf %lf %ld %ld %ld", &l, &x, &o, &g, &m);
    loop = std::max(loop, l);
    shares += fmt::format("{}{:.3f}", r ? " " : "", l > 0 ? x / l : 0.0);
    owned += fmt::format("{}{}", r ? " " : "", o);
    ghosts += fmt::format("{}{}", r ? " " : "", g);
    migrated += m;
  }
  const double n = static_cast<double>(grains);
  std::printf("Loop time of %.6f on %d procs for %ld steps with %ld atoms\n", loop, ranks.size() * a.threads, a.steps,
              static_cast<long>(grains));
  std::printf("ranks = %d\nthreads_per_rank = %d\n", ranks.size(), a.threads);
  std::printf("particle_steps_per_second = %.6g\n", n * a.steps / loop);
  std::printf("contacts_per_particle = %.4f\n", 2.0 * st.contacts / n);
  std::printf("Ave neighs/atom = %.4f\n", st.neighbour_pairs / n);
  std::printf("Neighbor list builds = %ld\n", static_cast<long>(w.local().state().neighbours.builds - builds0));
  std::printf("kinetic_energy = %.6g J\n", st.kinetic_energy);
  std::printf("rank_owned_grains = %s\nrank_ghost_grains = %s\n", owned.c_str(), ghosts.c_str());
  std::printf("rank_exchange_share = %s\ngrains_migrated = %ld\n", shares.c_str(), static_cast<long>(migrated));
  if (a.screw_rpm > 0) std::printf("screw_axis_torque = %.6g N m\n", w.body_loads()[0].axis_torque);
  return 0;
}

}  // namespace

void register_dem_commands(CLI::App& app, CommandSet& commands) {
  // `a` lives in the shared_ptr the subcommand's action captures.
  auto add_common = [](CLI::App* sub, DemArgs& a) {
    sub->add_option("config", a.config, "TOML config file")->required()->check(CLI::ExistingFile);
    sub->add_option("-o,--output", a.output, "output folder (default: [output] directory of the config)")
        ->check(non_empty_path());
    sub->add_option("-t,--threads", a.threads, "OpenMP threads (default: [simulation] threads)")->check(CLI::Range(1, 1024));
    sub->add_flag("-q,--quiet", a.quiet, "no progress lines");
  };
  {
    auto a = std::make_shared<DemArgs>();
    auto* sub = app.add_subcommand("info", "print the model, the Rayleigh time and the safe time step for a config");
    sub->add_option("config", a->config, "TOML config file")->required()->check(CLI::ExistingFile);
    sub->add_flag("--resolved", a->resolved,
                  "print the config with the bases it extends merged in (TOML), instead of the report");
    // The options a run of the config takes that change what info reports (so a run's command
    // line can be checked by swapping `run` for `info`).
    sub->add_option("-o,--output", a->output, "output folder (default: [output] directory of the config)")
        ->check(non_empty_path());
    sub->add_option("-t,--threads", a->threads, "OpenMP threads (default: [simulation] threads)")->check(CLI::Range(1, 1024));
    commands.add(sub, [a] { return info(*a); });
  }
  {
    auto a = std::make_shared<DemArgs>();
    auto* sub = app.add_subcommand("bed", "build and settle the granular bed of a config and save it");
    add_common(sub, *a);
    commands.add(sub, [a, &commands] { return bed(*a, commands.ranks()); }, true);
  }
  {
    auto a = std::make_shared<DemArgs>();
    auto* sub = app.add_subcommand("run", "run a DEM simulation (reusing or building its bed)");
    add_common(sub, *a);
    sub->add_option("-d,--duration", a->duration, "simulated time in s (default: [simulation] duration)")
        ->check(CLI::Range(0.0, 1e6));
    sub->add_option("--stop-after", a->stop_after,
                    "stop after this much simulated time (s), as an interruption would; --restart continues")
        ->check(CLI::Range(1e-12, 1e6));
    sub->add_flag("--restart", a->restart, "continue from the run folder's checkpoint");
    sub->add_flag("--rebuild-bed", a->rebuild_bed, "build the bed again even if its file exists");
    commands.add(sub, [a, &commands] { return run(*a, commands.ranks()); }, true);
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto* sub = app.add_subcommand(
        "sweep", "run a config once per speed of its mesh body on one shared bed, into rpm_<speed>/ folders");
    sub->footer(
        "Writes <output>/sweep.csv (rpm, thrust_N, thrust_sd_N, vertical_force_N, torque_N_m, power_W, steady:\n"
        "steady-state means of the body's loads, steady = 1 when all four settled; rft_thrust_N, rft_vertical_N,\n"
        "rft_torque_N_m, rft_power_W: RFT on the same body at its start pose and speed, nan where RFT does not\n"
        "apply) and sweep.json (docs/s1.md).");
    add_common(sub, a->dem);
    sub->add_option("--rpm", a->rpm, "speeds, comma-separated (default: [sweep] rpm of the config)")->delimiter(',');
    sub->add_option("--body", a->body, "the [[bodies]] name whose rpm is swept (default: [sweep] body, or the only body)");
    sub->add_option("-d,--duration", a->dem.duration, "simulated time of each run in s (default: [simulation] duration)")
        ->check(CLI::Range(0.0, 1e6));
    sub->add_flag("--restart", a->dem.restart,
                  "continue each run that has a checkpoint in its folder (runs without one start afresh)");
    sub->add_flag("--rebuild-bed", a->dem.rebuild_bed, "build the bed again (before the first run) even if its file exists");
    commands.add(sub, [a, &commands] { return sweep(*a, commands.ranks()); }, true);
  }
  {
    auto a = std::make_shared<BenchArgs>();
    auto* sub = app.add_subcommand("bench", "time the reference bed of shared/bench from a LAMMPS data file");
    sub->add_option("--data", a->data, "LAMMPS data file (atom_style sphere)")->required()->check(CLI::ExistingFile);
    sub->add_option("--steps", a->steps, "timed steps");
    sub->add_option("--warmup", a->warmup, "untimed steps first");
    sub->add_option("--threads", a->threads, "OpenMP threads")->check(CLI::Range(1, 1024));
    sub->add_option("--skin", a->skin, "neighbour skin, m");
    sub->add_option("--dt", a->dt, "time step, s");
    sub->add_option("--rolling", a->rolling, "rolling model: constant_torque or none")
        ->check(CLI::IsMember({"constant_torque", "none"}));
    sub->add_option("--kernel", a->kernel, "force kernel: fast (default) or reference (the per-pair-buffer path)")
        ->check(CLI::IsMember({"fast", "reference"}));
    sub->add_option("--prefetch", a->prefetch, "partner prefetch in the force pass: auto (default: from 150,000 spheres), on, off")
        ->check(CLI::IsMember({"auto", "on", "off"}));
    sub->add_option("--screw-rpm", a->screw_rpm, "add a spinning P6 screw mesh (5 x 7 cm) in the bed at this speed")
        ->check(CLI::PositiveNumber);
    sub->add_option("--shape", a->shape, "grains: sphere (default) or bisphere (aspect 1.1, inscribed in each grain)")
        ->check(CLI::IsMember({"sphere", "bisphere"}));
    sub->add_option("--relax-drag", a->relax_drag, "velocity drag during the warm-up only, 1/s (to bring a bed to rest)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--save-state", a->save_state, "write the state after the warm-up to this checkpoint");
    sub->add_option("--start-state", a->start_state,
                    "start from the grains of this checkpoint (from --save-state, same --shape) instead of the "
                    "data file's")
        ->check(CLI::ExistingFile);
    commands.add(sub, [a, &commands] { return bench(*a, commands.ranks()); }, true);
  }
}

}  // namespace helica::cli
