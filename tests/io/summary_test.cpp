#include "io/summary.hpp"

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.hpp"
#include "../test_support.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

TEST(Summary, JsonIsPrettyPrintedAndAtomic) {
  const fs::path dir =
      fs::temp_directory_path() / ("helica_summary_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string path = (dir / "run" / "summary.json").string();
  nlohmann::json j;
  j["thrust_N"] = 1.25;
  j["steady"] = true;
  j["bad"] = std::numeric_limits<double>::quiet_NaN();
  write_json_atomic(path, j);
  EXPECT_FALSE(testing_support::temporary_left_beside(path));
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "{\n  \"bad\": null,\n  \"steady\": true,\n  \"thrust_N\": 1.25\n}\n");
  EXPECT_EQ(nlohmann::json::parse(ss.str())["thrust_N"].get<double>(), 1.25);
  fs::remove_all(dir);
}

TEST(ProgressLine, PrintsAtMostOncePerIntervalWithRatesAndEta) {
  double now = 100.0;
  std::ostringstream out;
  ProgressLine line(5.0, 1000, &out, [&] { return now; });
  EXPECT_FALSE(line.update(0.0, 0, 10.0));  // starts the clock
  now = 104.9;
  EXPECT_FALSE(line.update(0.4, 400, 10.0));
  EXPECT_TRUE(out.str().empty());
  now = 105.0;
  // 500 steps and 0.5 s of simulated time in 5 s of wall time: 100 steps/s, 1e5
  // particle-steps/s, and 9.5 s left at 0.1 s per second is 95 s.
  EXPECT_TRUE(line.update(0.5, 500, 10.0));
  EXPECT_EQ(out.str(),
            "t = 0.5 s / 10 s (5.0%) | 100 steps/s | 1e+05 particle-steps/s | ETA 0:01:35\n");
  out.str("");
  now = 106.0;
  EXPECT_FALSE(line.update(0.6, 600, 10.0));
  // Rates are since the previous printed line: 2000 steps, 1 s simulated, 10 s wall.
  now = 115.0;
  line.set_particles(2000);
  EXPECT_TRUE(line.update(1.5, 2500, 10.0));
  EXPECT_EQ(out.str(),
            "t = 1.5 s / 10 s (15.0%) | 200 steps/s | 4e+05 particle-steps/s | ETA 0:01:25\n");
}

TEST(ProgressLine, AnOpenEndedRunShowsNoShareAndNoEta) {
  double now = 0.0;
  std::ostringstream out;
  ProgressLine line(1.0, 10, &out, [&] { return now; });
  line.update(1.5, 0, -1.0);
  now = 2.0;
  EXPECT_TRUE(line.update(1.6, 200, -1.0));
  EXPECT_EQ(out.str(), "t = 1.6 s | 100 steps/s | 1e+03 particle-steps/s\n");
}

TEST(ProgressLine, EtaUnknownWhenSimulatedTimeStalls) {
  double now = 0.0;
  std::ostringstream out;
  ProgressLine line(1.0, 10, &out, [&] { return now; });
  line.update(2.0, 10, 7.0);
  now = 3600.0 * 2 + 61;
  EXPECT_TRUE(line.update(2.0, 10, 7.0));
  EXPECT_NE(out.str().find("ETA unknown"), std::string::npos) << out.str();
  EXPECT_THROW(ProgressLine(-1.0), Error);
}

TEST(ProgressLine, FormatsLongEtaInHours) {
  std::ostringstream out;
  double now = 0.0;
  ProgressLine line(1.0, 0, &out, [&] { return now; });
  line.update(0.0, 0, 1.0);
  // 0.001 s simulated per 10 s wall: 0.999 s left takes 9990 s = 2:46:30.
  EXPECT_NE(line.format(0.001, 1, 1.0, 10.0).find("ETA 2:46:30"), std::string::npos)
      << line.format(0.001, 1, 1.0, 10.0);
}

}  // namespace
}  // namespace helica
