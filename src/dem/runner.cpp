#include "dem/runner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.hpp"
#include "core/wall_clock.hpp"
#include "dem/body_summary.hpp"
#include "dem/checkpoint.hpp"
#include "dem/rft_beside_body.hpp"
#include "io/csv.hpp"
#include "io/hash.hpp"
#include "io/summary.hpp"
#include "io/vtk.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> material_names(const DemModel& m) {
  std::vector<std::string> out;
  for (const auto& mat : m.materials) out.push_back(mat.name);
  return out;
}

void write_particles(const std::string& path, const DemWorld& world) {
  const DemState& s = world.state();
  std::vector<VtkField> fields;
  VtkField vel{"velocity_m_s", 3, {}}, id{"body_id", 1, {}}, mat{"material", 1, {}}, speed{"speed_m_s", 1, {}};
  for (std::size_t k = 0; k < s.sphere_count(); ++k) {
    const std::uint32_t b = s.sphere_body[k];
    const Vec3& v = s.body_v[b];
    vel.values.insert(vel.values.end(), {v.x(), v.y(), v.z()});
    speed.values.push_back(v.norm());
    id.values.push_back(s.body_id[b]);
    mat.values.push_back(s.sphere_material[k]);
  }
  fields = {vel, speed, id, mat};
  write_particles_vtp(path, s.sphere_x, s.sphere_radius, fields, VtkEncoding::base64);
}

// Generalised winding number of a triangle mesh about x (1 inside a closed outward-wound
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

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json size_json(const SizeDistribution& s) {
  switch (s.kind) {
    case SizeDistribution::Kind::fixed: return {{"kind", "fixed"}, {"size_m", s.mean}};
    case SizeDistribution::Kind::normal:
      return {{"kind", "normal"}, {"mean_m", s.mean}, {"sd_m", s.sd}, {"clip_sd", s.clip_sd}};
    case SizeDistribution::Kind::list: return {{"kind", "list"}, {"sizes_m", s.sizes}, {"fractions", s.fractions}};
  }
  return {};
}

nlohmann::json shape_json(const ParticleShape& sh) {
  nlohmann::json spheres = nlohmann::json::array();
  for (const auto& c : sh.spheres) spheres.push_back({c.offset.x(), c.offset.y(), c.offset.z(), c.radius});
  return {{"name", sh.name}, {"spheres_xyzr_m", spheres}};
}

// One value in a difference line, shortened.
std::string brief(const nlohmann::json& j) {
  std::string s = j.dump();
  if (s.size() > 72) s = s.substr(0, 69) + "...";
  return s;
}

void collect_differences(const nlohmann::json& a, const nlohmann::json& b, const std::string& path,
                         std::vector<std::string>& out) {
  const auto join = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
  if (a.is_object() && b.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) {
        out.push_back(fmt::format("{}: {} -> (absent)", join(it.key()), brief(it.value())));
      } else {
        collect_differences(it.value(), b[it.key()], join(it.key()), out);
      }
    }
    for (auto it = b.begin(); it != b.end(); ++it) {
      if (!a.contains(it.key())) out.push_back(fmt::format("{}: (absent) -> {}", join(it.key()), brief(it.value())));
    }
    return;
  }
  if (a.is_array() && b.is_array() && a.size() == b.size() && !a.empty() && (a[0].is_object() || a[0].is_array())) {
    for (std::size_t i = 0; i < a.size(); ++i) collect_differences(a[i], b[i], fmt::format("{}[{}]", path, i), out);
    return;
  }
  if (a != b) out.push_back(fmt::format("{}: {} -> {}", path.empty() ? "(all)" : path, brief(a), brief(b)));
}

}  // namespace

