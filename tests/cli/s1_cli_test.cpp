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
#include "io/csv.hpp"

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
                                               "torque_N_m", "power_W", "steady"}));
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
