// `helica study` through the real command line: the plan of the example study config
// (examples/mbd/s2_p6_study_reduced.toml: Earth 30/75 rpm, lunar speeds and times scaled, one
// bed per gravity) without running it, a misspelled gravity on the command line, and the
// cluster options (--slurm scripts, --point and --merge refusals) on the tiny reference study.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "core/error.hpp"

namespace helica::cli {
namespace {

int run_cli(std::vector<std::string> args) {
  CLI::App app;
  CommandSet commands;
  register_study_commands(app, commands);
  std::vector<std::string> rev(args.rbegin(), args.rend());
  app.parse(rev);  // CLI11 takes the arguments reversed
  return commands.run_parsed();
}

const std::string kExample = std::string(HELICA_SOURCE_DIR) + "/examples/mbd/s2_p6_study_reduced.toml";

TEST(StudyCli, DryRunOfTheExamplePrintsTheScaledLunarRunsAndTheirBed) {
  testing::internal::CaptureStdout();
  const int rc = run_cli({"study", kExample, "--dry-run"});
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("law HGSL"), std::string::npos) << out;  // twin screws
  EXPECT_NE(out.find("bed_moon.ckpt"), std::string::npos) << out;
  // Earth 30 and 75 rpm become 12.19 and 30.48 rpm on the Moon, for 0.6 x 2.461 s.
  EXPECT_NE(out.find("12.19"), std::string::npos) << out;
  EXPECT_NE(out.find("30.48"), std::string::npos) << out;
  EXPECT_NE(out.find("1.476"), std::string::npos) << out;
  EXPECT_NE(out.find("moon/rpm_12.1911"), std::string::npos) << out;
}

TEST(StudyCli, UnknownGravityOnTheCommandLineIsRefusedWithAHint) {
  try {
    run_cli({"study", kExample, "--dry-run", "--gravity", "earth,mon"});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--gravity: unknown gravity preset 'mon', did you mean 'moon'?"),
              std::string::npos)
        << e.what();
  }
}

namespace fs = std::filesystem;

// The tiny reference study (Earth and Moon, 2 speeds: 4 runs) copied into a scratch folder.
std::string tiny_study_config(const std::string& name) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "study_cli" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "tiny.toml";
  fs::copy_file(fs::path(HELICA_SOURCE_DIR) / "tests/reference/tiny_study.toml", cfg);
  return cfg.string();
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string error_of(const std::vector<std::string>& args) {
  testing::internal::CaptureStdout();
  try {
    run_cli(args);
  } catch (const Error& e) {
    testing::internal::GetCapturedStdout();
    return e.what();
  }
  testing::internal::GetCapturedStdout();
  return "no error";
}