nlohmann::json bed_report_json(const BedReport& r) {
  return {{"grains", r.grains},
          {"solid_fraction", r.solid_fraction},
          {"bulk_density_kg_m3", r.bulk_density},
          {"surface_height_m", r.surface_mean},
          {"surface_roughness_m", r.surface_roughness},
          {"surface_columns", r.surface_columns},
          {"settled", r.settled},
          {"settle_criterion", fmt::format("rms speed < {:.4g} m/s and max speed < {:.4g} m/s", r.settle_speed,
                                           10 * r.settle_speed)},
          {"final_rms_speed_m_s", r.rms_speed},
          {"final_max_speed_m_s", r.max_speed},
          {"settle_time_s", r.settle_time},
          {"steps", r.steps},
          {"wall_seconds", r.wall_seconds}};
}

nlohmann::json time_step_json(const TimeStepReport& r) {
  return {{"time_step_s", r.time_step},
          {"rayleigh_time_s", r.rayleigh_time},
          {"fraction_of_rayleigh", r.fraction},
          {"max_safe_fraction", r.max_fraction},
          {"smallest_sphere_radius_m", r.smallest_radius},
          {"material", r.material},
          {"hertz_contact_time_s", r.hertz_time},
          {"impact_speed_m_s", r.impact_speed},
          {"steps_per_hertz_contact", r.hertz_time / r.time_step}};
}

DemWorld world_from_checkpoint(const DemSetup& setup, const std::string& path, nlohmann::json* metadata,
                               std::string* coupling_state) {
  CheckpointData cp = load_checkpoint(path);
  if (coupling_state) *coupling_state = cp.coupling_state;
  DemModel model = setup.model;
  model.shapes = cp.shapes;
  // Map the checkpoint's material indices onto this model's (by name).
  std::vector<int> remap;
  for (const auto& name : cp.material_names) {
    int found = -1;
    for (std::size_t i = 0; i < model.materials.size(); ++i) {
      if (model.materials[i].name == name) found = static_cast<int>(i);
    }
    if (found < 0) {
      throw Error(fmt::format("{}: the checkpoint's grains are made of '{}', which the config {} does not use",
                              path, name, setup.config_path));
    }
    remap.push_back(found);
  }
  for (auto& m : cp.state.sphere_material) m = remap[static_cast<std::size_t>(m)];
  DemWorld world(std::move(model));
  world.set_state(std::move(cp.state));
  if (metadata) {
    *metadata = cp.metadata_json.empty() ? nlohmann::json::object() : nlohmann::json::parse(cp.metadata_json, nullptr, false);
    if (metadata->is_discarded()) *metadata = nlohmann::json::object();
  }
  return world;
}

