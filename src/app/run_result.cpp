#include "app/run_result.hpp"

#include <filesystem>

#include "analysis/steady_json.hpp"
#include "app/bed_job.hpp"
#include "io/summary.hpp"

namespace helica {

const char* run_status_name(RunStatus s) {
  switch (s) {
    case RunStatus::completed: return "completed";
    case RunStatus::stopped: return "stopped";
    case RunStatus::interrupted: return "interrupted";
    case RunStatus::failed: return "failed";
  }
  return "?";
}

const BodyLoadSummary* RunResult::body(const std::string& name) const {
  for (const BodyLoadSummary& b : bodies) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

nlohmann::json run_summary_json(const RunResult& r) {
  const RunTiming& t = r.timing;
  const DemStats& st = r.final_stats;
  nlohmann::json summary{
      {"job", "run"},
      {"config", r.config_path},
      {"config_hash", r.config_hash},
      {"restarted", r.restarted},
      {"status", run_status_name(r.status)},
      {"threads", r.threads},
      {"time_step", time_step_json(r.time_step)},
      {"counts", {{"grains", r.grains}, {"spheres", r.spheres}, {"walls", r.walls}}},
      {"time", {{"start_s", r.start_time}, {"end_s", r.end_time}, {"target_end_s", r.target_end_time}, {"steps", r.steps}}},
      {"timing", {{"wall_seconds", t.wall_seconds}, {"loop_seconds", t.loop_seconds},
                  {"steps_per_second", t.steps_per_second},
                  {"particle_steps_per_second", t.particle_steps_per_second},
                  // Where the loop's time went: the rest is the multibody side and the outputs.
                  {"force_seconds", t.force_seconds},
                  {"drift_seconds", t.drift_seconds},
                  {"finish_seconds", t.finish_seconds},
                  {"rebuild_seconds", t.rebuild_seconds},
                  {"neighbour_builds", t.neighbour_builds},
                  {"mesh_only_rebuilds", t.mesh_only_rebuilds},
                  {"carried_pair_rows", t.carried_pair_rows}}},
      {"results", {{"kinetic_energy_J", st.kinetic_energy}, {"rms_speed_m_s", st.rms_speed},
                   {"max_speed_m_s", st.max_speed}, {"contacts", st.contacts}, {"wall_contacts", st.wall_contacts},
                   {"neighbour_builds", r.neighbour_builds}, {"frozen_grains", st.frozen_grains}}},
      {"outputs", {{"series", r.series_path}, {"particles", r.particles_path}, {"checkpoint", r.checkpoint_path}}}};
  if (r.bed) summary["bed"] = bed_report_json(*r.bed);
  if (r.has_vehicle) {
    summary["vehicle"] = r.vehicle ? vehicle_result_json(*r.vehicle) : nlohmann::json{{"error", r.vehicle_error}};
  }
  if (!r.end_reason.empty()) summary["end_reason"] = r.end_reason;
  if (r.status == RunStatus::failed) {
    summary["error"] = r.error;
    summary["last_good_checkpoint_time_s"] = r.last_good_checkpoint_time;
  }
  if (r.has_bodies) {
    summary["results"]["steady_analysis"] = steady_options_json(r.steady_analysis);
    if (r.bodies_error.empty()) {
      nlohmann::json all = nlohmann::json::object();
      for (const BodyLoadSummary& b : r.bodies) all[b.name] = body_load_summary_json(b);
      summary["results"]["bodies"] = all;
    } else {
      summary["results"]["bodies_error"] = r.bodies_error;
    }
  }
  summary["bed_surface_z_m"] = r.bed_surface_z;
  return summary;
}

void write_run_summary(const RunResult& r) {
  write_json_atomic((std::filesystem::path(r.output_directory) / "summary.json").string(), run_summary_json(r));
}

}  // namespace helica
