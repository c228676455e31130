// `helica study` through the real command line: the plan of the example study config
// (examples/mbd/s2_p6_study_reduced.toml: Earth 30/75 rpm, lunar speeds and times scaled, one
// bed per gravity) without running it, and a misspelled gravity on the command line.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace helica::cli