nlohmann::json bed_inputs_json(const DemSetup& setup) {
  const DemModel& m = setup.model;
  const auto material_name = [&](int i) -> std::string {
    return i >= 0 && static_cast<std::size_t>(i) < m.materials.size() ? m.materials[static_cast<std::size_t>(i)].name
                                                                      : fmt::format("#{}", i);
  };
  // Only what the grains and the container are made of: the bodies' materials do not touch the bed.
  std::vector<int> used;
  for (const auto& c : setup.medium.components) {
    if (std::find(used.begin(), used.end(), c.material) == used.end()) used.push_back(c.material);
  }
  const std::size_t grain_materials = used.size();
  if (std::find(used.begin(), used.end(), setup.container.material) == used.end()) {
    used.push_back(setup.container.material);
  }
  nlohmann::json materials = nlohmann::json::object();
  for (int i : used) {
    if (i < 0 || static_cast<std::size_t>(i) >= m.materials.size()) continue;
    const Material& mat = m.materials[static_cast<std::size_t>(i)];
    materials[mat.name] = {{"density_kg_m3", mat.density},
                           {"youngs_modulus_Pa", mat.youngs_modulus},
                           {"poisson_ratio", mat.poisson_ratio}};
  }
  // Grain-grain and grain-container pairs, named "a-b" with a <= b.
  nlohmann::json interactions = nlohmann::json::object();
  for (std::size_t gi = 0; gi < grain_materials; ++gi) {
    for (int j : used) {
      std::string a = material_name(used[gi]), b = material_name(j);
      if (b < a) std::swap(a, b);
      const std::string key = a + "-" + b;
      if (interactions.contains(key)) continue;
      if (setup.library.has_interaction(a, b)) {
        const Interaction& in = setup.library.interaction(a, b);
        interactions[key] = {{"restitution", in.restitution},
                             {"friction", in.friction},
                             {"rolling_friction", in.rolling_friction}};
      } else if (!m.pair_table.empty()) {  // a hand-made model without a library: the pair table
        const PairParams& p = m.pair(used[gi], j);
        interactions[key] = {{"e_star_Pa", p.e_star},
                             {"g_star_Pa", p.g_star},
                             {"damping_factor", p.damping_factor},
                             {"friction", p.friction},
                             {"rolling_friction", p.rolling_friction}};
      }
    }
  }
  nlohmann::json components = nlohmann::json::array();
  for (const auto& c : setup.medium.components) {
    components.push_back({{"shape", c.shape < m.shapes.size() ? shape_json(m.shapes[c.shape]) : nlohmann::json()},
                          {"material", material_name(c.material)},
                          {"nominal_size_m", c.nominal_size},
                          {"size", size_json(c.size)},
                          {"fraction", c.fraction}});
  }
  const ContainerSpec& cs = setup.container;
  nlohmann::json container{{"material", material_name(cs.material)}};
  if (cs.kind == ContainerSpec::Kind::box) {
    container["type"] = "box";
    container["min_m"] = vec_json(cs.min);
    container["max_m"] = vec_json(cs.max);
    container["open_top"] = cs.open_top;
  } else {
    container["type"] = "cylinder";
    container["centre_m"] = vec_json(cs.centre);
    container["axis"] = vec_json(cs.axis);
    container["radius_m"] = cs.radius;
    container["length_m"] = cs.length;
  }
  const BedSpec& b = setup.bed;
  return {{"simulation",
           {{"gravity_m_s2", vec_json(m.settings.gravity)},
            {"time_step_s", m.settings.time_step},
            {"rolling_model", m.settings.rolling == RollingModel::none ? "none" : "constant_torque"}}},
          {"materials", materials},
          {"interactions", interactions},
          {"medium", {{"components", components}}},
          {"container", container},
          {"bed",
           {{"fill_height_m", b.fill_height},
            {"seed", b.seed},
            {"settle_time_max_s", b.settle_time_max},
            {"settle_speed_m_s", b.settle_speed},
            {"lattice_spacing", b.lattice_spacing},
            {"insertion_fraction", b.insertion_fraction},
            {"settle_drag_rate_1_s", b.settle_drag_rate}}}};
}

std::string bed_inputs_hash(const nlohmann::json& bed_inputs) {
  const std::string text = bed_inputs.dump();
  return fnv1a64_hex(text.data(), text.size());
}

std::vector<std::string> bed_inputs_differences(const nlohmann::json& stored, const nlohmann::json& current,
                                                std::size_t limit) {
  std::vector<std::string> all;
  collect_differences(stored, current, "", all);
  if (all.size() > limit) {
    const std::size_t more = all.size() - limit;
    all.resize(limit);
    all.push_back(fmt::format("... and {} more", more));
  }
  return all;
}

