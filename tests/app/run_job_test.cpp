// The run job end to end on a small screw stand: the series columns of a mesh body, and the time
// series a checkpoint carries so that a restart continues the run without reading series.csv.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <cmath>
#include <iterator>
#include <string>

#include "app/run_job.hpp"
#include "app/series_record.hpp"
#include "core/error.hpp"
#include "dem/checkpoint.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

// A small screw stand: 740 grains of 2 mm, a screw half buried and spinning, 3 ms of run.
std::string stand_config() {
  return R"([medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.002
[container]
type = "box"
max = [0.03, 0.02, 0.05]
material = "abs"
[bed]
fill_height = 0.01
settle_time_max = 0.03
settle_drag_rate = 30.0
file = "../bed.ckpt"
[simulation]
threads = 2
duration = 0.003
[output]
directory = "out"
series_interval = 0.0005
checkpoint_interval = 0.001
[[bodies]]
name = "screw"
slices = 3
[bodies.screw]
pitch = 0.01
outer_radius = 0.005
length = 0.02
[bodies.pose]
position = [0.005, 0.01, 0.012]
axis = [1, 0, 0]
[bodies.motion]
rpm = 60
)";
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

DemSetup stand_setup(const fs::path& dir, const std::string& name) {
  fs::create_directories(dir / name);
  std::ofstream(dir / name / "run.toml") << stand_config();
  return read_dem_setup(ConfigDocument::from_file((dir / name / "run.toml").string()));
}

TEST(RunJob, PlacesTheBodyInTheBedAndWritesItsColumns) {
  // A small screw half buried in a 740-grain bed: the run carves out the grains it would
  // overlap (else the first step would stop on an overlap of ~R*), spins it, and series.csv
  // gets its force/torque/power and slice columns.
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "app" / "mesh_run";
  fs::remove_all(dir);
  RunOptions opt;
  opt.quiet = true;
  const RunResult r = run_job(stand_setup(dir, "run"), opt);
  std::ifstream series(dir / "run" / "out" / "series.csv");
  std::string line, header;
  while (std::getline(series, line)) {
    if (!line.empty() && line[0] != '#') {
      header = line;
      break;
    }
  }
  for (const char* col : {"screw_fx_N", "screw_tz_Nm", "screw_axis_torque_Nm", "screw_power_W",
                          "screw_rolling_power_W", "screw_contacts", "screw_slice2_axial_N"}) {
    EXPECT_NE(header.find(col), std::string::npos) << col << " missing in: " << header;
    EXPECT_TRUE(r.series.has(col)) << col;
  }
}

TEST(RunJob, RestartContinuesTheTimeSeriesFromTheCheckpointNotFromSeriesCsv) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "app" / "restart_record";
  fs::remove_all(dir);
  RunOptions quiet;
  quiet.quiet = true;
  const RunResult whole = run_job(stand_setup(dir, "whole"), quiet);
  ASSERT_EQ(whole.status, RunStatus::completed);

  const DemSetup cut = stand_setup(dir, "cut");
  RunOptions first = quiet;
  first.stop_after = 0.0015;
  ASSERT_EQ(run_job(cut, first).status, RunStatus::stopped);
  // The file is an output, never an input: spoiling it must not change the continued run.
  std::ofstream(dir / "cut" / "out" / "series.csv") << "# not a series\njunk\n";
  RunOptions again = quiet;
  again.restart = true;
  const RunResult resumed = run_job(cut, again);
  ASSERT_EQ(resumed.status, RunStatus::completed);
  EXPECT_TRUE(resumed.restarted);
  // The same rows in memory and on disk as the uninterrupted run, and the same steady loads.
  EXPECT_EQ(resumed.series.rows, whole.series.rows);
  EXPECT_EQ(read_text(dir / "cut" / "out" / "series.csv"), read_text(dir / "whole" / "out" / "series.csv"));
  ASSERT_EQ(resumed.bodies.size(), 1u);
  ASSERT_EQ(whole.bodies.size(), 1u);
  EXPECT_EQ(resumed.bodies[0].thrust.mean, whole.bodies[0].thrust.mean);
  EXPECT_EQ(resumed.bodies[0].power.mean, whole.bodies[0].power.mean);
  EXPECT_EQ(resumed.bodies[0].slice_mean_axial, whole.bodies[0].slice_mean_axial);
  // The checkpoint holds the record: every row up to its time.
  const CheckpointData cp = load_checkpoint((dir / "cut" / "out" / "checkpoint.ckpt").string());
  const SeriesRecord saved = SeriesRecord::deserialize(cp.job_state);
  EXPECT_EQ(saved.columns, whole.series.columns);
  EXPECT_EQ(saved.rows, whole.series.rows);
}

