#include "app/run_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "app/rft_beside_body.hpp"
#include "app/rank_agreement.hpp"
#include "app/rft_beside_vehicle.hpp"
#include "core/error.hpp"
#include "core/interrupt.hpp"
#include "core/step_count.hpp"
#include "core/wall_clock.hpp"
#include "dem/checkpoint.hpp"
#include "domain/distributed_world.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/file_lock.hpp"
#include "io/summary.hpp"
#include "io/vtk.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

// solid, 0 outside, fractional near open surfaces): the sum of the triangles' signed solid
// angles (Van Oosterom and Strackee) over 4 pi.
double winding_number(const TriangleMesh& m, const Vec3& x) {
  double sum = 0;
  for (std::size_t t = 0; t < m.size(); ++t) {
    const Vec3 a = m.vertex(t, 0) - x, b = m.vertex(t, 1) - x, c = m.vertex(t, 2) - x;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2.0 * std::atan2(num, den);
  }
  return sum / (4.0 * kPi);
}

// Removes the grains of a settled bed that a mesh body (at its initial pose) would overlap
// or enclose: any sphere within its radius of the surface, or with its centre inside
// (|winding number| > 0.5). Placing a screw into a settled bed this way is how the static
// thrust stand is prepared; returns the number removed.
std::size_t carve_mesh_bodies(DemWorld& world, const std::vector<MeshBodySpec>& bodies) {
  const DemState& st = world.state();
  std::vector<bool> keep(st.body_count(), true);
  std::vector<MeshContact> contacts;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Pose& pose = bodies[b].initial_pose;
    for (std::size_t g = 0; g < st.body_count() && g < keep.size(); ++g) {
      for (std::uint32_t k = 0; k < st.body_sphere_count[g] && keep[g]; ++k) {
        const std::uint32_t s = st.body_first_sphere[g] + k;
        const Vec3 c = pose.orientation.conjugate() * (st.sphere_x[s] - pose.position);
        const double r = st.sphere_radius[s];
        if ((c - bodies[b].bound_centre).norm() > bodies[b].bound_radius + r) continue;
        bodies[b].collider->query(c, r, contacts);
        if (!contacts.empty() || std::abs(winding_number(*bodies[b].mesh, c)) > 0.5) keep[g] = false;
      }
    }
  }
  const auto removed = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), false));
  if (removed > 0) world.remove_bodies(keep);
  return removed;
}
// Rank 0's clock (time and step) to the other ranks, whose worlds hold no grains until rank 0
// sends them their shares.
void share_clock(const Ranks& ranks, DemWorld& world) {
  std::string clock = ranks.root() ? nlohmann::json{{"time", world.state().time}, {"step", world.state().step}}.dump()
                                   : std::string();
  ranks.broadcast(clock);
  if (ranks.root()) return;
  const nlohmann::json c = nlohmann::json::parse(clock);
  DemState empty;
  empty.time = c["time"].get<double>();
  empty.step = c["step"].get<std::int64_t>();
  world.set_state(std::move(empty));
}

// The world a run steps: this process's, or one system over the ranks (whose local world holds
// this rank's grains; time and step are the same on every rank).
struct SteppedWorld {
  DemWorld* serial = nullptr;
  std::unique_ptr<DistributedWorld> parted;
  const DemWorld& local() const { return parted ? parted->local() : *serial; }
  const DemState& state() const { return local().state(); }
  const DemModel& model() const { return local().model(); }
  const std::vector<MeshBodyLoads>& body_loads() const { return local().body_loads(); }
  bool drifted_ahead() const { return local().drifted_ahead(); }
  void step(bool next_follows) {
    if (parted) parted->step();
    else serial->step(next_follows);
  }
  // Collectives under ranks.
  // What a co-simulator drives: over ranks it runs on every rank, from the loads summed in rank
  // order (the same bits everywhere), so every rank sets the same poses without a broadcast.
  DemWorld& coupled() { return parted ? parted->local_for_coupling() : *serial; }
  DemStats stats() const { return parted ? parted->stats() : serial->stats(); }
  std::size_t grains() const { return parted ? static_cast<std::size_t>(parted->grain_count()) : serial->state().body_count(); }
  std::size_t spheres() const {
    return parted ? static_cast<std::size_t>(parted->sphere_count()) : serial->state().sphere_count();
  }
  // The whole state on rank 0 (on every other rank an empty one).
  DemState whole_state() const { return parted ? parted->gathered_state() : serial->state(); }
};

}  // namespace

