#include "app/bed_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/steady_json.hpp"
#include "app/rank_agreement.hpp"
#include "core/error.hpp"
#include "core/wall_clock.hpp"
#include "dem/checkpoint.hpp"
#include "domain/bed_settler.hpp"
#include "io/file_lock.hpp"
#include "io/hash.hpp"
#include "io/summary.hpp"
#include "io/vtk.hpp"

namespace helica {

namespace fs = std::filesystem;

namespace {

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

std::vector<std::string> material_names(const DemModel& m) {
  std::vector<std::string> out;
  for (const auto& mat : m.materials) out.push_back(mat.name);
  return out;
}

void write_particles(const std::string& path, const DemWorld& world) { write_particles(path, world.state()); }

void write_particles(const std::string& path, const DemState& s) {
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

nlohmann::json bed_report_json(const BedReport& r) {
  return {{"grains", r.grains},
          {"solid_fraction", r.solid_fraction},
          {"bulk_density_kg_m3", r.bulk_density},
          {"surface_height_m", r.surface_mean},
          {"surface_roughness_m", r.surface_roughness},
          {"surface_columns", r.surface_columns},
          {"settled", r.settled},
          {"reused", r.reused},
          {"settle_criterion", fmt::format("rms speed < {:.4g} m/s and max speed < {:.4g} m/s", r.settle_speed,
                                           10 * r.settle_speed)},
          {"settle_speed_m_s", r.settle_speed},
          {"final_rms_speed_m_s", r.rms_speed},
          {"final_max_speed_m_s", r.max_speed},
          {"settle_time_s", r.settle_time},
          {"steps", r.steps},
          {"wall_seconds", r.wall_seconds}};
}

BedReport bed_report_from_json(const nlohmann::json& j) {
  BedReport r;
  r.grains = j.at("grains").get<std::size_t>();
  r.solid_fraction = json_number(j, "solid_fraction");
  r.bulk_density = json_number(j, "bulk_density_kg_m3");
  r.surface_mean = json_number(j, "surface_height_m");
  r.surface_roughness = json_number(j, "surface_roughness_m");
  r.surface_columns = j.at("surface_columns").get<std::size_t>();
  r.settled = j.at("settled").get<bool>();
  r.reused = j.value("reused", false);
  if (j.contains("settle_speed_m_s")) {
    r.settle_speed = json_number(j, "settle_speed_m_s");
  } else {
    // A record holding the criterion only as text (older bed files): its first number,
    // to the 4 digits the text gives.
    const std::string c = j.at("settle_criterion").get<std::string>();
    const auto at = c.find('<');
    r.settle_speed = at == std::string::npos ? std::nan("") : std::strtod(c.c_str() + at + 1, nullptr);
  }
  r.rms_speed = json_number(j, "final_rms_speed_m_s");
  r.max_speed = json_number(j, "final_max_speed_m_s");
  r.settle_time = json_number(j, "settle_time_s");
  r.steps = j.at("steps").get<std::int64_t>();
  r.wall_seconds = json_number(j, "wall_seconds");
  return r;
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
                               std::string* coupling_state, std::string* job_state) {
  CheckpointData cp = load_checkpoint(path);
  if (coupling_state) *coupling_state = cp.coupling_state;
  if (job_state) *job_state = cp.job_state;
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
        // Only when given, so that the beds settled before cohesion existed keep their inputs.
        if (in.cohesion_energy_density > 0) interactions[key]["cohesion_energy_density"] = in.cohesion_energy_density;
      } else if (!m.pair_table.empty()) {  // a hand-made model without a library: the pair table
        const PairParams& p = m.pair(used[gi], j);
        interactions[key] = {{"e_star_Pa", p.e_star},
                             {"g_star_Pa", p.g_star},
                             {"damping_factor", p.damping_factor},
                             {"friction", p.friction},
                             {"rolling_friction", p.rolling_friction}};
        if (p.cohesion_energy_density > 0) interactions[key]["cohesion_energy_density"] = p.cohesion_energy_density;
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
  nlohmann::json simulation{{"gravity_m_s2", vec_json(m.settings.gravity)},
                            {"time_step_s", m.settings.time_step},
                            {"rolling_model", rolling_model_name(m.settings.rolling)}};
  if (m.settings.cohesion != CohesionModel::none) simulation["cohesion_model"] = cohesion_model_name(m.settings.cohesion);
  return {{"simulation", simulation},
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

namespace {

// The bed file read into `world` and checked against the setup's inputs (prepare_bed's reuse).
BedReport load_bed(DemWorld& world, const DemSetup& setup, bool quiet, bool root) {
  nlohmann::json meta;
  DemWorld loaded = [&] {
    try {
      return world_from_checkpoint(setup, setup.bed.file, &meta);
    } catch (const Error& e) {
      throw Error(fmt::format("{}\n(the bed file cannot be reused: run with --rebuild-bed, or delete it)", e.what()));
    }
  }();
  if (const std::string kind = meta.value("kind", ""); kind != "bed" && !kind.empty()) {
    throw Error(fmt::format("{}: this is a {} checkpoint, not a settled bed (its metadata says kind = \"{}\"): "
                            "give [bed] file a bed that `helica bed` or a first run made, or delete the path to "
                            "build one there",
                            setup.bed.file, kind, kind));
  }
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
  } else if (root) {
    std::fprintf(stderr,
                 "helica: warning: %s was saved before bed files recorded their inputs, so it cannot be checked "
                 "against %s; reusing it as it is. If the medium, materials, container, [bed], gravity or time "
                 "step changed since, run with --rebuild-bed\n",
                 setup.bed.file.c_str(), setup.config_path.c_str());
  }
  world = std::move(loaded);
  BedReport rep = measure_bed(world, setup.container, setup.medium.mean_size, setup.bed.seed);
  rep.settled = meta.value("settled", false);
  rep.reused = true;
  // How the bed was settled is the bed's own record, whichever process settled it; the wall
  // time stays this run's (none spent settling).
  // (A file whose record lacks a figure reports the settling as unknown: zero steps.)
  if (meta.contains("report")) {
    try {
      const BedReport stored = bed_report_from_json(meta["report"]);
      rep.settle_time = stored.settle_time;
      rep.steps = stored.steps;
      rep.rms_speed = stored.rms_speed;
      rep.max_speed = stored.max_speed;
      rep.settle_speed = stored.settle_speed;
    } catch (const nlohmann::json::exception&) {
    }
  }
  if (!quiet) {
    std::fprintf(stderr, "bed: reusing %s (%zu grains, surface z = %.4g m)\n", setup.bed.file.c_str(), rep.grains,
                 rep.surface_mean);
  }
  return rep;
}

}  // namespace

BedReport prepare_bed(DemWorld& world, const DemSetup& setup, bool rebuild, bool quiet, const Ranks* ranks) {
  if (ranks && ranks->size() < 2) ranks = nullptr;
  const bool root = !ranks || ranks->root();
  quiet = quiet || !root;
  // Processes of one study or sweep may need the same bed at once: one builds it, the others
  // wait here and then reuse it. Over ranks the first holds the lock for all (the others would
  // wait on it beside it), and says whether the file is there to reuse.
  std::optional<FileLock> lock;
  agreed(ranks, true, [&] { lock.emplace(setup.bed.file); });
  bool reuse = root && !rebuild && fs::exists(setup.bed.file);
  if (ranks) reuse = ranks->any(reuse);
  if (reuse && ranks) {
    // Rank 0 alone reads the bed (a run's ranks take their shares from it), and every rank
    // learns its report.
    std::string report;
    agreed(ranks, true, [&] { report = bed_report_json(load_bed(world, setup, quiet, true)).dump(); });
    ranks->broadcast(report);
    return bed_report_from_json(nlohmann::json::parse(report));
  }
  if (reuse) return load_bed(world, setup, quiet, root);
  if (!quiet) std::fprintf(stderr, "bed: building %s\n", setup.bed.file.c_str());
  // progress_interval = 0 means no progress lines (docs/dem.md), not one line per step.
  ProgressLine progress(setup.output.progress_interval > 0 ? setup.output.progress_interval : 1e300);
  // Over ranks each settling phase is one system divided among them.
  std::optional<DistributedBedSettler> on_ranks;
  if (ranks) on_ranks.emplace(*ranks);
  BedReport rep = build_bed(world, setup, [&](const SettleProgress& p) {
    if (quiet) return;
    progress.set_particles(static_cast<long long>(world.state().body_count()));
    // Each phase settles until the grains rest (settle_time_max bounds a phase, not the whole).
    if (progress.update(p.time, p.step, -1.0)) {
      std::fprintf(stderr, "  settling: rms speed %.3g m/s, max %.3g m/s (at rest below %.3g)\n", p.rms_speed,
                   p.max_speed, setup.bed.settle_speed);
    }
  }, on_ranks ? &*on_ranks : nullptr);
  const nlohmann::json inputs = bed_inputs_json(setup);
  const std::string metadata = nlohmann::json{{"kind", "bed"},
                                              {"config", setup.config_path},
                                              {"config_hash", setup.config_hash},
                                              {"settled", rep.settled},
                                              {"report", bed_report_json(rep)},
                                              {"bed_inputs", inputs},
                                              {"bed_inputs_hash", bed_inputs_hash(inputs)}}
                                   .dump();
  agreed(ranks, true, [&] {
    save_checkpoint(setup.bed.file, world.state(), world.model().shapes, material_names(world.model()), metadata, "");
  });
  return rep;
}

BedJobResult bed_job(const DemSetup& setup, const RunOptions& options) {
  DemSetup local = setup;
  if (options.threads_override > 0) local.model.settings.threads = options.threads_override;
  // The bed is made without the mesh bodies, as a run makes it (they are carved in later).
  local.model.mesh_bodies.clear();
  DemWorld world(local.model);
  const auto t0 = std::chrono::steady_clock::now();
  BedJobResult r;
  const Ranks* ranks = options.ranks && options.ranks->size() > 1 ? options.ranks : nullptr;
  r.bed = prepare_bed(world, local, true, options.quiet, ranks);
  r.ranks = ranks ? ranks->size() : 1;
  const fs::path dir = fs::path(local.bed.file).parent_path();
  r.config_path = local.config_path;
  r.config_hash = local.config_hash;
  r.bed_file = local.bed.file;
  r.threads = local.model.settings.threads;
  r.time_step = local.time_step;
  r.spheres = world.state().sphere_count();
  r.wall_seconds = seconds_since(t0);
  agreed(ranks, true, [&] {
    write_particles((dir / "bed.vtp").string(), world);
    write_json_atomic((dir / "bed_summary.json").string(), bed_job_json(r));
  });
  return r;
}

nlohmann::json bed_job_json(const BedJobResult& r) {
  return {{"job", "bed"},
          {"config", r.config_path},
          {"config_hash", r.config_hash},
          {"bed_file", r.bed_file},
          {"threads", r.threads},
          {"ranks", r.ranks},
          {"time_step", time_step_json(r.time_step)},
          {"bed", bed_report_json(r.bed)},
          {"spheres", r.spheres},
          {"wall_seconds", r.wall_seconds}};
}

}  // namespace helica