BedReport prepare_bed(DemWorld& world, const DemSetup& setup, bool rebuild, bool quiet) {
  if (!rebuild && fs::exists(setup.bed.file)) {
    nlohmann::json meta;
    DemWorld loaded = [&] {
      try {
        return world_from_checkpoint(setup, setup.bed.file, &meta);
      } catch (const Error& e) {
        throw Error(fmt::format("{}\n(the bed file cannot be reused: run with --rebuild-bed, or delete it)", e.what()));
      }
    }();
    const nlohmann::json current = bed_inputs_json(setup);
    if (meta.contains("bed_inputs")) {
      const std::vector<std::string> diff = bed_inputs_differences(meta["bed_inputs"], current);
      if (!diff.empty()) {
        throw Error(fmt::format(
            "{}: this bed was built from other inputs than {} gives now (bed inputs {} -> {}):\n  {}\n"
            "Reusing it would run on a bed that these inputs do not make: run with --rebuild-bed to build it "
            "again, or delete the file",
            setup.bed.file, setup.config_path, meta.value("bed_inputs_hash", "?"), bed_inputs_hash(current),
            fmt::join(diff, "\n  ")));
      }
    } else {
      std::fprintf(stderr,
                   "helica: warning: %s was saved before bed files recorded their inputs, so it cannot be checked "
                   "against %s; reusing it as it is. If the medium, materials, container, [bed], gravity or time "
                   "step changed since, run with --rebuild-bed\n",
                   setup.bed.file.c_str(), setup.config_path.c_str());
    }
    world = std::move(loaded);
    BedReport rep = measure_bed(world, setup.container, setup.medium.mean_size, setup.bed.seed);
    rep.settled = meta.value("settled", false);
    if (!quiet) {
      std::fprintf(stderr, "bed: reusing %s (%zu grains, surface z = %.4g m)\n", setup.bed.file.c_str(), rep.grains,
                   rep.surface_mean);
    }
    return rep;
  }
  if (!quiet) std::fprintf(stderr, "bed: building %s\n", setup.bed.file.c_str());
  // progress_interval = 0 means no progress lines (docs/dem.md), not one line per step.
  ProgressLine progress(setup.output.progress_interval > 0 ? setup.output.progress_interval : 1e300);
  const double t_max = setup.bed.settle_time_max;
  BedReport rep = build_bed(world, setup, [&](const SettleProgress& p) {
    if (quiet) return;
    progress.set_particles(static_cast<long long>(world.state().body_count()));
    if (progress.update(p.time, world.state().step, t_max)) {
      std::fprintf(stderr, "  settling: rms speed %.3g m/s, max %.3g m/s (at rest below %.3g)\n", p.rms_speed,
                   p.max_speed, setup.bed.settle_speed);
    }
  });
  const nlohmann::json inputs = bed_inputs_json(setup);
  const std::string metadata = nlohmann::json{{"kind", "bed"},
                                              {"config", setup.config_path},
                                              {"config_hash", setup.config_hash},
                                              {"settled", rep.settled},
                                              {"report", bed_report_json(rep)},
                                              {"bed_inputs", inputs},
                                              {"bed_inputs_hash", bed_inputs_hash(inputs)}}
                                   .dump();
  save_checkpoint(setup.bed.file, world.state(), world.model().shapes, material_names(world.model()), metadata, "");
  return rep;
}

nlohmann::json bed_job(const DemSetup& setup, const RunOptions& options) {
  DemSetup local = setup;
  if (options.threads_override > 0) local.model.settings.threads = options.threads_override;
  // The bed is made without the mesh bodies, as run_dem makes it (they are carved in later).
  local.model.mesh_bodies.clear();
  DemWorld world(local.model);
  const auto t0 = std::chrono::steady_clock::now();
  const BedReport rep = prepare_bed(world, local, true, options.quiet);
  const fs::path dir = fs::path(local.bed.file).parent_path();
  write_particles((dir / "bed.vtp").string(), world);
  nlohmann::json summary{{"job", "bed"},
                         {"config", local.config_path},
                         {"config_hash", local.config_hash},
                         {"bed_file", local.bed.file},
                         {"threads", local.model.settings.threads},
                         {"time_step", time_step_json(local.time_step)},
                         {"bed", bed_report_json(rep)},
                         {"spheres", world.state().sphere_count()},
                         {"wall_seconds", seconds_since(t0)}};
  write_json_atomic((dir / "bed_summary.json").string(), summary);
  return summary;
}

