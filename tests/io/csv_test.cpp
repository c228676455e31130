#include "io/csv.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.hpp"
#include "../test_support.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test so parallel ctest runs never share files.
// A fresh folder per test (named after the test and the process, so parallel ctest runs
// never share files), removed when the test ends.
class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : dir_(fs::temp_directory_path() /
             ("helica_csv_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  fs::path operator/(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(TimeSeriesWriter, WritesHeaderColumnsAndRows) {
  const Scratch dir("header");
  const std::string path = (dir / "sub/forces.csv").string();
  TimeSeriesWriter w(path, {"time_s", "force_x_N"});
  w.append({0.0, 1.5});
  w.append({0.25, -2.0});
  w.flush();
  EXPECT_EQ(slurp(path), "# helica time series\ntime_s,force_x_N\n0,1.5\n0.25,-2\n");
  EXPECT_FALSE(testing_support::temporary_left_beside(path));
  EXPECT_EQ(w.rows(), 2u);
}

TEST(TimeSeriesWriter, NumbersRoundTripExactly) {
  const Scratch dir("roundtrip");
  const std::string path = (dir / "x.csv").string();
  const std::vector<double> values = {0.1,
                                      1.0 / 3.0,
                                      -2.718281828459045,
                                      6.02214076e23,
                                      std::numeric_limits<double>::denorm_min(),
                                      std::numeric_limits<double>::max(),
                                      -0.0,
                                      std::nextafter(1.0, 2.0)};
  TimeSeriesWriter w(path, {"time_s", "value_m"});
  for (std::size_t i = 0; i < values.size(); ++i) w.append({static_cast<double>(i), values[i]});
  w.flush();
  std::vector<std::string> cols;
  const auto rows = read_time_series(path, &cols);
  ASSERT_EQ(rows.size(), values.size());
  EXPECT_EQ(cols, (std::vector<std::string>{"time_s", "value_m"}));
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(rows[i][1], values[i]) << i;  // bitwise-equal value, not approximately
    EXPECT_EQ(std::signbit(rows[i][1]), std::signbit(values[i])) << i;
  }
}

TEST(TimeSeriesWriter, NonFiniteValuesSurviveOutsideTheTimeColumn) {
  // A run that blows up should still leave a readable record of the blow-up.
  const Scratch dir("nan");
  const std::string path = (dir / "x.csv").string();
  TimeSeriesWriter w(path, {"time_s", "a", "b"});
  w.append({1.0, std::numeric_limits<double>::quiet_NaN(),
            -std::numeric_limits<double>::infinity()});
  w.flush();
  const auto rows = read_time_series(path);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_TRUE(std::isnan(rows[0][1]));
  EXPECT_EQ(rows[0][2], -std::numeric_limits<double>::infinity());
  EXPECT_THROW(w.append({std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0}), Error);
}

TEST(TimeSeriesWriter, RejectsWrongRowSizeAndBadColumns) {
  const Scratch dir("rowsize");
  const std::string path = (dir / "unused.csv").string();
  TimeSeriesWriter w(path, {"time_s", "force_x_N"});
  try {
    w.append({1.0});
    FAIL() << "short row accepted";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("unused.csv"), std::string::npos) << msg;
    EXPECT_NE(msg.find("1 values"), std::string::npos) << msg;
    EXPECT_NE(msg.find("2 columns"), std::string::npos) << msg;
  }
  EXPECT_THROW(w.append({1.0, 2.0, 3.0}), Error);
  w.append({1.0, 0.0});
  EXPECT_THROW(w.append({1.0, 0.0}), Error);  // time must increase
  EXPECT_THROW(w.append({0.5, 0.0}), Error);
  EXPECT_EQ(w.rows(), 1u);
  EXPECT_THROW(TimeSeriesWriter("x.csv", {}), Error);
  EXPECT_THROW(TimeSeriesWriter("x.csv", {"time_s", "a,b"}), Error);
  EXPECT_THROW(TimeSeriesWriter("x.csv", {"time_s", ""}), Error);
  EXPECT_THROW(TimeSeriesWriter("x.csv", {"time_s", "time_s"}), Error);
  EXPECT_FALSE(fs::exists(path));  // nothing is written before flush()
}

TEST(TimeSeriesWriter, FlushRewritesWholeFileWithNewRows) {
  const Scratch dir("reflush");
  const std::string path = (dir / "x.csv").string();
  TimeSeriesWriter w(path, {"time_s", "v"});
  w.append({0.0, 1.0});
  w.flush();
  EXPECT_EQ(read_time_series(path).size(), 1u);
  w.append({1.0, 2.0});
  w.append({2.0, 3.0});
  w.flush();
  const auto rows = read_time_series(path);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2], (std::vector<double>{2.0, 3.0}));
}

TEST(ReadTimeSeries, ReportsFileLineAndColumnOfBadNumbers) {
  const Scratch dir("bad");
  const std::string path = (dir / "bad.csv").string();
  {
    std::ofstream out(path);
    out << "# helica time series\ntime_s,v\n0,1\n1,abc\n";
  }
  try {
    read_time_series(path);
    FAIL() << "bad number accepted";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path + ":4"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'v'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("abc"), std::string::npos) << msg;
  }
  {
    std::ofstream out(path);
    out << "time_s,v\n0,1,2\n";
  }
  EXPECT_THROW(read_time_series(path), Error);
  {
    std::ofstream out(path);
    out << "time_s,v\n0,\n";
  }
  EXPECT_THROW(read_time_series(path), Error);
  {
    std::ofstream out(path);
    out << "# only a comment\n";
  }
  EXPECT_THROW(read_time_series(path), Error);
  EXPECT_THROW(read_time_series((dir / "missing.csv").string()), Error);
}

TEST(ReadTimeSeries, AcceptsCrLfAndSpaces) {
  const Scratch dir("crlf");
  const std::string path = (dir / "x.csv").string();
  {
    std::ofstream out(path, std::ios::binary);
    out << "time_s, v\r\n0.5, 2e-3\r\n";
  }
  std::vector<std::string> cols;
  const auto rows = read_time_series(path, &cols);
  EXPECT_EQ(cols, (std::vector<std::string>{"time_s", "v"}));
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0], (std::vector<double>{0.5, 2e-3}));
}

}  // namespace
}  // namespace helica
