// Fits, prediction and comparison against runs, time windows, and bad CSV input.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/types.hpp"
#include "scaling/compare.hpp"
#include "scaling/tables.hpp"

namespace helica::scaling {
namespace {

std::vector<double> rpms(std::initializer_list<double> v) { return rpm_to_rad_s(std::vector<double>(v)); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Fit, HandComputedLine) {
  // x = 1, 2, 3; y = 1, 2, 2: slope 1/2, intercept 2/3, SS_res 1/6, SS_tot 2/3, R^2 = 0.75.
  const LinearFit f = fit_line({1, 2, 3}, {1, 2, 2}, "t");
  EXPECT_NEAR(f.slope, 0.5, 1e-15);
  EXPECT_NEAR(f.intercept, 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(f.r2, 0.75, 1e-14);
  EXPECT_NEAR(f.rmse, std::sqrt(1.0 / 18.0), 1e-15);
  EXPECT_EQ(f.n, 3u);
  EXPECT_TRUE(f.covers(2.5));
  EXPECT_FALSE(f.covers(3.5));
  EXPECT_NE(error_of([] { fit_line({2, 2}, {1, 3}, "runs of X power"); }).find("two or more different speeds"),
            std::string::npos);
}

// Runs that follow the law exactly: base P = 0.4 + 0.9 w, V = 0.01 w; the companion's
// P'(w') = fP P(w' / k), V'(w') = fV V(w' / k). Speeds are off the nominal ones on purpose.
struct LawRuns {
  Design base = make_wheel("GSL1", 0.075, 0.14, 1.46, rpms({15, 30, 45, 60, 75}), 9.81, 0.0125);
  Scalars sc{4.0 / 3.0, 2.59 / 1.46, 1.0};
  std::vector<Run> base_runs, comp_runs;
  explicit LawRuns(double power_bias = 1.0) {
    const double k = factor(sc, exponents::speed), fp = factor(sc, exponents::power), fv = factor(sc, exponents::velocity);
    for (double rpm : {14.2, 16.1, 29.0, 31.5, 44.0, 46.3, 59.1, 61.0, 74.0, 76.2}) {
      const double w = rpm_to_rad_s(rpm);
      base_runs.push_back({"GSL1", w, 0.4 + 0.9 * w, 0.01 * w, "", "t"});
      const double w2 = rpm_to_rad_s(rpm * 0.97) * k;
      comp_runs.push_back({"GSL2", w2, power_bias * fp * (0.4 + 0.9 * w2 / k), fv * 0.01 * w2 / k, "", "t"});
    }
  }
};

TEST(Compare, RunsThatFollowTheLawGiveZeroError) {
  const LawRuns l;
  const Comparison c = compare(l.base, l.sc, l.base_runs, l.comp_runs);
  ASSERT_EQ(c.rows.size(), 5u);
  EXPECT_NEAR(c.prediction.power_ratio, 2.0484, 1e-4);
  for (const auto& r : c.rows) {
    EXPECT_NEAR(r.p.target_omega, r.p.base_omega / std::sqrt(4.0 / 3.0), 1e-12);
    EXPECT_NEAR(r.power_error, 0.0, 1e-12);
    EXPECT_NEAR(r.velocity_error, 0.0, 1e-12);
    EXPECT_NEAR(r.power_ratio, c.prediction.power_ratio, 1e-12);
    EXPECT_NEAR(r.velocity_ratio, std::sqrt(4.0 / 3.0), 1e-12);
  }
  EXPECT_NEAR(c.prediction.base_fit.power.r2, 1.0, 1e-12);
  EXPECT_NEAR(c.mean_abs_power_error, 0.0, 1e-12);
}

TEST(Compare, TenPercentMorePowerIsATenPercentError) {
  const LawRuns l(1.1);
  const Comparison c = compare(l.base, l.sc, l.base_runs, l.comp_runs);
  for (const auto& r : c.rows) {
    EXPECT_NEAR(r.power_error, 0.10, 1e-12);
    EXPECT_NEAR(r.velocity_error, 0.0, 1e-12);
  }
  EXPECT_NEAR(c.mean_abs_power_error, 0.10, 1e-12);
}

TEST(Compare, MatchedRunsWithoutFits) {
  // GSL1 -> GSL2 (r = 4/3, s = 2.59/1.46): two base runs at 45 rpm (P 2 and 4 W, mean 3 W;
  // V 0.10 and 0.12, mean 0.11 m/s) and one companion run at 39.0 rpm (the law's 38.97, 0.08 %
  // off) drawing 6.6 W at 0.13 m/s; a base run at 60 rpm has no companion and no row.
  const Scalars sc{4.0 / 3.0, 2.59 / 1.46, 1.0};
  const Design base = make_wheel("GSL1", 0.075, 0.14, 1.46, {}, 9.81, 0.0125);
  const std::vector<scaling::Run> b = {{"GSL1", rpm_to_rad_s(45), 2.0, 0.10, "", "a"},
                              {"GSL1", rpm_to_rad_s(45), 4.0, 0.12, "", "b"},
                              {"GSL1", rpm_to_rad_s(60), 5.0, 0.15, "", "c"}};
  const std::vector<scaling::Run> c = {{"GSL2", rpm_to_rad_s(39.0), 6.6, 0.13, "", "d"}};
  const Comparison m = compare_matched(base, sc, b, c, 0.02);
  ASSERT_EQ(m.rows.size(), 1u);
  const ComparisonRow& r = m.rows[0];
  const double law_p = 2.59 / 1.46 * std::sqrt(4.0 / 3.0), law_v = std::sqrt(4.0 / 3.0);
  EXPECT_NEAR(r.p.base_omega, rpm_to_rad_s(45), 1e-12);
  EXPECT_NEAR(r.p.target_omega, rpm_to_rad_s(45) / std::sqrt(4.0 / 3.0), 1e-12);
  EXPECT_NEAR(r.p.base_power, 3.0, 1e-12);
  EXPECT_NEAR(r.p.predicted_power, 3.0 * law_p, 1e-12);
  EXPECT_NEAR(r.power_ratio, 2.2, 1e-12);
  EXPECT_NEAR(r.power_error, 2.2 / law_p - 1, 1e-12);
  EXPECT_NEAR(r.velocity_ratio, 0.13 / 0.11, 1e-12);
  EXPECT_NEAR(r.velocity_error, 0.13 / 0.11 / law_v - 1, 1e-12);
  EXPECT_FALSE(r.p.base_extrapolated || r.companion_extrapolated);
  EXPECT_NEAR(m.mean_abs_power_error, std::abs(2.2 / law_p - 1), 1e-12);
  // 39.0 rpm is 0.08 % off the law's speed: refused at a tighter tolerance, with the reason.
  EXPECT_NE(error_of([&] { compare_matched(base, sc, b, c, 1e-4); }).find("within 0.01 % of the speed the law"),
            std::string::npos);
}

TEST(Compare, PredictionAtTheNominalSpeeds) {
  const LawRuns l;
  const Prediction p = predict(l.base, l.sc, l.base_runs);
  ASSERT_EQ(p.rows.size(), 5u);
  const double w = rpm_to_rad_s(45.0);
  EXPECT_NEAR(p.rows[2].base_power, 0.4 + 0.9 * w, 1e-12);
  EXPECT_NEAR(p.rows[2].predicted_power, (0.4 + 0.9 * w) * (2.59 / 1.46) * std::sqrt(4.0 / 3.0), 1e-12);
  EXPECT_NEAR(rad_s_to_rpm(p.rows[2].target_omega), 45.0 * std::sqrt(0.75), 1e-12);  // 38.97 rpm
  EXPECT_FALSE(p.rows[0].base_extrapolated);
  // Without velocities the velocity fit is absent and predictions say so (NaN).
  std::vector<scaling::Run> nov = l.base_runs;
  for (auto& r : nov) r.velocity = std::nan("");
  const Prediction q = predict(l.base, l.sc, nov);
  EXPECT_FALSE(q.base_fit.velocity.has_value());
  EXPECT_TRUE(std::isnan(q.rows[0].predicted_velocity));
  // Nominal speeds outside the measured range are flagged.
  Design fast = l.base;
  fast.omega.push_back(rpm_to_rad_s(120.0));
  EXPECT_TRUE(predict(fast, l.sc, l.base_runs).rows.back().base_extrapolated);
}

TEST(Window, SameDimensionlessTime) {
  // Same craft, Earth -> Moon: t' = t sqrt(9.81 / 1.62) = 2.460804 t.
  const Design e = make_screw("P6", 0.06, 0.025, 0.0, 0.10, 2.0, rpms({30}), 9.81, 2);
  Design m = e;
  m.gravity = 1.62;
  const TimeWindow w = companion_window(e, m, {5.0, 7.0});
  EXPECT_NEAR(w.t0, 5.0 * std::sqrt(9.81 / 1.62), 1e-12);
  EXPECT_NEAR(w.t1, 7.0 * 2.460804, 1e-5);
  EXPECT_NEAR(dimensionless_time(m, w.t0), dimensionless_time(e, 5.0), 1e-12);
  EXPECT_THROW(companion_window(e, m, {7.0, 5.0}), Error);
}

TEST(Window, MeanOfALinearSignalIsExact) {
  const std::vector<double> t = {0.0, 0.7, 1.9, 3.3, 5.0, 6.1};
  std::vector<double> y;
  for (double v : t) y.push_back(2.0 * v + 1.0);
  EXPECT_NEAR(window_mean(t, y, {2.0, 4.0}, "s"), 7.0, 1e-12);  // mean of 2t + 1 over [2, 4]
  EXPECT_NEAR(window_mean(t, y, {0.0, 6.1}, "s"), 7.1, 1e-12);
  EXPECT_NE(error_of([&] { window_mean(t, y, {5.0, 7.0}, "base.csv"); }).find("not inside"), std::string::npos);
}

TEST(Window, LunarRunComparedOverTheSameDimensionlessWindow) {
  // Earth: power 2 + 0.5 t (W) sampled at 0.1 s; Moon run of the same craft, with the law's
  // power factor q^1.5 and time stretched by 1 / sqrt(q): P'(t') = q^1.5 (2 + 0.5 t' sqrt(q)).
  const Design e = make_screw("P6", 0.06, 0.025, 0.0, 0.10, 2.0, rpms({30}), 9.81, 2);
  Design m = e;
  m.gravity = 1.62;
  const double q = 1.62 / 9.81;
  std::string be = "# helica time series\ntime_s,power_W\n", bm = be;
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.1 * i, tm = 0.3 * i;
    be += fmt::format("{},{}\n", t, 2.0 + 0.5 * t);
    bm += fmt::format("{},{}\n", tm, std::pow(q, 1.5) * (2.0 + 0.5 * tm * std::sqrt(q)));
  }
  const WindowComparison w = compare_windows(e, m, {1.0, 1.0, q}, parse_series(be, "e.csv", "power_W"),
                                             parse_series(bm, "m.csv", "power_W"), "power_W", {2.0, 4.0});
  EXPECT_NEAR(w.base_mean, 3.5, 1e-12);
  EXPECT_NEAR(w.companion_window.t1, 4.0 / std::sqrt(q), 1e-12);
  EXPECT_NEAR(w.ratio, std::pow(q, 1.5), 1e-12);
  EXPECT_NEAR(w.error, 0.0, 1e-12);
  EXPECT_NE(error_of([&] { parse_series(be, "e.csv", "velocity_m_s"); }).find("missing column 'velocity_m_s'"),
            std::string::npos);
}

TEST(Tables, BadInputNamesFileLineAndColumn) {
  const std::string hdr = "name,diameter,craft_mass_kg,width,grouser_height,rpm_list\n";
  EXPECT_NE(error_of([&] { parse_design_table("name,diameter,width,rpm_list\nA,0.1,0.1,10\n", "w.csv"); })
                .find("w.csv: missing column 'craft_mass_kg'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table(hdr + "A,-0.1,1,0.1,,10\n", "w.csv"); }).find("w.csv:2: column 'diameter': must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table(hdr + "A,0.1,1,0.1,,10;x\n", "w.csv"); }).find("'x' is not a number"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table(hdr + "A,0.1,1,0.1,10\n", "w.csv"); }).find("5 fields but the header has 6"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table("# only a comment\n", "e.csv"); }).find("no header"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table("name,length\nA,1\n", "x.csv"); }).find("'pitch' column"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_table(hdr + "A,0.1,1,0.1,,0\n", "w.csv"); }).find("rpm_list"), std::string::npos);
  const auto t = parse_design_table(hdr + "A,0.1,1,0.1,,10;20\n", "w.csv");
  EXPECT_NE(error_of([&] { find_designs(t, "B", "w.csv"); }).find("no design named 'B'"), std::string::npos);
}