nlohmann::json run_dem(const DemSetup& setup_in, const RunOptions& options, CoSimulator* cosim) {
  for (const auto& b : setup_in.model.mesh_bodies) {
    if (b.coupled && !cosim) {
      throw Error(fmt::format("{}: body '{}' is driven by a co-simulation (vehicle) that this run does not have",
                              setup_in.config_path, b.name));
    }
  }
  DemSetup setup = setup_in;
  if (options.threads_override > 0) setup.model.settings.threads = options.threads_override;
  const auto t_wall0 = std::chrono::steady_clock::now();
  const fs::path out(setup.output.directory);
  fs::create_directories(out);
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
  std::string coupling_state;
  std::vector<double> body_lift(setup.model.mesh_bodies.size(), 0.0);  // [[bodies]] top_below_surface
  double bed_surface_z = std::nan("");  // the settled bed's mean surface height, m
  if (options.restart) {
    if (!fs::exists(ckpt)) throw Error(fmt::format("{}: no checkpoint to restart from", ckpt));
    world = world_from_checkpoint(setup, ckpt, &meta, &coupling_state);
    if (meta.value("config_hash", "") != setup.config_hash) {
      throw Error(fmt::format("{}: was written by a different config (hash {} vs {} of {}); restarting it "
                              "with changed inputs would not continue the same run",
                              ckpt, meta.value("config_hash", "?"), setup.config_hash, setup.config_path));
    }
    t_end = meta.value("t_end", 0.0);
    if (meta.contains("body_lift_m")) body_lift = meta["body_lift_m"].get<std::vector<double>>();
    if (meta.contains("bed_surface_z_m") && meta["bed_surface_z_m"].is_number()) {
      bed_surface_z = meta["bed_surface_z_m"].get<double>();
    }
    shift_bodies(setup, body_lift);
    restarted = true;
  } else {
    bed = prepare_bed(world, bed_setup, options.rebuild_bed, options.quiet);
    bed_surface_z = bed.surface_mean;
    body_lift = place_bodies_below_surface(setup, bed.surface_mean);
    for (std::size_t b = 0; b < body_lift.size() && !options.quiet; ++b) {
      if (b >= setup.body_top_below_surface.size() || std::isnan(setup.body_top_below_surface[b])) continue;
      std::fprintf(stderr, "bodies: %s placed with its top %.4g m below the bed surface (z = %.5g m), moved by %.4g m\n",
                   setup.model.mesh_bodies[b].name.c_str(), setup.body_top_below_surface[b], bed.surface_mean,
                   body_lift[b]);
    }
    const std::size_t carved = carve_mesh_bodies(world, setup.model.mesh_bodies);
    if (carved > 0 && !options.quiet) std::fprintf(stderr, "bodies: removed %zu grains they overlap\n", carved);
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
  if (cosim) {
    if (restarted) {
      cosim->restore(world, coupling_state);
    } else {
      cosim->start(world, bed.surface_mean);
    }
  }
  std::vector<std::string> all_columns = columns;
  all_columns.insert(all_columns.end(), body_columns.begin(), body_columns.end());
  if (cosim) {
    const auto extra = cosim->series_columns();
    all_columns.insert(all_columns.end(), extra.begin(), extra.end());
  }
  TimeSeriesWriter series = restarted ? TimeSeriesWriter::resume(series_path, all_columns, t_start)
                                      : TimeSeriesWriter(series_path, all_columns);
  PvdCollection pvd = restarted ? PvdCollection::resume(pvd_path, t_start) : PvdCollection(pvd_path);

  const double dt = setup.model.settings.time_step;
  auto steps_for = [&](double interval) {
    return interval > 0 ? std::max<std::int64_t>(1, std::llround(interval / dt)) : 0;
  };
  const std::int64_t series_every = steps_for(setup.output.series_interval);
  const std::int64_t ckpt_every = steps_for(setup.output.checkpoint_interval);
  const std::int64_t vtk_every = steps_for(setup.output.vtk_interval);
  const auto total_steps = static_cast<std::int64_t>(std::llround((t_end - world.state().time) / dt));
  const std::int64_t first_step = world.state().step;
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
      : options.stop_after > 0 ? std::min(last_step, first_step + std::max<std::int64_t>(1, std::llround(options.stop_after / dt)))
                             : last_step;

  // The step and end reason of the last checkpoint written, while nothing was recorded since:
  // the run's last step may have written the one its end would write again.
  std::int64_t checkpointed_step = -1;
  std::string checkpointed_end;
  auto record = [&] {
    checkpointed_step = -1;  // the co-simulator's state may take the row in
    const DemStats st = world.stats();
    std::vector<double> row = {world.state().time, st.kinetic_energy, st.translational_ke, st.rms_speed,
                               st.max_speed, static_cast<double>(st.contacts), static_cast<double>(st.wall_contacts),
                               st.max_overlap_ratio, static_cast<double>(world.state().neighbours.builds)};
    // Per mesh body: world-frame force, torque about the current spin-axis point, drive power.
    for (std::size_t b = 0; b < world.body_loads().size(); ++b) {
      const MeshBodyLoads& l = world.body_loads()[b];
      const Vec3 f = l.loads.force_world(), t = l.loads.torque_world(l.axis_point);
      row.insert(row.end(), {f.x(), f.y(), f.z(), t.x(), t.y(), t.z(), l.axis_torque, l.drive_power,
                             l.rolling_drive_power, static_cast<double>(l.loads.contact_count())});
      const Vec3 axis = world.model().mesh_bodies[b].slices.axis_body.normalized();
      for (const Vec3& sf : l.loads.slice_forces_body()) row.push_back(sf.dot(axis));
    }
    if (cosim) cosim->append_series(world, row);
    series.append(row);
  };
  auto snapshot = [&] {
    const std::string name = fmt::format("particles_{:08d}.vtp", world.state().step);
    write_particles((out / name).string(), world);
    pvd.add(world.state().time, (out / name).string());
    pvd.write();
  };
  auto checkpoint = [&] {
    series.flush();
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
    save_checkpoint(ckpt, world.state(), world.model().shapes, material_names(world.model()), metadata,
                    cosim ? cosim->save_state() : std::string());
    checkpointed_step = world.state().step;
    checkpointed_end = end_reason;
  };
  if (!restarted) {
    record();
    snapshot();
    checkpoint();
  }

  ProgressLine progress(options.quiet || !(setup.output.progress_interval > 0) ? 1e300 : setup.output.progress_interval,
                        static_cast<long long>(world.state().body_count()));
  const double rebuild0 = world.rebuild_wall_seconds();
  const DemWorld::PhaseSeconds phases0 = world.phase_seconds();
  const std::int64_t mesh_rebuilds0 = world.mesh_only_rebuilds();
  const std::int64_t carried0 = world.carried_pair_rows();
  const std::int64_t builds0 = world.state().neighbours.builds;
  const auto t_loop0 = std::chrono::steady_clock::now();
  std::string failure;
  double last_good_checkpoint = world.state().time;
  try {
    while (world.state().step < stop_step) {
      if (cosim) cosim->before_step(world);
      // Nothing reads the grains until the next step (no output after this one, no vehicle,
      // whose checks may stop the run between steps): the next step's drift rides on this one.
      const std::int64_t k_after = world.state().step + 1 - origin_step;
      const bool next_follows = !cosim && world.state().step + 1 < stop_step &&
                                !(series_every && k_after % series_every == 0) &&
                                !(vtk_every && k_after % vtk_every == 0) && !(ckpt_every && k_after % ckpt_every == 0);
      world.step(next_follows);
      if (cosim) cosim->after_step(world);
      const std::int64_t k = world.state().step - origin_step;
      if (series_every && k % series_every == 0) record();
      if (vtk_every && k % vtk_every == 0) snapshot();
      if (ckpt_every && k % ckpt_every == 0) {
        checkpoint();
        last_good_checkpoint = world.state().time;
      }
      progress.update(world.state().time, world.state().step, t_end);
      if (cosim) {
        end_reason = cosim->end_reason(world);
        if (!end_reason.empty()) break;
      }
    }
  } catch (const SimulationError& e) {
    failure = e.what();
  }
  const double loop_seconds = seconds_since(t_loop0);
  const std::int64_t steps_done = world.state().step - first_step;
  const std::int64_t steps_since_origin = world.state().step - origin_step;
  const bool stopped_early = failure.empty() && end_reason.empty() && world.state().step < last_step;
  if (failure.empty()) {
    // Final row and frame, unless the loop just wrote them (times must increase).
    if (!stopped_early && steps_done > 0) {
      if (!series_every || steps_since_origin % series_every != 0) record();
      if (!vtk_every || steps_since_origin % vtk_every != 0) snapshot();
    }
    if (checkpointed_step != world.state().step || checkpointed_end != end_reason) checkpoint();
  } else {
    series.flush();
  }
  const DemStats st = world.stats();
  const double particle_steps = static_cast<double>(steps_done) * static_cast<double>(world.state().body_count());
  nlohmann::json summary{
      {"job", "run"},
      {"config", setup.config_path},
      {"config_hash", setup.config_hash},
      {"restarted", restarted},
      {"status", !failure.empty() ? "failed" : stopped_early ? "stopped" : "completed"},
      {"threads", setup.model.settings.threads},
      {"time_step", time_step_json(setup.time_step)},
      {"counts", {{"grains", world.state().body_count()}, {"spheres", world.state().sphere_count()},
                  {"walls", world.model().walls.size()}}},
      {"time", {{"start_s", t_start}, {"end_s", world.state().time}, {"target_end_s", t_end}, {"steps", steps_done}}},
      {"timing", {{"wall_seconds", seconds_since(t_wall0)}, {"loop_seconds", loop_seconds},
                  {"steps_per_second", loop_seconds > 0 ? steps_done / loop_seconds : 0.0},
                  {"particle_steps_per_second", loop_seconds > 0 ? particle_steps / loop_seconds : 0.0},
                  // Where the loop's time went: the rest is the multibody side and the outputs.
                  {"force_seconds", world.phase_seconds().forces - phases0.forces},
                  {"drift_seconds", world.phase_seconds().drift - phases0.drift},
                  {"finish_seconds", world.phase_seconds().finish - phases0.finish},
                  {"rebuild_seconds", world.rebuild_wall_seconds() - rebuild0},
                  {"neighbour_builds", world.state().neighbours.builds - builds0},
                  {"mesh_only_rebuilds", world.mesh_only_rebuilds() - mesh_rebuilds0},
                  {"carried_pair_rows", world.carried_pair_rows() - carried0}}},
      {"results", {{"kinetic_energy_J", st.kinetic_energy}, {"rms_speed_m_s", st.rms_speed},
                   {"max_speed_m_s", st.max_speed}, {"contacts", st.contacts}, {"wall_contacts", st.wall_contacts},
                   {"neighbour_builds", world.state().neighbours.builds}, {"frozen_grains", st.frozen_grains}}},
      {"outputs", {{"series", series_path}, {"particles", pvd_path}, {"checkpoint", ckpt}}}};
  if (!restarted) summary["bed"] = bed_report_json(bed);
  if (cosim) {
    try {
      summary[cosim->name()] = cosim->summary(series_path);
    } catch (const Error& e) {
      summary[cosim->name()] = {{"error", e.what()}};
    }
  }
  if (!end_reason.empty()) summary["end_reason"] = end_reason;
  if (!failure.empty()) {
    summary["error"] = failure;
    summary["last_good_checkpoint_time_s"] = last_good_checkpoint;
  }
  add_body_load_summary(summary, series_path, setup.model.mesh_bodies, setup.steady);
  summary["bed_surface_z_m"] = bed_surface_z;
  if (summary["results"].contains("bodies")) {
    // RFT beside each prescribed body (vehicle parts get theirs in the vehicle summary).
    for (const MeshBodySpec& b : setup.model.mesh_bodies) {
      auto& entry = summary["results"]["bodies"][b.name];
      if (entry.is_object() && !b.coupled) entry["rft"] = rft_beside_body(setup, b, bed_surface_z);
    }
  }
  write_json_atomic((out / "summary.json").string(), summary);
  if (!failure.empty()) {
    throw Error(fmt::format("{}\nthe last good checkpoint ({}) is at t = {:.6g} s; outputs up to the failure are in {}",
                            failure, ckpt, last_good_checkpoint, out.string()));
  }
  return summary;
}

}  // namespace helica
