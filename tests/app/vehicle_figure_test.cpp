// The vehicle time-series figure (PNG + SVG via plot_vehicle.py): drawn from a series.csv and
// the run's vehicle results where matplotlib is importable, and a missing matplotlib costing the
// figure (with a note in summary.json), not the run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "analysis/steady_state.hpp"
#include "core/error.hpp"
#include "io/csv.hpp"
#include "app/vehicle_figure.hpp"
#include "app/run_result.hpp"
#include "app/vehicle_result.hpp"
#include "scaling/plot.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

// A two-wheel craft accelerating to 0.1 m/s, then steady: what VehicleCoSimulator writes, as
// the run job records it (in memory and in series.csv).
SeriesRecord write_series(const fs::path& dir) {
  fs::create_directories(dir);
  const std::vector<std::string> wheels = {"rear", "front"};
  std::vector<std::string> cols = {"time_s",           "vehicle_forward_m", "vehicle_lateral_m",
                                   "vehicle_v_forward_m_s", "vehicle_sinkage_m", "vehicle_pitch_deg",
                                   "vehicle_roll_deg"};
  for (const auto& w : wheels) {
    for (const char* c : {"_speed_rad_s", "_set_speed_rad_s", "_motor_torque_Nm", "_motor_power_W", "_sinkage_m"}) {
      cols.push_back(w + c);
    }
  }
  const std::string path = (dir / "series.csv").string();
  TimeSeriesWriter w(path, cols);
  SeriesRecord record{cols, {}};
  double x = 0;
  for (int i = 0; i <= 400; ++i) {
    const double t = 0.005 * i;
    const double v = 0.1 * (1 - std::exp(-t / 0.05));
    x += v * 0.005;
    std::vector<double> row = {t, x, 1e-4 * t, v, 0.004, -1.0, 0.2};
    for (int k = 0; k < 2; ++k) row.insert(row.end(), {3.14, 3.14, 0.05 + 0.01 * k, 0.157 + 0.0314 * k, 0.004});
    w.append(row);
    record.rows.push_back(row);
  }
  w.flush();
  return record;
}

// The run's results as the run job makes them for this series.
RunResult run_for(const fs::path& dir) {
  RunResult r;
  r.output_directory = dir.string();
  r.series = write_series(dir);
  r.series_path = (dir / "series.csv").string();
  SteadyOptions o;
  o.window_s = 0.2;
  o.tolerance = 0.01;
  o.average_last_s = 0.5;
  const std::vector<VehicleMotorInfo> motors = {{"rear", BodyKind::wheel, 0.0375, 3.14}, {"front", BodyKind::wheel, 0.0375, 3.14}};
  r.has_vehicle = true;
  r.vehicle = vehicle_result(r.series, motors, o, 1.5, 0.04);
  return r;
}

bool have_matplotlib() {
  try {
    scaling::find_python_with_matplotlib();
    return true;
  } catch (const Error&) {
    return false;
  }
}

TEST(VehicleFigure, MissingMatplotlibCostsTheFigureNotTheRun) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "mbd" / "figure_missing";
  fs::remove_all(dir);
  RunResult run = run_for(dir);
  // An interpreter that does not exist stands for one without matplotlib.
  const std::string none = (dir / "no_such_python3").string();
  EXPECT_THROW(write_vehicle_figure((dir / "series.csv").string(), *run.vehicle, (dir / "f").string(), "t", none),
               Error);
  const std::string note = add_vehicle_figure(run, "test craft", none);
  EXPECT_NE(note.find("python3-matplotlib"), std::string::npos) << note;
  EXPECT_EQ(run.vehicle->figure_note, note);
  EXPECT_TRUE(run.vehicle->figures.empty());
  EXPECT_FALSE(fs::exists(dir / "vehicle_series.png"));
  // summary.json is rewritten with the note.
  std::ifstream in(dir / "summary.json");
  EXPECT_EQ(nlohmann::json::parse(in)["vehicle"]["figure_note"].get<std::string>(), note);
  // A run without vehicle results draws nothing and says nothing.
  RunResult failed;
  failed.output_directory = dir.string();
  failed.has_vehicle = true;
  failed.vehicle_error = "too few rows";
  EXPECT_EQ(add_vehicle_figure(failed, "t", none), "");
}

TEST(VehicleFigure, PngAndSvgFromTheSeries) {
  if (!have_matplotlib()) GTEST_SKIP() << "no python3 with matplotlib: figure not tested";
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "mbd" / "figure";
  fs::remove_all(dir);
  RunResult run = run_for(dir);
  ASSERT_TRUE(run.vehicle->steady) << run_summary_json(run).dump(1);
  ASSERT_EQ(add_vehicle_figure(run, "test craft"), "");
  ASSERT_EQ(run.vehicle->figures.size(), 2u);
  EXPECT_GT(fs::file_size(dir / "vehicle_series.png"), 10000u);
  EXPECT_GT(fs::file_size(dir / "vehicle_series.svg"), 10000u);
  std::ifstream svg(dir / "vehicle_series.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("<svg"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "vehicle_series.png.tmp"));
}

}  // namespace
}  // namespace helica
