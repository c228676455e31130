// Reusing a settled bed file (app/run_job.hpp prepare_bed): identical inputs reuse it; a changed
// medium, container or gravity is refused naming the file, the inputs that differ and
// --rebuild-bed; bodies, speeds, threads and output do not enter; a bed file from before the
// check (no stored inputs) is reused with a warning.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.hpp"
#include "dem/checkpoint.hpp"
#include "app/run_job.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

// About 50 glass beads of 2 mm in a 12 x 12 mm box, settled with drag in a few hundredths of a
// second. `extra` goes at the end (more tables).
std::string bed_config(const std::string& diameter = "0.002", const std::string& box_max = "[0.012, 0.012, 0.03]",
                       const std::string& gravity = "earth", const std::string& threads = "1",
                       const std::string& extra = "") {
  return R"([environment]
gravity = ")" + gravity + R"("
[medium]
material = "glass_beads"
shape = "sphere"
diameter = )" + diameter + R"(
[container]
type = "box"
max = )" + box_max + R"(
material = "abs"
[bed]
fill_height = 0.004
settle_time_max = 0.03
settle_drag_rate = 30.0
seed = 3
file = "bed.ckpt"
[simulation]
threads = )" + threads + R"(
duration = 0.001
[output]
directory = "out"
)" + extra;
}

struct BedDir {
  fs::path dir;
  explicit BedDir(const std::string& name) : dir(fs::path(HELICA_BINARY_DIR) / "test_scratch" / "dem" / name) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  // Each config is its own file (its hash is its text) in the one folder, so all share bed.ckpt.
  DemSetup setup(const std::string& file, const std::string& text) const {
    std::ofstream((dir / file).string()) << text;
    return read_dem_setup(ConfigDocument::from_file((dir / file).string()));
  }
  std::string bed_file() const { return (dir / "bed.ckpt").string(); }
};