TEST(Tables, RunsFile) {
  const auto runs = parse_runs("# example\ndesign,rpm,power_W,velocity_m_s,note\nA,30,1.5,0.02,x\nA,60,2.5,,\n", "r.csv");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_NEAR(runs[0].omega, helica::kPi, 1e-12);  // 30 rpm = pi rad/s
  EXPECT_TRUE(std::isnan(runs[1].velocity));
  EXPECT_EQ(runs[1].where, "r.csv:4");
  const auto rad = parse_runs("design,omega_rad_s,power_W\nA,3.0,1\n", "r.csv");
  EXPECT_DOUBLE_EQ(rad[0].omega, 3.0);
  EXPECT_NE(error_of([] { parse_runs("design,rpm,powr_W\nA,1,1\n", "r.csv"); }).find("did you mean 'power_W'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_runs("design,rpm,velocity_m_s\nA,1,1\n", "r.csv"); }).find("missing column 'power_W'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_runs("design,power_W\nA,1\n", "r.csv"); }).find("missing column 'rpm'"), std::string::npos);
  EXPECT_NE(error_of([] { parse_runs("design,rpm,power_W\nA,-30,1\n", "r.csv"); }).find("r.csv:2: column 'rpm'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { runs_of(runs, "Z", "r.csv"); }).find("designs with runs: A"), std::string::npos);
  const auto m = parse_runs("design,rpm,power_W,motor\nA,30,1,lead\nA,30,2,trail\nA,60,3,lead\n", "m.csv");
  EXPECT_EQ(motors_of(m), (std::vector<std::string>{"lead", "trail"}));
  EXPECT_EQ(runs_of_motor(m, "lead").size(), 2u);
  EXPECT_EQ(motors_of(runs), std::vector<std::string>{""});
  const auto mixed = parse_runs("design,rpm,power_W,motor\nA,30,1,lead\nA,60,3,\n", "m.csv");
  EXPECT_NE(error_of([&] { motors_of(mixed); }).find("label every run or none"), std::string::npos);
}

TEST(Tables, AByteOrderMarkIsNoPartOfTheFirstColumnAndAUnitSlipIsNamed) {
  // Spreadsheets write UTF-8 with a BOM: it gave "unknown column '\ufeffdesign'".
  const auto bom = parse_runs("\xEF\xBB\xBF" "design,rpm,power_W\nA,30,0.4\nA,45,0.6\nA,60,0.8\n", "b.csv");
  ASSERT_EQ(bom.size(), 3u);
  EXPECT_EQ(bom[0].design, "A");
  EXPECT_TRUE(run_plausibility_warnings(bom).empty());
  // 400 W among runs of 0.4-0.8 W (mW typed as W) is flagged by row; only that row.
  const auto slip = parse_runs("design,rpm,power_W\nA,30,0.4\nA,45,400\nA,60,0.8\nB,30,500\nB,60,900\n", "s.csv");
  const auto w = run_plausibility_warnings(slip);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("s.csv:3: power_W = 400 W is"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("check its unit"), std::string::npos) << w[0];
}

TEST(Tables, SimulationSummaries) {
  const auto runs = parse_run_summaries(
      R"([{"design": "P6", "rpm": 60, "power": {"steady": true, "mean_W": 0.8, "stddev_W": 0.1},
           "velocity_m_s": 0.05},
          {"design": "P6", "omega_rad_s": 3.0, "power_W": 0.5}])",
      "s.json");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_NEAR(runs[0].omega, 2.0 * helica::kPi, 1e-12);
  EXPECT_DOUBLE_EQ(runs[0].power, 0.8);
  EXPECT_DOUBLE_EQ(runs[0].velocity, 0.05);
  EXPECT_DOUBLE_EQ(runs[1].omega, 3.0);
  EXPECT_TRUE(std::isnan(runs[1].velocity));
  EXPECT_EQ(runs[1].where, "s.json[1]");
  EXPECT_NE(error_of([] { parse_run_summaries(R"({"design": "P6", "rpm": 60, "power": {"steady": false, "mean_W": 1}})", "s.json"); })
                .find("not steady"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_run_summaries(R"({"design": "P6", "rpm": 60})", "s.json"); }).find("missing 'power_W'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_run_summaries("{", "s.json"); }).find("s.json: JSON syntax error"), std::string::npos);
}

}  // namespace
}  // namespace helica::scaling
