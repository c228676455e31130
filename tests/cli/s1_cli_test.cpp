// The S1 thrust stand through the real `helica` commands on the CI-sized config
// (examples/s1/p4_ci.toml): a two-speed sweep writes its table, and a run with the screw
// stopped half way and restarted gives the same series and body loads as an uninterrupted one.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "core/types.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"
#include "io/csv.hpp"
#include "rft/analysis.hpp"
#include "rft/coefficients.hpp"
#include "rft/plates.hpp"
#include "rft/surface.hpp"

namespace helica::cli {
namespace {

namespace fs = std::filesystem;

int run_cli(std::vector<std::string> args) {
  CLI::App app;
  CommandSet commands;
  register_dem_commands(app, commands);
  std::vector<std::string> rev(args.rbegin(), args.rend());
  app.parse(rev);  // CLI11 takes the arguments reversed
  return commands.run_parsed();
}

// A fresh folder holding a copy of the CI config, so that its bed (file = "out/ci_bed.ckpt",
// relative to the config) and outputs stay in the build tree and tests do not share them.
std::string scratch_config(const std::string& name) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "cli_s1" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "p4_ci.toml";
  fs::copy_file(fs::path(HELICA_SOURCE_DIR) / "examples" / "s1" / "p4_ci.toml", cfg);
  return cfg.string();
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

TEST(S1Cli, ShortSweepWritesTheTableWithFiniteValues) {
  const std::string cfg = scratch_config("sweep");
  const fs::path out = fs::path(cfg).parent_path() / "sweep_out";
  ASSERT_EQ(run_cli({"sweep", cfg, "--rpm", "30,90", "--duration", "0.02", "--output", out.string(),
                     "--quiet"}),
            0);
  std::vector<std::string> columns;
  const auto rows = read_time_series((out / "sweep.csv").string(), &columns);
  EXPECT_EQ(columns, (std::vector<std::string>{"rpm", "thrust_N", "thrust_sd_N", "vertical_force_N",
                                               "torque_N_m", "power_W", "steady", "rft_thrust_N",
                                               "rft_vertical_N", "rft_torque_N_m", "rft_power_W"}));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], 30.0);
  EXPECT_EQ(rows[1][0], 90.0);
  for (const auto& r : rows) {
    for (double v : r) EXPECT_TRUE(std::isfinite(v));
    EXPECT_GE(r[2], 0.0);                     // a standard deviation
    EXPECT_TRUE(r[6] == 0.0 || r[6] == 1.0);  // the steady flag
    // Drive power is minus the grains' axis torque times the spin rate, sample by sample.
    const double omega = r[0] * 2 * kPi / 60;
    EXPECT_NEAR(r[5], -omega * r[4], 1e-9 * (std::abs(r[5]) + 1e-12));
  }
  // Both runs used the one bed of the config (built once, next to the config), each in its own
  // folder, and their summaries hold the loads the table was made from.
  const nlohmann::json sweep = read_json(out / "sweep.json");
  ASSERT_EQ(sweep["runs"].size(), 2u);
  EXPECT_EQ(sweep["failed_runs"].get<int>(), 0);
  EXPECT_TRUE(fs::exists(fs::path(cfg).parent_path() / "out" / "ci_bed.ckpt"));
  for (std::size_t i = 0; i < 2; ++i) {
    const fs::path folder = sweep["runs"][i]["folder"].get<std::string>();
    EXPECT_EQ(folder.filename().string(), i == 0 ? "rpm_30" : "rpm_90");
    EXPECT_FALSE(fs::exists(folder / "bed.ckpt"));
    const nlohmann::json summary = read_json(folder / "summary.json");
    const auto& body = summary["results"]["bodies"]["screw"];
    EXPECT_EQ(body["rpm"].get<double>(), rows[i][0]);
    EXPECT_EQ(body["thrust"]["mean_N"].get<double>(), rows[i][1]);
    EXPECT_EQ(body["slices"]["mean_axial_N"].size(), 5u);
  }
  // RFT beside the runs: quasi-static, so the same loads at 30 and 90 rpm and a power that
  // scales with the speed, and equal to the RFT module's own roll sweep of the screw at the
  // pose the run placed it in (its axis point from the summary, the bed's surface height).
  for (std::size_t c = 7; c <= 9; ++c) EXPECT_NEAR(rows[1][c], rows[0][c], 1e-9 * std::abs(rows[0][c]));
  EXPECT_NEAR(rows[1][10], 3.0 * rows[0][10], 1e-9 * std::abs(rows[1][10]));
  EXPECT_GT(rows[0][10], 0.0);  // the medium resists the spin
  {
    const DemSetup setup = read_dem_setup(ConfigDocument::from_file(cfg));
    const MeshBodySpec& body = setup.model.mesh_bodies.at(0);
    const nlohmann::json summary = read_json(fs::path(sweep["runs"][0]["folder"].get<std::string>()) / "summary.json");
    const auto& placed = summary["results"]["bodies"]["screw"]["axis_point_m"];
    const Vec3 axis_point(placed[0].get<double>(), placed[1].get<double>(), placed[2].get<double>());
    ASSERT_TRUE((body.initial_pose.position - body.motion.axis_point).isZero(1e-15));  // origin on the axis
    const RftBody plates(*body.mesh);
    ScrewSweepInput in;
    in.full_body = &plates;
    in.pose = body.initial_pose;
    in.pose.position = axis_point;
    in.motion.axis = body.motion.axis_world.normalized();
    in.motion.omega = 30 * 2 * kPi / 60;
    in.surface = FreeSurface::plane(summary["bed_surface_z_m"].get<double>());
    in.settings.coefficients = li2013_generic();
    in.settings.medium = "glass_beads";
    in.settings.zeta = *rft_zeta_preset("glass_beads");  // Earth gravity
    in.roll_steps = 24;
    const AxisLoad ref = screw_roll_sweep(in).full_mean;
    ASSERT_GT(std::abs(ref.axial_force), 1e-3) << "the screw must be loaded for the check to mean anything";
    EXPECT_NEAR(rows[0][7], ref.axial_force, 1e-9 * ref.force.norm());
    EXPECT_NEAR(rows[0][8], ref.force.z(), 1e-9 * ref.force.norm());
    EXPECT_NEAR(rows[0][9], ref.axial_torque, 1e-9 * std::abs(ref.axial_torque));
    EXPECT_NEAR(rows[0][10], ref.spin_power, 1e-9 * std::abs(ref.spin_power));
    // The body summary names what it was computed from.
    const auto& rft = summary["results"]["bodies"]["screw"]["rft"];
    EXPECT_EQ(rft["status"], "ok");
    EXPECT_EQ(rft["medium"], "glass_beads");
  }
  // Speeds come from --rpm or [sweep]; a repeated one is refused (the runs would share a folder).
  EXPECT_THROW(run_cli({"sweep", cfg, "--rpm", "30,30", "--output", out.string(), "--quiet"}),
               Error);
}