std::string refusal(const DemSetup& s) {
  DemWorld w(s.model);
  try {
    prepare_bed(w, s, false, true);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(BedReuse, IdenticalInputsReuseTheFileAndItStoresThem) {
  const BedDir d("bed_reuse_same");
  const DemSetup s = d.setup("a.toml", bed_config());
  DemWorld built(s.model);
  const BedReport first = prepare_bed(built, s, false, true);
  ASSERT_TRUE(fs::exists(d.bed_file()));
  EXPECT_GT(first.steps, 0);
  EXPECT_FALSE(first.reused);
  EXPECT_GT(first.grains, 10u);
  const CheckpointData cp = load_checkpoint(d.bed_file());
  const nlohmann::json meta = nlohmann::json::parse(cp.metadata_json);
  ASSERT_TRUE(meta.contains("bed_inputs"));
  EXPECT_EQ(meta["bed_inputs"], bed_inputs_json(s));
  EXPECT_EQ(meta.value("bed_inputs_hash", ""), bed_inputs_hash(bed_inputs_json(s)));
  const auto stamp = fs::last_write_time(d.bed_file());

  // The same inputs from another config file (other hash), another thread count and output
  // folder: reused (the file untouched, the same grains), without a warning; the report says
  // how the file's bed was settled, as the first report did.
  const DemSetup again = d.setup("b.toml", bed_config("0.002", "[0.012, 0.012, 0.03]", "earth", "2"));
  EXPECT_NE(again.config_hash, s.config_hash);
  DemWorld reused(again.model);
  testing::internal::CaptureStderr();
  const BedReport second = prepare_bed(reused, again, false, true);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "");
  EXPECT_TRUE(second.reused);
  EXPECT_EQ(second.steps, first.steps);
  EXPECT_EQ(second.settle_time, first.settle_time);
  EXPECT_EQ(second.rms_speed, first.rms_speed);
  EXPECT_EQ(second.max_speed, first.max_speed);
  EXPECT_EQ(second.settle_speed, first.settle_speed);
  EXPECT_EQ(second.surface_mean, first.surface_mean);
  EXPECT_EQ(second.grains, first.grains);
  EXPECT_EQ(fs::last_write_time(d.bed_file()), stamp);
  EXPECT_EQ(serialize_state(reused.state()), serialize_state(built.state()));
}

TEST(BedReuse, ChangedMediumContainerOrGravityIsRefusedNamingFileAndInputs) {
  const BedDir d("bed_reuse_changed");
  const DemSetup s = d.setup("a.toml", bed_config());
  DemWorld built(s.model);
  prepare_bed(built, s, false, true);

  const std::string medium = refusal(d.setup("medium.toml", bed_config("0.0025")));
  EXPECT_NE(medium.find(d.bed_file()), std::string::npos) << medium;
  EXPECT_NE(medium.find("medium.components[0].nominal_size_m: 0.002 -> 0.0025"), std::string::npos) << medium;
  EXPECT_NE(medium.find("--rebuild-bed"), std::string::npos) << medium;
  EXPECT_NE(medium.find("delete the file"), std::string::npos) << medium;
  EXPECT_EQ(medium.find("container."), std::string::npos) << medium;  // only what changed

  const std::string box = refusal(d.setup("box.toml", bed_config("0.002", "[0.014, 0.012, 0.03]")));
  EXPECT_NE(box.find(d.bed_file()), std::string::npos) << box;
  EXPECT_NE(box.find("container.max_m: [0.012,0.012,0.03] -> [0.014,0.012,0.03]"), std::string::npos) << box;
  EXPECT_EQ(box.find("medium."), std::string::npos) << box;

  const std::string moon = refusal(d.setup("moon.toml", bed_config("0.002", "[0.012, 0.012, 0.03]", "moon")));
  EXPECT_NE(moon.find("simulation.gravity_m_s2"), std::string::npos) << moon;
  EXPECT_NE(moon.find("bed.settle_speed_m_s"), std::string::npos) << moon;  // follows sqrt(g d)

  // Cohesion changes how the grains settle: a cohesive config does not reuse a bed settled
  // without it.
  std::string cohesive = bed_config("0.002", "[0.012, 0.012, 0.03]", "earth", "1",
                                    "[interactions.glass_beads-glass_beads]\nrestitution = 0.9\nfriction = 0.16\n"
                                    "rolling_friction = 2.5e-5\ncohesion_energy_density = 1e4\n");
  cohesive.replace(cohesive.find("duration = 0.001"), 16, "duration = 0.001\ncohesion_model = \"sjkr\"");
  const std::string sticky = refusal(d.setup("sticky.toml", cohesive));
  EXPECT_NE(sticky.find("simulation.cohesion_model: (absent) -> \"sjkr\""), std::string::npos) << sticky;
  EXPECT_NE(sticky.find("cohesion_energy_density: (absent) -> 10000"), std::string::npos) << sticky;

  // Asking for a rebuild builds it from the new inputs, which are then reused.
  const DemSetup bigger = d.setup("box.toml", bed_config("0.002", "[0.014, 0.012, 0.03]"));
  DemWorld rebuilt(bigger.model);
  EXPECT_FALSE(prepare_bed(rebuilt, bigger, true, true).reused);
  DemWorld reused(bigger.model);
  EXPECT_TRUE(prepare_bed(reused, bigger, false, true).reused);
  EXPECT_NE(refusal(s).find("container.max_m"), std::string::npos);
}

TEST(BedReuse, BodiesAndTheirSpeedsDoNotEnterTheBedInputs) {
  // A wheel of another material turning at 30 or 90 rpm: the bed inputs are those of the
  // plain bed (run_dem makes and reuses the bed without the bodies, as the sweep and study do).
  const BedDir d("bed_reuse_bodies");
  const auto with_wheel = [](const std::string& rpm) {
    return bed_config("0.002", "[0.012, 0.012, 0.03]", "earth", "1", R"([materials.steel]
density = 7800
youngs_modulus = 2e8
poisson_ratio = 0.3
[interactions.glass_beads-steel]
restitution = 0.5
friction = 0.4
rolling_friction = 0.0
[[bodies]]
name = "wheel"
material = "steel"
[bodies.wheel]
diameter = 0.008
width = 0.004
[bodies.pose]
position = [0.006, 0.006, 0.012]
[bodies.motion]
rpm = )" + rpm + "\n");
  };
  const DemSetup plain = d.setup("plain.toml", bed_config());
  DemSetup slow = d.setup("slow.toml", with_wheel("30")), fast = d.setup("fast.toml", with_wheel("90"));
  EXPECT_GT(slow.model.materials.size(), plain.model.materials.size());  // steel is in the model
  EXPECT_EQ(bed_inputs_json(slow), bed_inputs_json(plain));
  EXPECT_EQ(bed_inputs_json(fast), bed_inputs_json(plain));
  slow.model.mesh_bodies.clear();
  fast.model.mesh_bodies.clear();
  DemWorld w1(slow.model), w2(fast.model);
  EXPECT_FALSE(prepare_bed(w1, slow, false, true).reused);
  EXPECT_TRUE(prepare_bed(w2, fast, false, true).reused);
}

TEST(BedReuse, BedFileWithoutStoredInputsIsReusedWithAWarning) {
  const BedDir d("bed_reuse_old");
  const DemSetup s = d.setup("a.toml", bed_config());
  DemWorld built(s.model);
  prepare_bed(built, s, false, true);
  // Strip the stored inputs, as a bed file saved before the check has none.
  CheckpointData cp = load_checkpoint(d.bed_file());
  nlohmann::json meta = nlohmann::json::parse(cp.metadata_json);
  meta.erase("bed_inputs");
  meta.erase("bed_inputs_hash");
  cp.metadata_json = meta.dump();
  save_checkpoint(d.bed_file(), cp);
  // Even a changed medium cannot be told from it: reused, with the warning naming the file.
  const DemSetup changed = d.setup("b.toml", bed_config("0.0025"));
  DemWorld w(changed.model);
  testing::internal::CaptureStderr();
  const BedReport rep = prepare_bed(w, changed, false, true);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(rep.reused);
  EXPECT_NE(err.find("warning"), std::string::npos) << err;
  EXPECT_NE(err.find(d.bed_file()), std::string::npos) << err;
  EXPECT_NE(err.find("cannot be checked"), std::string::npos) << err;
  EXPECT_NE(err.find("--rebuild-bed"), std::string::npos) << err;
}

TEST(BedReuse, DifferencesListEveryChangedLeafAndAreCapped) {
  const nlohmann::json a = {{"x", 1}, {"v", {1, 2}}, {"o", {{"p", "q"}, {"gone", true}}}};
  const nlohmann::json b = {{"x", 1}, {"v", {1, 3}}, {"o", {{"p", "r"}, {"new", 2}}}};
  const auto diff = bed_inputs_differences(a, b);
  ASSERT_EQ(diff.size(), 4u);
  EXPECT_EQ(diff[0], "o.gone: true -> (absent)");
  EXPECT_EQ(diff[1], "o.p: \"q\" -> \"r\"");
  EXPECT_EQ(diff[2], "o.new: (absent) -> 2");
  EXPECT_EQ(diff[3], "v: [1,2] -> [1,3]");
  EXPECT_TRUE(bed_inputs_differences(a, a).empty());
  const auto capped = bed_inputs_differences(a, b, 2);
  ASSERT_EQ(capped.size(), 3u);
  EXPECT_EQ(capped[2], "... and 2 more");
}

// A run's checkpoint named as the bed file (the same format, other contents: a run's grains
// mid-drive, with its bodies carved in) is refused, saying what the file is, rather than reused.
TEST(BedReuse, ARunCheckpointGivenAsTheBedFileIsRefused) {
  const BedDir d("bed_reuse_run_checkpoint");
  const DemSetup s = d.setup("a.toml", bed_config());
  DemWorld built(s.model);
  prepare_bed(built, s, false, true);
  CheckpointData cp = load_checkpoint(d.bed_file());
  nlohmann::json meta = nlohmann::json::parse(cp.metadata_json);
  meta["kind"] = "run";
  cp.metadata_json = meta.dump();
  save_checkpoint(d.bed_file(), cp);
  const std::string why = refusal(s);
  EXPECT_NE(why.find(d.bed_file() + ": this is a run checkpoint, not a settled bed"), std::string::npos) << why;
}

}  // namespace
}  // namespace helica