TEST(StudyCli, SlurmWritesAnArrayOfTheStudysPointsAndAMergeAfterIt) {
  const std::string cfg = tiny_study_config("slurm");
  const fs::path out = fs::path(cfg).parent_path() / "it's here";  // a quote in the path
  testing::internal::CaptureStdout();
  const int rc = run_cli({"study", cfg, "--slurm", "--output", out.string(), "--threads", "4", "--slurm-time",
                          "02:00:00", "--slurm-partition", "short", "--rpm", "30,60"});
  const std::string said = testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << said;
  EXPECT_NE(said.find("4 points"), std::string::npos) << said;
  EXPECT_FALSE(fs::exists(out / "study.csv"));  // nothing ran
  const std::string array = read_text(out / "study_array.slurm");
  EXPECT_NE(array.find("#SBATCH --array=0-3\n"), std::string::npos) << array;
  EXPECT_NE(array.find("#SBATCH --cpus-per-task=4\n"), std::string::npos) << array;
  EXPECT_NE(array.find("#SBATCH --time=02:00:00\n"), std::string::npos) << array;
  EXPECT_NE(array.find("#SBATCH --partition=short\n"), std::string::npos) << array;
  EXPECT_NE(array.find("--point \"$SLURM_ARRAY_TASK_ID\" --restart"), std::string::npos) << array;
  EXPECT_NE(array.find("--rpm 30,60"), std::string::npos) << array;
  EXPECT_NE(array.find("'" + cfg + "'"), std::string::npos) << array;
  EXPECT_NE(array.find("it'\\''s here"), std::string::npos) << array;  // the quote escaped for bash
  const std::string merge = read_text(out / "study_merge.slurm");
  EXPECT_NE(merge.find("--merge --rpm 30,60"), std::string::npos) << merge;
  EXPECT_NE(merge.find("#SBATCH --cpus-per-task=1\n"), std::string::npos) << merge;
  EXPECT_EQ(merge.find("--array"), std::string::npos) << merge;
  const std::string beds = read_text(out / "study_beds.slurm");
  EXPECT_NE(beds.find("--beds --threads \"$OMP_NUM_THREADS\" --quiet --rpm 30,60"), std::string::npos) << beds;
  EXPECT_EQ(beds.find("--array"), std::string::npos) << beds;
  // The beds, then the array once they are made, then the merge however the array ended.
  const std::string submit = read_text(out / "study_submit.sh");
  const auto at_beds = submit.find("sbatch --parsable study_beds.slurm");
  const auto at_array = submit.find("--dependency=afterok:\"${beds%%;*}\" study_array.slurm");
  const auto at_merge = submit.find("--dependency=afterany:\"${array%%;*}\" study_merge.slurm");
  EXPECT_NE(at_beds, std::string::npos) << submit;
  EXPECT_NE(at_array, std::string::npos) << submit;
  EXPECT_NE(at_merge, std::string::npos) << submit;
  EXPECT_LT(at_beds, at_array);
  EXPECT_LT(at_array, at_merge);
  // Each is valid bash.
  for (const char* f : {"study_beds.slurm", "study_array.slurm", "study_merge.slurm", "study_submit.sh"}) {
    EXPECT_EQ(std::system(("bash -n \"" + (out / f).string() + "\"").c_str()), 0) << f;
  }
}

TEST(StudyCli, BedsMakesEveryBedOfThePlanAndNothingElseThenPointsReuseThem) {
  const std::string cfg = tiny_study_config("beds");
  const fs::path dir = fs::path(cfg).parent_path();
  const std::string out = (dir / "study").string();
  testing::internal::CaptureStdout();
  ASSERT_EQ(run_cli({"study", cfg, "--output", out, "--beds", "--quiet"}), 0);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("beds ready"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "out/tiny/bed.ckpt"));
  EXPECT_TRUE(fs::exists(dir / "out/tiny/bed_moon.ckpt"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "study.csv"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "tiny"));  // no run folder
  const auto stamp = fs::last_write_time(dir / "out/tiny/bed_moon.ckpt");
  // A point on the Moon runs on that bed, as reused, with how it was settled.
  testing::internal::CaptureStdout();
  ASSERT_EQ(run_cli({"study", cfg, "--output", out, "--point", "2", "--quiet", "--no-run-figures", "--duration",
                     "0.004"}),
            0);
  testing::internal::GetCapturedStdout();
  EXPECT_EQ(fs::last_write_time(dir / "out/tiny/bed_moon.ckpt"), stamp);
  const std::string point = read_text(fs::path(out) / "tiny/moon/rpm_12.1911/study_point.json");
  EXPECT_NE(point.find("\"reused\": true"), std::string::npos) << point;
  EXPECT_EQ(point.find("\"steps\": 0,"), std::string::npos) << point;
}

TEST(StudyCli, PointOutsideThePlanAndPointWithMergeAreRefused) {
  const std::string cfg = tiny_study_config("points");
  const std::string out = (fs::path(cfg).parent_path() / "study").string();
  const std::string outside = error_of({"study", cfg, "--output", out, "--point", "4", "--quiet"});
  EXPECT_NE(outside.find("point 4 does not exist: the plan has 4 runs, points 0 to 3"), std::string::npos)
      << outside;
  const std::string both = error_of({"study", cfg, "--output", out, "--point", "1", "--merge"});
  EXPECT_NE(both.find("give one of them"), std::string::npos) << both;
}

}  // namespace
}  // namespace helica::cli