RunResult run_simulation(const DemSetup& setup_in, const RunOptions& options, CoSimulator* cosim) {
  for (const auto& b : setup_in.model.mesh_bodies) {
    if (b.coupled && !cosim) {
      throw Error(fmt::format("{}: body '{}' is driven by a co-simulation (vehicle) that this run does not have",
                              setup_in.config_path, b.name));
    }
  }
  DemSetup setup = setup_in;
  if (options.threads_override > 0) setup.model.settings.threads = options.threads_override;
  // Over several ranks: each steps its brick of the one system; rank 0 writes every file.
  const Ranks* ranks = options.ranks && options.ranks->size() > 1 ? options.ranks : nullptr;
  const bool root = !ranks || ranks->root();
  const bool quiet = options.quiet || !root;
  const auto t_wall0 = std::chrono::steady_clock::now();
  const fs::path out(setup.output.directory);
  std::optional<OutputFolderLock> folder_lock;
  agreed(ranks, true, [&] {
    create_folder(out.string());
    folder_lock.emplace(out.string());
  });
  const std::string ckpt = (out / "checkpoint.ckpt").string();
  const std::string series_path = (out / "series.csv").string();
  const std::string pvd_path = (out / "particles.pvd").string();
  const std::vector<std::string> columns = {
      "time_s", "kinetic_energy_J", "translational_ke_J", "rms_speed_m_s", "max_speed_m_s",
      "contacts", "wall_contacts", "max_overlap_ratio", "neighbour_builds"};

  // Mesh bodies rest while the bed is made and start their motion when the run starts; the
  // start time goes into the checkpoint metadata so that a restart keeps the same clock.
  for (auto& b : setup.model.mesh_bodies) b.motion_start = std::numeric_limits<double>::infinity();
  std::vector<std::string> body_columns;
  for (const auto& b : setup.model.mesh_bodies) {
    for (const char* c : {"fx_N", "fy_N", "fz_N", "tx_Nm", "ty_Nm", "tz_Nm", "axis_torque_Nm", "power_W",
                          "rolling_power_W", "contacts"}) {
      body_columns.push_back(fmt::format("{}_{}", b.name, c));
    }
    for (std::size_t i = 0; i < b.slices.count; ++i) body_columns.push_back(fmt::format("{}_slice{}_axial_N", b.name, i));
  }
  // The bed is made (or reused) without the bodies; they are then placed into it, carving
  // out the grains they would overlap (so one bed serves every body variant and RPM).
  DemSetup bed_setup = setup;
  bed_setup.model.mesh_bodies.clear();
  DemWorld world(options.restart ? setup.model : bed_setup.model);
  BedReport bed;
  double t_end = 0;
  bool restarted = false;
  nlohmann::json meta;
  std::string coupling_state, job_state;
  SeriesRecord series_record;  // the time series, checkpointed with the run
  std::vector<double> body_lift(setup.model.mesh_bodies.size(), 0.0);  // [[bodies]] top_below_surface
  double bed_surface_z = std::nan("");  // the settled bed's mean surface height, m
  if (options.restart) {
    if (!fs::exists(ckpt)) throw Error(fmt::format("{}: no checkpoint to restart from", ckpt));
    // Over ranks rank 0 alone reads it (the others take their shares from it) and every rank
    // learns the rest: metadata, the co-simulator's and the job's bytes, the time.
    agreed(ranks, ranks != nullptr, [&] { world = world_from_checkpoint(setup, ckpt, &meta, &coupling_state, &job_state); });
    if (ranks) {
      std::string meta_text = root ? meta.dump() : std::string();
      for (std::string* bytes : {&meta_text, &coupling_state, &job_state}) ranks->broadcast(*bytes);
      if (!root) meta = nlohmann::json::parse(meta_text);
      share_clock(*ranks, world);
    }
    if (const std::string kind = meta.value("kind", ""); kind != "run" && !kind.empty()) {
      throw Error(fmt::format("{}: this is a {} checkpoint, not a run's (its metadata says kind = \"{}\"): a run "
                              "continues only from the checkpoint.ckpt it wrote; run it again without --restart",
                              ckpt, kind == "bed" ? "settled bed's" : kind, kind));
    }
    if (meta.value("config_hash", "") != setup.config_hash) {
      throw Error(fmt::format("{}: was written by a different config (hash {} vs {} of {}); restarting it "
                              "with changed inputs would not continue the same run",
                              ckpt, meta.value("config_hash", "?"), setup.config_hash, setup.config_path));
    }
    if (job_state.empty()) {
      throw Error(fmt::format("{}: holds no time series of the run (written by a Helica from before checkpoints "
                              "held one), so the run cannot be continued from it; run it again without --restart",
                              ckpt));
    }
    try {
      series_record = SeriesRecord::deserialize(job_state);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", ckpt, e.what()));
    }
    t_end = meta.contains("t_end") && meta["t_end"].is_number() ? meta["t_end"].get<double>() : std::nan("");
    if (!std::isfinite(t_end)) throw Error(fmt::format("{}: holds no finite end time of the run (t_end)", ckpt));
    if (meta.contains("body_lift_m")) body_lift = meta["body_lift_m"].get<std::vector<double>>();
    if (meta.contains("bed_surface_z_m") && meta["bed_surface_z_m"].is_number()) {
      bed_surface_z = meta["bed_surface_z_m"].get<double>();
    }
    shift_bodies(setup, body_lift);
    restarted = true;
  } else {
    // The bed: read by rank 0 from its file, or settled over the ranks and saved by rank 0; every
    // rank learns its report and its time.
    agreed(ranks, false, [&] { bed = prepare_bed(world, bed_setup, options.rebuild_bed, options.quiet, ranks); });
    if (ranks) share_clock(*ranks, world);
    bed_surface_z = bed.surface_mean;
    body_lift = place_bodies_below_surface(setup, bed.surface_mean);
    for (std::size_t b = 0; b < body_lift.size() && !quiet; ++b) {
      if (b >= setup.body_top_below_surface.size() || std::isnan(setup.body_top_below_surface[b])) continue;
      std::fprintf(stderr, "bodies: %s placed with its top %.4g m below the bed surface (z = %.5g m), moved by %.4g m\n",
                   setup.model.mesh_bodies[b].name.c_str(), setup.body_top_below_surface[b], bed.surface_mean,
                   body_lift[b]);
    }
    const std::size_t carved = carve_mesh_bodies(world, setup.model.mesh_bodies);
    if (carved > 0 && !quiet) std::fprintf(stderr, "bodies: removed %zu grains they overlap\n", carved);
    const double duration = options.duration_override >= 0 ? options.duration_override : setup.duration;
    t_end = world.state().time + duration;
  }
  const double t_start = world.state().time;
  const double motion_start = restarted ? meta.value("motion_start", t_start) : t_start;
  if (!setup.model.mesh_bodies.empty()) {
    for (auto& b : setup.model.mesh_bodies) b.motion_start = motion_start;
    DemState state = world.state();
    world = DemWorld(setup.model);
    world.set_state(std::move(state));
  }
  SteppedWorld sim;
  sim.serial = &world;
  if (ranks) {
    // Rank 0 sends each rank its share of the whole state, which it alone keeps until here.
    sim.parted = std::make_unique<DistributedWorld>(*ranks, setup.model, world.state(), DistributedOptions{},
                                                    WholeState::on_rank0);
    if (!root) world = DemWorld(setup.model);
    // A bed too small for its ranks leaves some without grains: they wait on the others.
    std::vector<std::int64_t> owned(static_cast<std::size_t>(ranks->size()), 0);
    owned[static_cast<std::size_t>(ranks->rank())] = static_cast<std::int64_t>(sim.local().owned_bodies());
    ranks->sum(owned);
    const auto idle = std::count(owned.begin(), owned.end(), std::int64_t{0});
    if (idle > 0 && root) {
      std::fprintf(stderr, "helica: warning: %ld of the %d ranks hold no grains (%zu grains in all): fewer ranks "
                           "would run this bed as fast\n",
                   static_cast<long>(idle), ranks->size(), world.state().body_count());
    }
  }
  if (cosim) {
    if (restarted) {
      cosim->restore(sim.coupled(), coupling_state);
    } else {
      cosim->start(sim.coupled(), bed.surface_mean);
    }
  }
  std::vector<std::string> all_columns = columns;
  all_columns.insert(all_columns.end(), body_columns.begin(), body_columns.end());
  if (cosim) {
    const auto extra = cosim->series_columns();
    all_columns.insert(all_columns.end(), extra.begin(), extra.end());
  }
  if (restarted && series_record.columns != all_columns) {
    throw Error(fmt::format("{}: the checkpoint's time series has other columns than this run writes", ckpt));
  }
  series_record.columns = all_columns;
  // series.csv is written from the record: on a restart its rows up to the checkpoint come back
  // from the checkpoint, and those the interrupted run wrote after it are dropped.
  std::optional<TimeSeriesWriter> series;
  std::optional<PvdCollection> pvd;
  agreed(ranks, true, [&] {
    series.emplace(series_path, all_columns);
    for (const auto& row : series_record.rows) series->append(row);
    pvd.emplace(restarted ? PvdCollection::resume(pvd_path, t_start) : PvdCollection(pvd_path));
  });

  const double dt = setup.model.settings.time_step;
  auto steps_for = [&](double interval, std::string_view what) {
    return interval > 0 ? std::max<std::int64_t>(1, steps_in(interval, dt, what)) : std::int64_t{0};
  };
  const std::int64_t series_every = steps_for(setup.output.series_interval, "[output] series_interval");
  const std::int64_t ckpt_every = steps_for(setup.output.checkpoint_interval, "[output] checkpoint_interval");
  const std::int64_t vtk_every = steps_for(setup.output.vtk_interval, "[output] vtk_interval");
  // A checkpoint's end time before its own time is a damaged file (the kind and hash matched).
  const std::int64_t total_steps =
      steps_in(std::max(0.0, t_end - sim.state().time), dt,
               restarted ? fmt::format("{}: the run's end time {:.6g} s", ckpt, t_end) : std::string("the run's duration"));
  const std::int64_t first_step = sim.state().step;
  const std::int64_t last_step = first_step + total_steps;
  // Output cadences count from the step the run started at (kept in the checkpoint), so that
  // a restart writes its rows and frames at the same steps as an uninterrupted run.
  const std::int64_t origin_step = restarted ? meta.value("origin_step", first_step) : first_step;
  // --stop-after ends this invocation early, as an interruption would: the checkpoint keeps
  // the run's end time and --restart continues to it.
  // A run that ended at the end of its bed (CoSimulator::end_reason) stays ended on restart.
  std::string end_reason = restarted ? meta.value("end_reason", std::string()) : std::string();
  const std::int64_t stop_step =
      !end_reason.empty() ? first_step
      : options.stop_after > 0 ? std::min(last_step, first_step + std::max<std::int64_t>(1, steps_in(options.stop_after, dt, "--stop-after")))
                             : last_step;

  // The step and end reason of the last checkpoint written, while nothing was recorded since:
  // the run's last step may have written the one its end would write again.
  std::int64_t checkpointed_step = -1;
  std::string checkpointed_end;
  auto record = [&] {
    checkpointed_step = -1;  // the co-simulator's state may take the row in
    const DemStats st = sim.stats();
    std::vector<double> row = {sim.state().time, st.kinetic_energy, st.translational_ke, st.rms_speed,
                               st.max_speed, static_cast<double>(st.contacts), static_cast<double>(st.wall_contacts),
                               st.max_overlap_ratio, static_cast<double>(sim.state().neighbours.builds)};
    // Per mesh body: world-frame force, torque about the current spin-axis point, drive power.
    for (std::size_t b = 0; b < sim.body_loads().size(); ++b) {
      const MeshBodyLoads& l = sim.body_loads()[b];
      const Vec3 f = l.loads.force_world(), t = l.loads.torque_world(l.axis_point);
      row.insert(row.end(), {f.x(), f.y(), f.z(), t.x(), t.y(), t.z(), l.axis_torque, l.drive_power,
                             l.rolling_drive_power, static_cast<double>(l.loads.contact_count())});
      const Vec3 axis = sim.model().mesh_bodies[b].slices.axis_body.normalized();
      for (const Vec3& sf : l.loads.slice_forces_body()) row.push_back(sf.dot(axis));
    }
    if (cosim) cosim->append_series(sim.coupled(), row);
    if (series) series->append(row);
    series_record.rows.push_back(std::move(row));
  };
  auto snapshot = [&] {
    const std::string name = fmt::format("particles_{:08d}.vtp", sim.state().step);
    const DemState whole = sim.parted ? sim.parted->gathered_state() : DemState{};
    agreed(ranks, true, [&] {
      if (sim.parted) write_particles((out / name).string(), whole);
      else write_particles((out / name).string(), world);
      pvd->add(sim.state().time, (out / name).string());
      pvd->write();
    });
  };
  auto checkpoint = [&] {
    if (series) series->flush();
    const std::string metadata = nlohmann::json{{"kind", "run"},
                                                {"config", setup.config_path},
                                                {"config_hash", setup.config_hash},
                                                {"t_end", t_end},
                                                {"motion_start", motion_start},
                                                {"origin_step", origin_step},
                                                {"body_lift_m", body_lift},
                                                {"bed_surface_z_m", bed_surface_z},
                                                {"end_reason", end_reason}}
                                     .dump();
    // Over ranks, the whole state gathered on rank 0: the same file as one process writes, which
    // a restart on any number of ranks reads.
    const DemState whole = sim.parted ? sim.parted->gathered_state() : DemState{};
    agreed(ranks, true, [&] {
      save_checkpoint(ckpt, sim.parted ? whole : world.state(), sim.model().shapes, material_names(sim.model()),
                      metadata, cosim ? cosim->save_state() : std::string(), series_record.serialize());
    });
    checkpointed_step = sim.state().step;
    checkpointed_end = end_reason;
  };
  if (!restarted) {
    record();
    snapshot();
    checkpoint();
  }

  const std::size_t grains = sim.grains();
  ProgressLine progress(quiet || !(setup.output.progress_interval > 0) ? 1e300 : setup.output.progress_interval,
                        static_cast<long long>(grains));
  const double rebuild0 = sim.local().rebuild_wall_seconds();
  const DemWorld::PhaseSeconds phases0 = sim.local().phase_seconds();
  const std::int64_t mesh_rebuilds0 = sim.local().mesh_only_rebuilds();
  const std::int64_t carried0 = sim.local().carried_pair_rows();
  const std::int64_t builds0 = sim.state().neighbours.builds;
  const auto t_loop0 = std::chrono::steady_clock::now();
  std::string failure;
  bool interrupted = false;
  double last_good_checkpoint = sim.state().time;
  try {
    while (sim.state().step < stop_step) {
      // A stop request ends the run where its state is whole (not drifted half a step ahead),
      // with a checkpoint below: --restart continues it.
      // Over ranks, they agree on it every kInterruptCheckSteps steps (one exchange).
      constexpr std::int64_t kInterruptCheckSteps = 20;
      const bool asked = ranks ? sim.state().step % kInterruptCheckSteps == 0 && ranks->any(interrupt_requested())
                               : interrupt_requested();
      if (!sim.drifted_ahead() && asked) {
        interrupted = true;
        break;
      }
      if (cosim) cosim->before_step(sim.coupled());
      // Nothing reads the grains until the next step (no output after this one, no vehicle,
      // whose checks may stop the run between steps): the next step's drift rides on this one.
      const std::int64_t k_after = sim.state().step + 1 - origin_step;
      const bool next_follows = !cosim && sim.state().step + 1 < stop_step &&
                                !(series_every && k_after % series_every == 0) &&
                                !(vtk_every && k_after % vtk_every == 0) && !(ckpt_every && k_after % ckpt_every == 0);
      sim.step(next_follows);
      if (cosim) cosim->after_step(sim.coupled());
      const std::int64_t k = sim.state().step - origin_step;
      if (series_every && k % series_every == 0) record();
      if (vtk_every && k % vtk_every == 0) snapshot();
      if (ckpt_every && k % ckpt_every == 0) {
        checkpoint();
        last_good_checkpoint = sim.state().time;
      }
      progress.update(sim.state().time, sim.state().step, t_end);
      if (cosim) {
        end_reason = cosim->end_reason(sim.coupled());
        if (!end_reason.empty()) break;
      }
    }
  } catch (const SimulationError& e) {
    failure = e.what();
  }
  const double loop_seconds = seconds_since(t_loop0);
  const std::int64_t steps_done = sim.state().step - first_step;
  const std::int64_t steps_since_origin = sim.state().step - origin_step;
  const bool stopped_early = failure.empty() && end_reason.empty() && sim.state().step < last_step;
  if (failure.empty()) {
    // Final row and frame, unless the loop just wrote them (times must increase).
    if (!stopped_early && steps_done > 0) {
      if (!series_every || steps_since_origin % series_every != 0) record();
      if (!vtk_every || steps_since_origin % vtk_every != 0) snapshot();
    }
    if (checkpointed_step != sim.state().step || checkpointed_end != end_reason) checkpoint();
  } else if (series) {
    series->flush();
  }
  const double particle_steps = static_cast<double>(steps_done) * static_cast<double>(grains);
  RunResult r;
  r.config_path = setup.config_path;
  r.config_hash = setup.config_hash;
  r.output_directory = out.string();
  r.restarted = restarted;
  r.status = !failure.empty() ? RunStatus::failed
             : interrupted    ? RunStatus::interrupted
             : stopped_early  ? RunStatus::stopped
                              : RunStatus::completed;
  r.threads = setup.model.settings.threads;
  r.time_step = setup.time_step;
  r.grains = grains;
  r.spheres = sim.spheres();
  r.walls = sim.model().walls.size();
  r.start_time = t_start;
  r.end_time = sim.state().time;
  r.target_end_time = t_end;
  r.steps = steps_done;
  RunTiming& tm = r.timing;
  tm.wall_seconds = seconds_since(t_wall0);
  tm.loop_seconds = loop_seconds;
  tm.steps_per_second = loop_seconds > 0 ? steps_done / loop_seconds : 0.0;
  tm.particle_steps_per_second = loop_seconds > 0 ? particle_steps / loop_seconds : 0.0;
  tm.force_seconds = sim.local().phase_seconds().forces - phases0.forces;
  tm.drift_seconds = sim.local().phase_seconds().drift - phases0.drift;
  tm.finish_seconds = sim.local().phase_seconds().finish - phases0.finish;
  tm.rebuild_seconds = sim.local().rebuild_wall_seconds() - rebuild0;
  tm.neighbour_builds = sim.state().neighbours.builds - builds0;
  tm.mesh_only_rebuilds = sim.local().mesh_only_rebuilds() - mesh_rebuilds0;
  tm.carried_pair_rows = sim.local().carried_pair_rows() - carried0;
  r.final_stats = sim.stats();
  r.neighbour_builds = sim.state().neighbours.builds;
  r.series_path = series_path;
  r.particles_path = pvd_path;
  r.checkpoint_path = ckpt;
  if (!restarted) r.bed = bed;
  r.bed_surface_z = bed_surface_z;
  r.end_reason = end_reason;
  r.error = failure;
  r.last_good_checkpoint_time = last_good_checkpoint;
  r.series = std::move(series_record);
  if (!setup.model.mesh_bodies.empty()) {
    r.has_bodies = true;
    r.steady_analysis = setup.steady;
    try {
      r.bodies = summarise_body_loads(r.series, setup.model.mesh_bodies, setup.steady);
      // RFT beside each prescribed body (vehicle parts get theirs in the vehicle's results).
      for (std::size_t b = 0; b < r.bodies.size(); ++b) {
        const MeshBodySpec& spec = setup.model.mesh_bodies[b];
        if (!spec.coupled) r.bodies[b].rft = rft_beside_body(setup, spec, bed_surface_z);
      }
    } catch (const Error& e) {
      r.bodies.clear();
      r.bodies_error = e.what();
    }
  }
  return r;
}