TEST(S1Cli, StopAndRestartWithTheScrewContinuesBitIdentically) {
  const std::string cfg = scratch_config("restart");
  const fs::path dir = fs::path(cfg).parent_path();
  const fs::path whole = dir / "whole", parts = dir / "parts";
  ASSERT_EQ(run_cli({"bed", cfg, "--quiet"}), 0);
  ASSERT_EQ(run_cli({"run", cfg, "--duration", "0.03", "--output", whole.string(), "--quiet"}), 0);
  // Stopped at 0.013 s: neither a multiple of the series nor of the checkpoint interval, so
  // the restart must keep the output cadence of the uninterrupted run.
  ASSERT_EQ(run_cli({"run", cfg, "--duration", "0.03", "--stop-after", "0.013", "--output",
                     parts.string(), "--quiet"}),
            0);
  EXPECT_EQ(read_json(parts / "summary.json")["status"], "stopped");
  ASSERT_EQ(run_cli({"run", cfg, "--restart", "--output", parts.string(), "--quiet"}), 0);
  const std::string a = read_text(whole / "series.csv"), b = read_text(parts / "series.csv");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_NE(a.find("screw_slice4_axial_N"), std::string::npos);
  EXPECT_TRUE(a == b) << "series.csv differs after the restart";
  const nlohmann::json ja = read_json(whole / "summary.json"),
                       jb = read_json(parts / "summary.json");
  EXPECT_EQ(jb["status"], "completed");
  EXPECT_TRUE(jb["restarted"].get<bool>());
  EXPECT_EQ(ja["results"]["bodies"], jb["results"]["bodies"]);
  EXPECT_EQ(ja["time"]["end_s"], jb["time"]["end_s"]);
}

}  // namespace
}  // namespace helica::cli