TEST(RunJob, ACheckpointWithoutTheRunsTimeSeriesIsRefusedForARestart) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "app" / "restart_bed_file";
  fs::remove_all(dir);
  RunOptions quiet;
  quiet.quiet = true;
  const DemSetup setup = stand_setup(dir, "run");
  run_job(setup, quiet);
  // A bed file copied over the run's checkpoint (a bed holds grains, not a run's record).
  fs::copy_file(setup.bed.file, dir / "run" / "out" / "checkpoint.ckpt", fs::copy_options::overwrite_existing);
  RunOptions again = quiet;
  again.restart = true;
  try {
    run_job(setup, again);
    ADD_FAILURE() << "restarted from a bed file";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("checkpoint.ckpt: this is a settled bed's checkpoint, not a run's"), std::string::npos)
        << what;
  }
  // A run checkpoint without its record (saved by a Helica before checkpoints held one).
  CheckpointData cp = load_checkpoint(setup.bed.file);
  nlohmann::json meta = nlohmann::json::parse(cp.metadata_json);
  meta["kind"] = "run";
  cp.metadata_json = meta.dump();
  save_checkpoint((dir / "run" / "out" / "checkpoint.ckpt").string(), cp);
  try {
    run_job(setup, again);
    ADD_FAILURE() << "restarted from a checkpoint without the run's record";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no time series"), std::string::npos) << e.what();
  }
}

TEST(RunJob, ACheckpointEndTimeBeyondTheStepBoundOrNotANumberIsRefused) {
  // An end time of 1e30 s completed with 0 steps: the step count overflowed.
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "app" / "restart_end_time";
  fs::remove_all(dir);
  RunOptions quiet;
  quiet.quiet = true;
  const DemSetup setup = stand_setup(dir, "run");
  run_job(setup, quiet);
  const std::string ckpt = (dir / "run" / "out" / "checkpoint.ckpt").string();
  const CheckpointData written = load_checkpoint(ckpt);
  RunOptions again = quiet;
  again.restart = true;
  for (const auto& [end, message] : {std::pair<nlohmann::json, std::string>{1e30, "more than the 1e+12 one run may take"},
                                     {"soon", "holds no finite end time"}}) {
    CheckpointData cp = written;
    nlohmann::json meta = nlohmann::json::parse(cp.metadata_json);
    meta["t_end"] = end;
    cp.metadata_json = meta.dump();
    save_checkpoint(ckpt, cp);
    try {
      run_job(setup, again);
      ADD_FAILURE() << "restarted to t_end = " << end.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("checkpoint.ckpt"), std::string::npos) << e.what();
    }
  }
}

TEST(RunJob, AConfigThatExtendsABaseRunsAsTheMergedConfig) {
  // The stand as a base in its own folder, and a config beside the run that extends it with a
  // shorter run, a faster screw and its own output; the base's relative bed file stays the base's.
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "app" / "extends_run";
  fs::remove_all(dir);
  fs::create_directories(dir / "stand");
  std::ofstream(dir / "stand" / "base.toml") << stand_config();
  std::ofstream(dir / "short.toml") << "extends = \"stand/base.toml\"\n"
                                       "[simulation]\nduration = 0.002\n"
                                       "[output]\ndirectory = \"short_out\"\n";
  const ConfigDocument doc = ConfigDocument::from_file((dir / "short.toml").string());
  const DemSetup setup = read_dem_setup(doc);
  EXPECT_EQ(setup.output.directory, (dir / "short_out").string());
  EXPECT_EQ(setup.bed.file, (dir / "bed.ckpt").string());  // "../bed.ckpt" from stand/
  EXPECT_EQ(setup.model.mesh_bodies.size(), 1u);             // the base's [[bodies]]
  RunOptions quiet;
  quiet.quiet = true;
  const RunResult r = run_job(setup, quiet);
  ASSERT_EQ(r.status, RunStatus::completed);
  EXPECT_NEAR(r.end_time - r.start_time, 0.002, setup.model.settings.time_step);  // whole steps
  EXPECT_TRUE(fs::exists(dir / "short_out" / "summary.json"));
  EXPECT_NE(r.config_hash, ConfigDocument::from_file((dir / "stand" / "base.toml").string()).content_hash());
}

TEST(SeriesRecord, RoundTripsThroughBytesAndRefusesOtherBytes) {
  SeriesRecord r{{"time_s", "a_N"}, {{0.0, 1.5}, {1e-3, -2.25}, {2e-3, std::nan("")}}};
  const SeriesRecord back = SeriesRecord::deserialize(r.serialize());
  EXPECT_EQ(back.columns, r.columns);
  ASSERT_EQ(back.rows.size(), 3u);
  EXPECT_EQ(back.rows[1], r.rows[1]);
  EXPECT_TRUE(std::isnan(back.rows[2][1]));
  EXPECT_EQ(r.column("a_N")[1], -2.25);
  EXPECT_THROW(r.column("b_N"), Error);
  const std::string bytes = r.serialize();
  EXPECT_THROW(SeriesRecord::deserialize(bytes.substr(0, bytes.size() - 3)), Error);
  EXPECT_THROW(SeriesRecord::deserialize(""), Error);
  EXPECT_THROW(SeriesRecord::deserialize(std::string(64, 'x')), Error);
}

}  // namespace
}  // namespace helica