namespace {

// Writes summary.json, then refuses a failed run with what a user needs to continue it.
RunResult finished(RunResult r, const RunOptions& options) {
  const Ranks* ranks = options.ranks && options.ranks->size() > 1 ? options.ranks : nullptr;
  agreed(ranks, true, [&] { write_run_summary(r); });
  if (r.status == RunStatus::failed) {
    throw Error(fmt::format("{}\nthe last good checkpoint ({}) is at t = {:.6g} s; outputs up to the failure are in {}",
                            r.error, r.checkpoint_path, r.last_good_checkpoint_time, r.output_directory));
  }
  return r;
}

}  // namespace

RunResult run_job(const DemSetup& setup, const RunOptions& options) {
  return finished(run_simulation(setup, options, nullptr), options);
}

RunResult run_vehicle_job(const DemSetup& setup, VehicleCoSimulator& cosim, const RunOptions& options) {
  const RftBesideInputs rft_inputs = rft_beside_inputs(setup, cosim.spec());
  RunResult r = run_simulation(setup, options, &cosim);
  r.has_vehicle = true;
  try {
    VehicleResult v = vehicle_result(r.series, cosim.motor_info(), cosim.spec().steady, cosim.craft_mass(),
                                     cosim.bed_surface());
    // RFT at the run's operating point; its failure costs the comparison, not the results.
    try {
      v.rft = rft_beside_vehicle_run(rft_inputs, v);
    } catch (const std::exception& e) {
      v.rft = VehicleRft{};
      v.rft->status = "failed";
      v.rft->reason = e.what();
    }
    r.vehicle = std::move(v);
  } catch (const Error& e) {
    r.vehicle_error = e.what();
  }
  return finished(std::move(r), options);
}

}  // namespace helica
