// `helica info` through the real command line: --resolved prints a config that extends a base
// (the S2 reduced craft on the Moon) as one TOML document, the child's values over the base's;
// it takes a run's -t and -o and reports them.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cli/commands.hpp"

namespace helica::cli {
namespace {

int run_cli(std::vector<std::string> args) {
  CLI::App app;
  CommandSet commands;
  register_dem_commands(app, commands);
  std::vector<std::string> rev(args.rbegin(), args.rend());
  app.parse(rev);  // CLI11 takes the arguments reversed
  return commands.run_parsed();
}

TEST(InfoCli, ResolvedPrintsTheLunarVariantWithItsBaseMergedIn) {
  const std::string moon = std::string(HELICA_SOURCE_DIR) + "/examples/mbd/s2_p6_reduced_moon.toml";
  testing::internal::CaptureStdout();
  const int rc = run_cli({"info", moon, "--resolved"});
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("s2_p6_reduced.toml"), std::string::npos) << out;  // the chain in the first line
  EXPECT_NE(out.find("gravity = 'moon'"), std::string::npos) << out;    // the child's
  EXPECT_NE(out.find("rpm = 24.38"), std::string::npos) << out;
  EXPECT_NE(out.find("handedness = 'left'"), std::string::npos) << out;  // the base's [[bodies]]
  EXPECT_EQ(out.find("extends"), std::string::npos) << out;
  EXPECT_EQ(out.find("rpm = 60"), std::string::npos) << out;  // the base's motors are replaced
}

TEST(InfoCli, TakesARunsThreadAndOutputOptionsAndReportsThem) {
  const std::string cfg = std::string(HELICA_SOURCE_DIR) + "/examples/dem/glass_beads_tiny.toml";
  testing::internal::CaptureStdout();
  const int rc = run_cli({"info", cfg, "-t", "3", "-o", "elsewhere"});
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("threads: 3 (-t)"), std::string::npos) << out;
  EXPECT_NE(out.find("elsewhere"), std::string::npos) << out;
  testing::internal::CaptureStdout();
  ASSERT_EQ(run_cli({"info", cfg}), 0);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("([simulation] threads)"), std::string::npos);
}

}  // namespace
}  // namespace helica::cli
