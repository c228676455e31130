// `helica study` (app/study_job.hpp): the gravity-variant scaling comparison on runs that follow the
// law exactly or miss it by a known amount, the plan (speeds and times scaled with gravity, one
// bed per gravity, each motor keeping its sign), [study] config errors, and a tiny wheeled craft
// run end to end at two speeds on Earth and the Moon.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/types.hpp"
#include "dem/checkpoint.hpp"
#include "app/run_job.hpp"
#include "app/study_job.hpp"
#include "scaling/tables.hpp"
#include "tiny_craft_config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

const double kMoon = 1.62;
const double kQ = kMoon / kStudyEarthGravity;

std::string scratch_dir(const std::string& name) {
  const fs::path p = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "mbd_study" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string write_file(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = (fs::path(dir) / name).string();
  std::ofstream(path) << text;
  return path;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---------------------------------------------------------------------------------------------
// The scaling comparison on synthetic runs.

// Earth power P(w) = 0.02 + 0.01 w (W), velocity V(w) = 0.004 w (m/s); the Moon runs at
// w sqrt(q) with power q^1.5 P(w) and velocity sqrt(q) V(w) times the given factors.
std::vector<StudyPoint> law_points(const std::vector<double>& earth_rpm, double moon_power_factor,
                                   double moon_velocity_factor) {
  std::vector<StudyPoint> points;
  for (double rpm : earth_rpm) {
    const double w = rpm * 2 * kPi / 60;
    const double p = 0.02 + 0.01 * w, v = 0.004 * w;
    points.push_back({"craft", "earth", kStudyEarthGravity, rpm, p, v, true, {}});
    points.push_back({"craft", "moon", kMoon, rpm * std::sqrt(kQ), moon_power_factor * std::pow(kQ, 1.5) * p,
                      moon_velocity_factor * std::sqrt(kQ) * v, true, {}});
  }
  return points;
}

const std::vector<StudyGravity> kEarthMoon = {{"earth", kStudyEarthGravity}, {"moon", kMoon}};

TEST(StudyScaling, RunsThatFollowTheGravityLawGiveZeroError) {
  for (const auto kind : {scaling::VehicleKind::screw, scaling::VehicleKind::wheel}) {
    const nlohmann::json c =
        study_scaling_comparison(law_points({30, 75, 112.5}, 1.0, 1.0), {30, 75, 112.5}, kEarthMoon, {{"craft", kind}});
    EXPECT_TRUE(c["notes"].empty());
    ASSERT_EQ(c["entries"].size(), 1u);
    const auto& e = c["entries"][0];
    EXPECT_EQ(e["law"], kind == scaling::VehicleKind::screw ? "HGSL" : "GSL");
    EXPECT_NEAR(e["law_factors"]["power"].get<double>(), std::pow(kQ, 1.5), 1e-12);
    EXPECT_NEAR(e["law_factors"]["speed"].get<double>(), std::sqrt(kQ), 1e-12);
    EXPECT_NEAR(e["law_factors"]["velocity"].get<double>(), std::sqrt(kQ), 1e-12);
    ASSERT_EQ(e["rows"].size(), 3u);
    const double earth_rpm[] = {30, 75, 112.5};
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& r = e["rows"][i];
      EXPECT_NEAR(r["earth_rpm"].get<double>(), earth_rpm[i], 1e-9);
      // SPEC S2: Earth 30 / 75 / 112.5 rpm are lunar 12.19 / 30.48 / 45.72 by the law.
      EXPECT_NEAR(r["rpm"].get<double>(), earth_rpm[i] * std::sqrt(kQ), 1e-9);
      EXPECT_NEAR(r["power_error"].get<double>(), 0.0, 1e-12);
      EXPECT_NEAR(r["velocity_error"].get<double>(), 0.0, 1e-12);
      EXPECT_NEAR(r["simulated_power_W"].get<double>(), r["predicted_power_W"].get<double>(), 1e-14);
      EXPECT_FALSE(r["extrapolated"].get<bool>());
      EXPECT_TRUE(r["steady"].get<bool>());
    }
    EXPECT_NEAR(e["rows"][0]["rpm"].get<double>(), 12.19, 0.005);
    EXPECT_NEAR(e["rows"][2]["rpm"].get<double>(), 45.72, 0.005);
  }
}

TEST(StudyScaling, MoreLunarPowerShowsAsTheRelativeError) {
  const nlohmann::json c = study_scaling_comparison(law_points({30, 75}, 1.1, 0.8), {30, 75}, kEarthMoon,
                                                    {{"craft", scaling::VehicleKind::screw}});
  const auto& e = c["entries"][0];
  ASSERT_EQ(e["rows"].size(), 2u);
  for (const auto& r : e["rows"]) {
    EXPECT_NEAR(r["power_error"].get<double>(), 0.1, 1e-12);
    EXPECT_NEAR(r["velocity_error"].get<double>(), -0.2, 1e-12);
  }
  EXPECT_NEAR(e["mean_abs_power_error"].get<double>(), 0.1, 1e-12);
}

TEST(StudyScaling, OneSpeedIsComparedRunAgainstRun) {
  // One speed: no line through the runs, so the Earth run is set against the lunar run at the
  // law's speed; 10 % more lunar power and 20 % less velocity show as those errors.
  nlohmann::json c = study_scaling_comparison(law_points({30}, 1.1, 0.8), {30}, kEarthMoon,
                                              {{"craft", scaling::VehicleKind::screw}});
  ASSERT_EQ(c["entries"].size(), 1u);
  const auto& e = c["entries"][0];
  ASSERT_FALSE(e.contains("note")) << e.dump(1);
  EXPECT_EQ(e["method"], "matched runs");
  ASSERT_EQ(e["rows"].size(), 1u);
  const auto& r = e["rows"][0];
  EXPECT_NEAR(r["earth_rpm"].get<double>(), 30.0, 1e-9);
  EXPECT_NEAR(r["rpm"].get<double>(), 30.0 * std::sqrt(kQ), 1e-9);
  EXPECT_NEAR(r["earth_power_W"].get<double>(), 0.02 + 0.01 * 30 * 2 * kPi / 60, 1e-12);
  EXPECT_NEAR(r["power_error"].get<double>(), 0.1, 1e-12);
  EXPECT_NEAR(r["velocity_error"].get<double>(), -0.2, 1e-12);
  EXPECT_FALSE(e.contains("fit"));
  // Two speeds: fits, as before.
  EXPECT_EQ(study_scaling_comparison(law_points({30, 75}, 1.0, 1.0), {30, 75}, kEarthMoon,
                                     {{"craft", scaling::VehicleKind::screw}})["entries"][0]["method"],
            "linear fits");
}

TEST(StudyScaling, MissingPrerequisitesAreSaidNotThrown) {
  // One speed each, but the lunar run 5 % off the law's speed: nothing to set it against.
  std::vector<StudyPoint> off = law_points({30}, 1.0, 1.0);
  off[1].rpm *= 1.05;
  nlohmann::json c = study_scaling_comparison(off, {30}, kEarthMoon, {{"craft", scaling::VehicleKind::wheel}});
  ASSERT_EQ(c["entries"].size(), 1u);
  EXPECT_TRUE(c["entries"][0]["rows"].empty());
  EXPECT_NE(c["entries"][0]["note"].get<std::string>().find("within 2 % of the speed the law prescribes"),
            std::string::npos)
      << c["entries"][0].dump(1);
  // The lunar runs failed: said, counting zero.
  std::vector<StudyPoint> earth_only;
  for (const auto& p : law_points({30, 75}, 1.0, 1.0)) {
    if (p.gravity_label == "earth") earth_only.push_back(p);
  }
  c = study_scaling_comparison(earth_only, {30, 75}, kEarthMoon, {{"craft", scaling::VehicleKind::wheel}});
  EXPECT_NE(c["entries"][0]["note"].get<std::string>().find("0 at moon"), std::string::npos);
  // Only Earth, or no Earth at all: nothing to compare, said once.
  c = study_scaling_comparison(earth_only, {30, 75}, {kEarthMoon[0]}, {{"craft", scaling::VehicleKind::wheel}});
  EXPECT_TRUE(c["entries"].empty());
  ASSERT_EQ(c["notes"].size(), 1u);
  EXPECT_NE(c["notes"][0].get<std::string>().find("nothing to predict"), std::string::npos);
  c = study_scaling_comparison({}, {30, 75}, {kEarthMoon[1]}, {{"craft", scaling::VehicleKind::wheel}});
  ASSERT_EQ(c["notes"].size(), 1u);
  EXPECT_NE(c["notes"][0].get<std::string>().find("add \"earth\""), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Configs and the plan.

// A 5 cm x 4 cm box of 4 mm glass spheres filled to 2 cm (~700 grains), a plain 2 cm wheel
// on a 0.3 kg craft resting on it, then `study` (the [study] table and anything after it).
std::string craft_config(const std::string& study, const std::string& motor_rpm = "60") {
  test::TinyBed bed;
  bed.settle_time_max = "0.4";
  bed.duration = "0.03";
  test::TinyWheelCraft craft;
  craft.steady_window = "0.01";
  craft.average_last = "0.01";
  craft.rpm = motor_rpm;
  craft.motor_extra = "ramp_time = 0.002\n";
  return test::tiny_bed_toml(bed) + test::tiny_wheel_craft_toml(craft) + study;
}

std::string error_of(const std::string& dir, const std::string& text) {
  try {
    load_study(write_file(dir, "craft.toml", text));
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(StudyConfig, BadStudyTablesAreRefusedNamingFileLineAndKey) {
  const std::string dir = scratch_dir("bad");
  // Each [study] table and the pieces its error must hold.
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"rpms = [30]\n", {"craft.toml:", "[study] key 'rpms'", "did you mean 'rpm'"}},
      {"rpm = [30]\ngravity = [\"earth\", \"mon\"]\n", {"key 'gravity'", "did you mean 'moon'"}},
      {"rpm = [30]\ngravity = [\"moon\", 1.62]\n", {"key 'gravity'", "listed twice"}},
      {"rpm = [30]\ngravity = \"moon\"\n", {"key 'gravity'", "must be a list"}},
      {"rpm = [30, -75]\n", {"key 'rpm'", "-75"}},
      {"rpm = [30, 30]\n", {"key 'rpm'", "listed twice"}},
      {"rpm = [30]\ngravity = [0]\n", {"key 'gravity'", "not usable"}},
      {"rpm = [30]\ndesigns = [\"nowhere.toml\"]\n", {"key 'designs'", "does not exist"}},
      {"rpm = [30]\nscale_speed_with_gravity = \"yes\"\n", {"key 'scale_speed_with_gravity'"}},
  };
  for (const auto& [study, pieces] : cases) {
    const std::string e = error_of(dir, craft_config("[study]\n" + study));
    for (const auto& piece : pieces) EXPECT_NE(e.find(piece), std::string::npos) << study << " -> " << e;
  }
  // A study needs motors whose speeds it can set.
  std::string e = error_of(dir, craft_config("[study]\nrpm = [30]\n", "0"));
  EXPECT_NE(e.find("every [[vehicle.motors]] rpm is 0"), std::string::npos) << e;
  // A design with the same file name as the config would share its folders.
  fs::create_directories(fs::path(dir) / "other");
  write_file(dir + "/other", "craft.toml", craft_config(""));
  e = error_of(dir, craft_config("[study]\nrpm = [30]\ndesigns = [\"other/craft.toml\"]\n"));
  EXPECT_NE(e.find("both named 'craft'"), std::string::npos) << e;
  // Without speeds there is nothing to plan.
  const Study s = load_study(write_file(dir, "craft.toml", craft_config("")));
  try {
    plan_study(s, {});
    ADD_FAILURE() << "no error";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("--rpm"), std::string::npos) << err.what();
  }
}

TEST(StudyConfig, PlanScalesSpeedsAndTimesAndGivesEachGravityItsBed) {
  const std::string dir = scratch_dir("plan");
  write_file(dir, "twin.toml", craft_config("", "-45"));
  const Study s = load_study(write_file(dir, "craft.toml", craft_config(R"([study]
rpm = [30, 75, 112.5]
gravity = ["earth", "moon", 0.27]
scale_speed_with_gravity = true
scale_time_with_gravity = true
designs = ["twin.toml"]
)")));
  ASSERT_EQ(s.designs.size(), 2u);
  EXPECT_EQ(s.designs[0].name, "craft");
  EXPECT_EQ(s.designs[1].name, "twin");
  EXPECT_EQ(s.designs[0].law_kind, scaling::VehicleKind::wheel);
  const StudyPlan plan = plan_study(s, {});
  ASSERT_EQ(plan.gravities.size(), 3u);
  EXPECT_EQ(plan.gravities[2].label, "g0.27");
  ASSERT_EQ(plan.runs.size(), 2u * 3u * 3u);
  std::set<std::string> folders;
  for (const StudyRun& r : plan.runs) {
    const double g = plan.gravities[r.gravity].magnitude;
    EXPECT_NEAR(r.rpm, r.earth_rpm * std::sqrt(g / kStudyEarthGravity), 1e-12);
    EXPECT_NEAR(r.duration, 0.03 * std::sqrt(kStudyEarthGravity / g), 1e-15);
    folders.insert(r.folder);
  }
  EXPECT_EQ(folders.size(), plan.runs.size());
  EXPECT_NEAR(plan.runs[3].rpm, 12.19, 0.005);  // craft, moon, 30 rpm
  // One bed per design and gravity; the Earth one is the config's own bed file.
  for (const auto& d : s.designs) {
    std::set<std::string> beds;
    for (const auto& g : plan.gravities) beds.insert(study_bed_file(d, g));
    EXPECT_EQ(beds.size(), 3u);
    EXPECT_EQ(study_bed_file(d, plan.gravities[0]), d.setup.bed.file);
    EXPECT_EQ(fs::path(study_bed_file(d, plan.gravities[1])).filename(), "bed_moon.ckpt");
  }
  // The moon run of the second design: its motor keeps its sign, gravity points down at 1.62,
  // the bed rests at the lunar criterion, and the vehicle's windows cover the same t sqrt(g/L).
  const StudyRun& moon = plan.runs[9 + 3 + 1];
  ASSERT_EQ(moon.design, 1u);
  ASSERT_EQ(plan.gravities[moon.gravity].label, "moon");
  const StudyRunInputs in = study_run_inputs(s.designs[1], plan.gravities[moon.gravity], moon);
  EXPECT_NEAR(in.vehicle.motors[0].rpm, -75 * std::sqrt(kQ), 1e-12);
  EXPECT_NEAR(in.setup.model.settings.gravity.z(), -kMoon, 1e-15);
  EXPECT_NEAR(in.setup.model.settings.gravity.head<2>().norm(), 0.0, 1e-15);
  const double tf = std::sqrt(1 / kQ);
  EXPECT_NEAR(in.setup.bed.settle_speed, s.designs[1].setup.bed.settle_speed * std::sqrt(kQ), 1e-15);
  EXPECT_NEAR(in.setup.model.settings.active_rest_speed,
              s.designs[1].setup.model.settings.active_rest_speed * std::sqrt(kQ), 1e-15);
  EXPECT_GT(in.setup.model.settings.active_rest_speed, 0.0);
  EXPECT_NEAR(in.setup.bed.settle_time_max, 0.4 * tf, 1e-12);
  EXPECT_NEAR(in.vehicle.steady.window_s, 0.01 * tf, 1e-15);
  EXPECT_NEAR(in.vehicle.motors[0].ramp_time, 0.002 * tf, 1e-15);
  EXPECT_EQ(in.setup.bed.file, moon.bed_file);
  EXPECT_EQ(in.setup.output.directory, moon.folder);
  EXPECT_NE(in.setup.config_hash, s.designs[1].setup.config_hash);
  // Runs that share a bed file (one design and gravity, other speeds and times) have the same
  // bed inputs, so the later ones reuse the first one's bed; other gravities' beds differ.
  std::vector<nlohmann::json> bed_inputs;
  for (const StudyRun& r : plan.runs) {
    bed_inputs.push_back(bed_inputs_json(study_run_inputs(s.designs[r.design], plan.gravities[r.gravity], r).setup));
  }
  for (std::size_t i = 0; i < plan.runs.size(); ++i) {
    for (std::size_t j = 0; j < plan.runs.size(); ++j) {
      if (plan.runs[i].design != plan.runs[j].design) continue;
      EXPECT_EQ(plan.runs[i].bed_file == plan.runs[j].bed_file, bed_inputs[i] == bed_inputs[j]) << i << " " << j;
    }
  }
  // Command-line lists replace [study]'s, and an explicit settle_speed is kept at every gravity.
  StudyOptions o;
  o.rpm = {20};
  o.gravities = {study_gravity(std::string("mars"), "--gravity")};
  const StudyPlan small = plan_study(s, o);
  ASSERT_EQ(small.runs.size(), 2u);
  EXPECT_NEAR(small.runs[0].rpm, 20 * std::sqrt(3.71 / kStudyEarthGravity), 1e-12);
  std::string fixed = craft_config("[study]\nrpm = [30]\ngravity = [\"moon\"]\n");
  fixed.replace(fixed.find("seed = 5"), 8, "seed = 5\nsettle_speed = 0.002");
  fixed.replace(fixed.find("[simulation]"), 12, "[simulation]\nactive_rest_speed = 0.003");
  const Study f = load_study(write_file(dir, "fixed.toml", fixed));
  const StudyPlan fp = plan_study(f, {});
  EXPECT_EQ(study_run_inputs(f.designs[0], fp.gravities[0], fp.runs[0]).setup.bed.settle_speed, 0.002);
  EXPECT_EQ(study_run_inputs(f.designs[0], fp.gravities[0], fp.runs[0]).setup.model.settings.active_rest_speed, 0.003);
}

// ---------------------------------------------------------------------------------------------
// End to end: 2 speeds x Earth and Moon, speeds scaled, two beds.

TEST(StudyRun, TinyCraftAtTwoSpeedsOnEarthAndTheMoon) {
  const std::string dir = scratch_dir("run");
  const Study s = load_study(write_file(dir, "craft.toml", craft_config(R"([study]
rpm = [30, 60]
gravity = ["earth", "moon"]
scale_speed_with_gravity = true
)")));
  StudyOptions o;
  testing::internal::CaptureStderr();
  const nlohmann::json result = study_json(run_study(s, o));
  const std::string progress = testing::internal::GetCapturedStderr();
  ASSERT_EQ(result["failed_runs"].get<std::size_t>(), 0u) << result.dump(1);
  // The study's own progress after each run: runs done, and the time the rest take.
  EXPECT_NE(progress.find("study: 1 of 4 runs done in "), std::string::npos) << progress;
  EXPECT_NE(progress.find("study: 4 of 4 runs done in "), std::string::npos) << progress;
  EXPECT_NE(progress.find("left\n"), std::string::npos) << progress;
  // The predicted-against-simulated figure of the lunar comparison, unless matplotlib is absent
  // (then the study says why instead of failing).
  if (!result.contains("plot_note")) {
    ASSERT_EQ(result["plots"].size(), 1u);
    EXPECT_TRUE(std::filesystem::exists(result["plots"][0].get<std::string>()));
  }
  // Each run's time-series figure in its folder, or the note saying why there is none.
  for (const auto& r : result["runs"]) {
    const auto& v = r["vehicle"];
    if (v.contains("figure_note")) continue;
    ASSERT_TRUE(v.contains("figures")) << v.dump(1);
    EXPECT_TRUE(fs::exists(fs::path(r["folder"].get<std::string>()) / "vehicle_series.png"));
  }

  const scaling::CsvFile table = scaling::read_csv(result["table"].get<std::string>());
  EXPECT_EQ(table.header, study_columns(1));
  ASSERT_EQ(table.rows.size(), 4u);
  const double expected_rpm[] = {30, 60, 30 * std::sqrt(kQ), 60 * std::sqrt(kQ)};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& cells = table.rows[i].cells;
    ASSERT_EQ(cells.size(), table.header.size());
    EXPECT_EQ(cells[0], "craft");
    EXPECT_EQ(cells[1], i < 2 ? "earth" : "moon");
    EXPECT_EQ(cells[5], "ok");
    const auto bed_end = std::find(table.header.begin(), table.header.end(), "ended_at_bed_end");
    ASSERT_NE(bed_end, table.header.end());
    // No margin set: every run drove its whole time.
    EXPECT_EQ(cells[static_cast<std::size_t>(bed_end - table.header.begin())], "0");
    EXPECT_NEAR(std::stod(cells[4]), expected_rpm[i], 1e-9);
    // Every number is there and finite (a wheel has a no-slip speed and a slip), except RFT's
    // columns, empty for a wheel (RFT beside a run is for screw crafts).
    for (std::size_t c = 2; c < cells.size(); ++c) {
      if (c == 5) continue;
      if (table.header[c].rfind("rft_", 0) == 0 || table.header[c] == "weight_N") {
        EXPECT_TRUE(cells[c].empty()) << table.header[c] << " row " << i;
        continue;
      }
      ASSERT_FALSE(cells[c].empty()) << table.header[c] << " row " << i;
      EXPECT_TRUE(std::isfinite(std::stod(cells[c]))) << table.header[c];
    }
    // Total power of the one motor is that motor's power; no-slip speed is omega R at the
    // measured wheel speed, near the set one.
    EXPECT_EQ(cells[11], cells[12]);
    const double set = expected_rpm[i] * 2 * kPi / 60 * 0.01;
    EXPECT_NEAR(std::stod(cells[7]), set, 0.1 * set);
    // No sign on the mean power: in these short runs the wheel has barely landed (slip ~0.95)
    // and the mean is noise of either sign, ~1e-5 W on the Moon and ~2e-4 W on Earth (a
    // round-off-level change to the wall contacts turned the Earth 30 rpm row's +1e-4 W into
    // -2e-4 W). Power under load is checked by the servo tests (vehicle_test.cpp).
    EXPECT_LT(std::abs(std::stod(cells[11])), 0.01);
  }
  // One bed per gravity: built once at each, under that gravity, and reused by the next speed.
  const auto& runs = result["runs"];
  EXPECT_EQ(runs[0]["bed_file"], runs[1]["bed_file"]);
  EXPECT_EQ(runs[2]["bed_file"], runs[3]["bed_file"]);
  EXPECT_NE(runs[0]["bed_file"], runs[2]["bed_file"]);
  for (int i : {0, 2}) {
    const CheckpointData bed = load_checkpoint(runs[i]["bed_file"].get<std::string>());
    const nlohmann::json meta = nlohmann::json::parse(bed.metadata_json);
    EXPECT_NE(meta["config_hash"].get<std::string>().find(i == 0 ? "g=9.81" : "g=1.62"), std::string::npos);
    EXPECT_GT(bed.state.body_count(), 300u);
    // The bed stores its inputs (checked when the next speed reuses it): this gravity's.
    ASSERT_TRUE(meta.contains("bed_inputs"));
    EXPECT_NEAR(meta["bed_inputs"]["simulation"]["gravity_m_s2"][2].get<double>(), i == 0 ? -9.81 : -1.62, 1e-12);
  }
  // Each run has its own folder with its series and summary.
  for (const auto& r : runs) EXPECT_TRUE(fs::exists(fs::path(r["folder"].get<std::string>()) / "summary.json"));

  // The law beside the runs: two rows for the Moon at the law's speeds, errors as defined.
  const auto& cmp = result["scaling_comparison"];
  ASSERT_EQ(cmp["entries"].size(), 1u);
  const auto& e = cmp["entries"][0];
  EXPECT_EQ(e["law"], "GSL");
  ASSERT_EQ(e["rows"].size(), 2u) << e.dump(1);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& r = e["rows"][i];
    EXPECT_NEAR(r["rpm"].get<double>(), expected_rpm[2 + i], 1e-9);
    const double pred = r["predicted_power_W"].get<double>(), sim = r["simulated_power_W"].get<double>();
    EXPECT_NEAR(pred, r["earth_power_W"].get<double>() * std::pow(kQ, 1.5), 1e-12 * std::abs(pred));
    EXPECT_NEAR(r["power_error"].get<double>(), (sim - pred) / pred, 1e-12);
    // Two speeds per gravity: the fits pass through the runs themselves.
    EXPECT_NEAR(sim, std::stod(table.rows[2 + i].cells[11]), 1e-9 * std::abs(sim));
    EXPECT_NEAR(r["earth_power_W"].get<double>(), std::stod(table.rows[i].cells[11]), 1e-9 * std::abs(sim));
    EXPECT_TRUE(std::isfinite(r["velocity_error"].get<double>()));
  }
  const scaling::CsvFile comparison = scaling::read_csv(result["comparison_table"].get<std::string>());
  EXPECT_EQ(comparison.header, scaling_comparison_columns());
  EXPECT_EQ(comparison.rows.size(), 2u);
  const nlohmann::json written = nlohmann::json::parse(read_text((fs::path(s.output) / "study.json").string()));
  EXPECT_EQ(written["runs"].size(), 4u);

  // --restart: every run has its checkpoint at the end, so each is only summarised again.
  StudyOptions again = o;
  again.run.restart = true;
  again.run_figures = false;
  const nlohmann::json second = study_json(run_study(s, again));
  ASSERT_EQ(second["runs"].size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& r = second["runs"][i];
    EXPECT_TRUE(r["restarted"].get<bool>());
    EXPECT_EQ(r["status"], "ok");
    EXPECT_EQ(r["simulated_s"], runs[i]["simulated_s"]);
    EXPECT_EQ(r["vehicle"]["velocity_m_s"], runs[i]["vehicle"]["velocity_m_s"]);
    EXPECT_EQ(r["vehicle"]["total_power_W"], runs[i]["vehicle"]["total_power_W"]);
  }
}

// A craft set down first and driven after start_time: simulated_s counts from the set-down,
// driven_s from the motors' start, which the lunar run's time factor stretches like the rest.
TEST(StudyMerge, AFileThatIsNoPointResultIsRefusedNamingWhatItIs) {
  const std::string dir = scratch_dir("merge_kind");
  const Study s = load_study(write_file(dir, "craft.toml", craft_config("[study]\nrpm = [30]\ngravity = [\"earth\"]\n")));
  const StudyPlan plan = plan_study(s, {});
  ASSERT_EQ(plan.runs.size(), 1u);
  fs::create_directories(plan.runs[0].folder);
  const std::string point = (fs::path(plan.runs[0].folder) / kStudyPointFile).string();
  StudyOptions o;
  o.merge = true;
  o.run.quiet = true;
  auto merge_error = [&](const std::string& text) {
    { std::ofstream(point) << text; }
    try {
      run_study(s, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // A run's summary.json copied into the point's place, and a point file of another kind.
  std::string msg = merge_error(R"({"job": "run", "status": "completed"})");
  EXPECT_NE(msg.find("not a study point's result (a \"run\" job's summary"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--point 0"), std::string::npos) << msg;
  msg = merge_error(R"({"kind": "bed"})");
  EXPECT_NE(msg.find("kind \"bed\""), std::string::npos) << msg;
}

TEST(StudyRun, DrivenTimeLeavesOutTheSettlingBeforeTheMotorsStart) {
  const std::string dir = scratch_dir("driven");
  std::string text = craft_config("[study]\nrpm = [30]\ngravity = [\"earth\", \"moon\"]\nscale_speed_with_gravity = true\n"
                                   "scale_time_with_gravity = true\n");
  const std::string ramp = "ramp_time = 0.002\n";
  ASSERT_NE(text.find(ramp), std::string::npos);
  text.replace(text.find(ramp), ramp.size(), ramp + "start_time = 0.01\n");
  const Study s = load_study(write_file(dir, "craft.toml", text));
  StudyOptions o;
  o.run.quiet = true;
  o.run_figures = false;
  const nlohmann::json result = study_json(run_study(s, o));
  ASSERT_EQ(result["failed_runs"].get<std::size_t>(), 0u) << result.dump(1);
  const scaling::CsvFile table = scaling::read_csv(result["table"].get<std::string>());
  ASSERT_EQ(table.rows.size(), 2u);
  const auto column = [&](const std::string& name) {
    const auto it = std::find(table.header.begin(), table.header.end(), name);
    EXPECT_NE(it, table.header.end()) << name;
    return static_cast<std::size_t>(it - table.header.begin());
  };
  const std::size_t simulated_col = column("simulated_s"), driven_col = column("driven_s");
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& run = result["runs"][i];
    const double time_factor = i == 0 ? 1.0 : std::sqrt(kStudyEarthGravity / kMoon);
    const double simulated = run["simulated_s"].get<double>(), driven = run["driven_s"].get<double>();
    EXPECT_NEAR(simulated, 0.03 * time_factor, 1e-4) << "the run's whole duration, set-down included";
    EXPECT_NEAR(driven, simulated - 0.01 * time_factor, 1e-12);
    EXPECT_NEAR(std::stod(table.rows[i].cells[driven_col]), driven, 1e-9);
    EXPECT_NEAR(std::stod(table.rows[i].cells[simulated_col]), simulated, 1e-9);
  }
}

// The active-region check: the slowest speed of each gravity again at 2d and at 0, on the same
// bed, after the study's own runs; kept out of study.csv and the laws, compared in
// active_check.csv against the run at d. Without an active region in the config it is refused.
TEST(StudyRun, ActiveRegionCheckRunsTheSlowestSpeedAtTwiceAndNoDistance) {
  const std::string dir = scratch_dir("active_check");
  std::string text = craft_config("[study]\nrpm = [60, 30]\ngravity = [\"earth\"]\nactive_check = true\n");
  try {
    plan_study(load_study(write_file(dir, "craft.toml", text)), {});
    ADD_FAILURE() << "active_check without an active region was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("active_check needs [simulation] active_distance > 0"), std::string::npos)
        << e.what();
  }
  text.replace(text.find("threads = 1"), 11, "threads = 1\nactive_distance = 0.008");
  const Study s = load_study(write_file(dir, "craft.toml", text));
  const StudyPlan plan = plan_study(s, {});
  ASSERT_EQ(plan.runs.size(), 4u);
  EXPECT_TRUE(plan.runs[0].active_variant.empty());
  EXPECT_TRUE(plan.runs[1].active_variant.empty());
  for (std::size_t k : {2u, 3u}) {
    const StudyRun& r = plan.runs[k];
    EXPECT_EQ(r.rpm, 30);  // the slowest
    EXPECT_EQ(r.bed_file, plan.runs[1].bed_file);
    EXPECT_NE(r.folder, plan.runs[1].folder);
    const StudyRunInputs in = study_run_inputs(s.designs[0], plan.gravities[0], r);
    EXPECT_EQ(in.setup.model.settings.active_distance, r.active_distance);
    EXPECT_NE(in.setup.config_hash, study_run_inputs(s.designs[0], plan.gravities[0], plan.runs[1]).setup.config_hash);
  }
  EXPECT_EQ(plan.runs[2].active_variant, "2d");
  EXPECT_DOUBLE_EQ(plan.runs[2].active_distance, 0.016);
  EXPECT_EQ(plan.runs[3].active_variant, "0");
  EXPECT_EQ(plan.runs[3].active_distance, 0.0);
  // The check's table from finished runs (the comparison alone, without running them).
  auto finished = [](const StudyRun& r, const std::string& variant, double v, double p, double sink) {
    StudyRunResult j;
    j.design = "craft";
    j.gravity = "earth";
    j.gravity_m_s2 = 9.81;
    j.rpm = r.rpm;
    j.ran = j.ok = true;
    j.wall_seconds = 1.0;
    j.frozen_grains = 7;
    j.active_distance = r.active_distance < 0 ? 0.008 : r.active_distance;
    j.active_check = variant;
    j.vehicle = VehicleResult{};
    j.vehicle->velocity = v;
    j.vehicle->total_power = p;
    j.vehicle->sinkage = sink;
    j.vehicle->steady = true;
    return j;
  };
  const std::vector<StudyRunResult> runs = {
      finished(plan.runs[0], "", 0.05, 0.5, 0.01), finished(plan.runs[1], "", 0.02, 0.2, 0.010),
      finished(plan.runs[2], "2d", 0.021, 0.19, 0.0105), finished(plan.runs[3], "0", 0.02, 0.22, 0.0112)};
  const nlohmann::json check = study_active_check(runs);
  ASSERT_EQ(check["entries"].size(), 2u);
  const auto& twice = check["entries"][0];
  EXPECT_NEAR(twice["velocity_change"].get<double>(), 0.05, 1e-12);
  EXPECT_NEAR(twice["power_change"].get<double>(), -0.05, 1e-12);
  EXPECT_NEAR(twice["sinkage_change_m"].get<double>(), 0.0005, 1e-12);
  EXPECT_NEAR(twice["reference_distance_m"].get<double>(), 0.008, 1e-15);
  EXPECT_NEAR(check["entries"][1]["power_change"].get<double>(), 0.1, 1e-12);
  // The laws see only the study's own runs.
  const std::vector<StudyPoint> points = study_points(runs);
  EXPECT_EQ(points.size(), 2u);
}

// End to end on the tiny craft: one speed, then the check's two runs; study.csv keeps the
// study's own run, active_check.csv the two against it.
TEST(StudyRun, ActiveRegionCheckEndToEnd) {
  const std::string dir = scratch_dir("active_check_run");
  std::string text = craft_config("[study]\nrpm = [30]\ngravity = [\"earth\"]\n");
  text.replace(text.find("threads = 1"), 11, "threads = 1\nactive_distance = 0.006");
  const Study s = load_study(write_file(dir, "craft.toml", text));
  StudyOptions o;
  o.run.quiet = true;
  o.run_figures = false;
  o.active_check = true;  // as --active-check
  const nlohmann::json result = study_json(run_study(s, o));
  ASSERT_EQ(result["failed_runs"].get<std::size_t>(), 0u) << result.dump(1);
  ASSERT_EQ(result["runs"].size(), 3u);
  EXPECT_GT(result["runs"][0]["frozen_grains"].get<long long>(), 0);  // the region freezes grains here
  EXPECT_EQ(result["runs"][2]["frozen_grains"].get<long long>(), 0);  // d = 0: none
  const scaling::CsvFile table = scaling::read_csv(result["table"].get<std::string>());
  EXPECT_EQ(table.rows.size(), 1u);
  const scaling::CsvFile check = scaling::read_csv(result["active_check_table"].get<std::string>());
  EXPECT_EQ(check.header, active_check_columns());
  ASSERT_EQ(check.rows.size(), 2u);
  EXPECT_EQ(check.rows[0].cells[3], "0.012");
  EXPECT_EQ(check.rows[1].cells[3], "0");
  for (const auto& row : check.rows) {
    EXPECT_EQ(row.cells[5], "ok");
    EXPECT_TRUE(std::isfinite(std::stod(row.cells[12]))) << "power_change";
  }
}

TEST(StudyRun, AFailedRunIsRecordedAndTheStudyGoesOn) {
  // The config's bed file is not a checkpoint, so its run fails at once; the design after it
  // (its own bed) still runs, and both are in the table.
  const std::string dir = scratch_dir("failure");
  write_file(dir, "junk.ckpt", "not a checkpoint");
  write_file(dir, "good.toml", craft_config(""));
  std::string broken = craft_config("[study]\nrpm = [30]\ngravity = [\"earth\"]\ndesigns = [\"good.toml\"]\n");
  broken.replace(broken.find("seed = 5"), 8, "seed = 5\nfile = \"junk.ckpt\"");
  const Study s = load_study(write_file(dir, "broken.toml", broken));
  StudyOptions o;
  o.run.quiet = true;
  o.run_figures = false;
  const nlohmann::json result = study_json(run_study(s, o));
  EXPECT_EQ(result["failed_runs"].get<std::size_t>(), 1u);
  ASSERT_EQ(result["runs"].size(), 2u);
  EXPECT_EQ(result["runs"][0]["status"], "failed");
  EXPECT_NE(result["runs"][0]["error"].get<std::string>().find("junk.ckpt"), std::string::npos)
      << result["runs"][0]["error"];
  EXPECT_EQ(result["runs"][1]["status"], "ok");
  const scaling::CsvFile table = scaling::read_csv(result["table"].get<std::string>());
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(table.rows[0].cells[0], "broken");
  EXPECT_EQ(table.rows[0].cells[5], "failed");
  EXPECT_TRUE(table.rows[0].cells[6].empty());  // no velocity for a failed run
  EXPECT_EQ(table.rows[1].cells[0], "good");
  EXPECT_EQ(table.rows[1].cells[5], "ok");
  EXPECT_TRUE(std::isfinite(std::stod(table.rows[1].cells[11])));
  // Earth only: the comparison says why it has nothing, in the JSON and the table.
  EXPECT_NE(result["scaling_comparison"]["notes"][0].get<std::string>().find("nothing to predict"), std::string::npos);
  EXPECT_NE(read_text(result["comparison_table"].get<std::string>()).find("# every run is at Earth gravity"),
            std::string::npos);
}

}  // namespace
}  // namespace helica

namespace helica {
namespace {

// ---------------------------------------------------------------------------------------------
// Design pairs (S3/S4/S5): the fixed-gravity law from a base design's runs against a companion's.

namespace pairs {

// GSL1G (rim radius 3.75 cm, 1.46 kg) and GSL2G (5 cm, 2.59 kg): r = 4/3, s = 2.59 / 1.46.
const StudyPairDesign kBase{"gsl1", scaling::VehicleKind::wheel, 0.0375, 1.46, {15, 30, 45, 60, 75},
                            {"rear", "front"}};
const StudyPairDesign kCompanion{"gsl2", scaling::VehicleKind::wheel, 0.05, 2.59, {13, 26, 39, 52, 65},
                                 {"rear", "front"}};

// Base power P(w) = 0.1 + 0.05 w, shared 40 / 60 % by the trailing / leading motor, velocity
// 0.03 w; the companion at w / sqrt(r) draws `factor` x the law's power (its leading motor
// `lead_factor` x), and moves at sqrt(r) x the base velocity.
std::vector<StudyPoint> points(double factor, double lead_factor) {
  const double r = 0.05 / 0.0375, s = 2.59 / 1.46;
  std::vector<StudyPoint> out;
  for (double rpm : kBase.earth_rpm) {
    const double w = rpm * 2 * kPi / 60;
    const double p = 0.1 + 0.05 * w, v = 0.03 * w;
    out.push_back({"gsl1", "earth", kStudyEarthGravity, rpm, p, v, true, {0.4 * p, 0.6 * p}});
    const double law = s * std::sqrt(r) * p;
    const double trail = 0.4 * law * factor, lead = 0.6 * law * factor * lead_factor;
    out.push_back({"gsl2", "earth", kStudyEarthGravity, rpm / std::sqrt(r), trail + lead, std::sqrt(r) * v, true,
                   {trail, lead}});
  }
  return out;
}

const std::vector<StudyGravity> kEarth = {{"earth", kStudyEarthGravity}};

}  // namespace pairs

TEST(StudyPairs, RunsThatFollowTheFixedGravityLawGiveTheLawsRatio) {
  const std::vector<StudySpec::Pair> pair = {{"gsl1", "gsl2", ""}};
  const nlohmann::json c =
      study_design_comparison(pairs::points(1.0, 1.0), pairs::kEarth, {pairs::kBase, pairs::kCompanion}, pair);
  ASSERT_EQ(c["entries"].size(), 1u);
  const auto& e = c["entries"][0];
  ASSERT_FALSE(e.contains("note")) << e.dump(1);
  EXPECT_EQ(e["law"], "GSL");
  const double law = 2.59 / 1.46 * std::sqrt(4.0 / 3.0);  // 2.0487, the study's "2.05"
  EXPECT_NEAR(e["law_factors"]["power"].get<double>(), law, 1e-12);
  EXPECT_NEAR(e["law_factors"]["velocity"].get<double>(), std::sqrt(4.0 / 3.0), 1e-12);
  // Total, motor1 and motor2, five base speeds each.
  ASSERT_EQ(e["rows"].size(), 15u);
  for (const auto& r : e["rows"]) {
    EXPECT_NEAR(r["power_ratio"].get<double>(), law, 1e-9) << r.dump();
    EXPECT_NEAR(r["power_error"].get<double>(), 0.0, 1e-9);
    EXPECT_NEAR(r["companion_rpm"].get<double>(), r["base_rpm"].get<double>() / std::sqrt(4.0 / 3.0), 1e-9);
    if (r["motor"] == "total") {
      EXPECT_NEAR(r["velocity_error"].get<double>(), 0.0, 1e-9);
    }
  }
  EXPECT_EQ(e["rows"][5]["motor"], "motor1");
  EXPECT_EQ(e["rows"][10]["companion_motor"], "front");
}

TEST(StudyPairs, ErrorsAreTotalAndPerMotorAndMissingRunsGiveNotes) {
  const std::vector<StudySpec::Pair> pair = {{"gsl1", "gsl2", ""}};
  // 10 % more power in all, the leading motor a further 20 %: total 1.1 (0.4 + 0.6 x 1.2) - 1.
  const nlohmann::json c =
      study_design_comparison(pairs::points(1.1, 1.2), pairs::kEarth, {pairs::kBase, pairs::kCompanion}, pair);
  const auto& rows = c["entries"][0]["rows"];
  EXPECT_NEAR(rows[0]["power_error"].get<double>(), 1.1 * (0.4 + 0.6 * 1.2) - 1, 1e-9);
  EXPECT_NEAR(rows[5]["power_error"].get<double>(), 0.1, 1e-9);         // trailing
  EXPECT_NEAR(rows[10]["power_error"].get<double>(), 1.1 * 1.2 - 1, 1e-9);  // leading
  // One companion speed only (13 rpm, the law's speed for the base's 15): that run against the
  // base's 15 rpm run, total and per motor, with the same errors as the fits gave.
  std::vector<StudyPoint> few;
  for (const auto& p : pairs::points(1.1, 1.2)) {
    if (p.design == "gsl1" || p.rpm < 20) few.push_back(p);
  }
  nlohmann::json n = study_design_comparison(few, pairs::kEarth, {pairs::kBase, pairs::kCompanion}, pair);
  ASSERT_FALSE(n["entries"][0].contains("note")) << n["entries"][0].dump(1);
  EXPECT_EQ(n["entries"][0]["method"], "matched runs");
  const auto& one = n["entries"][0]["rows"];
  ASSERT_EQ(one.size(), 3u);
  EXPECT_NEAR(one[0]["base_rpm"].get<double>(), 15.0, 1e-9);
  EXPECT_NEAR(one[0]["power_error"].get<double>(), 1.1 * (0.4 + 0.6 * 1.2) - 1, 1e-9);
  EXPECT_NEAR(one[1]["power_error"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(one[2]["power_error"].get<double>(), 1.1 * 1.2 - 1, 1e-9);
  EXPECT_NEAR(one[0]["velocity_error"].get<double>(), 0.0, 1e-9);
  // No companion run at all: a note, no rows, no exception.
  std::vector<StudyPoint> base_only;
  for (const auto& p : pairs::points(1.0, 1.0)) {
    if (p.design == "gsl1") base_only.push_back(p);
  }
  n = study_design_comparison(base_only, pairs::kEarth, {pairs::kBase, pairs::kCompanion}, pair);
  EXPECT_NE(n["entries"][0]["note"].get<std::string>().find("no finished runs"), std::string::npos);
  // A screw craft against a wheeled one is not a pair.
  StudyPairDesign screw = pairs::kCompanion;
  screw.kind = scaling::VehicleKind::screw;
  n = study_design_comparison(pairs::points(1.0, 1.0), pairs::kEarth, {pairs::kBase, screw}, pair);
  EXPECT_NE(n["entries"][0]["note"].get<std::string>().find("not both wheel or both screw"), std::string::npos);
}

TEST(StudyPairs, PerDesignSpeedsAndPairsFromTheConfig) {
  const std::string dir = scratch_dir("pairs");
  write_file(dir, "big.toml", craft_config("[study]\nrpm = [13, 26]\n", "-45"));
  write_file(dir, "nospeeds.toml", craft_config(""));
  const std::string main = craft_config(R"([study]
rpm = [15, 30, 45]
per_design_rpm = true
designs = ["big.toml"]
[[study.pairs]]
base = "craft"
companion = "big"
)");
  const Study s = load_study(write_file(dir, "craft.toml", main));
  ASSERT_TRUE(s.spec.per_design_rpm);
  ASSERT_EQ(s.spec.pairs.size(), 1u);
  EXPECT_EQ(s.spec.pairs[0].companion, "big");
  const StudyPlan plan = plan_study(s, {});
  ASSERT_EQ(plan.runs.size(), 5u);
  EXPECT_EQ(plan.design_rpm[1], (std::vector<double>{13, 26}));
  EXPECT_EQ(plan.runs[3].design, 1u);
  EXPECT_EQ(plan.runs[3].rpm, 13);
  // --rpm replaces every design's list.
  StudyOptions o;
  o.rpm = {20};
  EXPECT_EQ(plan_study(s, o).runs.size(), 2u);
  // A pair naming no design, a pair of one design, a design without its own speeds.
  std::string e = error_of(dir, main.substr(0, main.rfind("big")) + "bog\"\n");
  EXPECT_NE(e.find("names no design 'bog', did you mean 'big'?"), std::string::npos) << e;
  e = error_of(dir, main.substr(0, main.rfind("big")) + "craft\"\n");
  EXPECT_NE(e.find("is the base itself"), std::string::npos) << e;
  std::string without = main;
  without.replace(without.find("big.toml"), 8, "nospeeds.toml");
  without = without.substr(0, without.find("[[study.pairs]]"));
  e = error_of(dir, without);
  EXPECT_NE(e.find("per_design_rpm = true, but design"), std::string::npos) << e;
}

// ---------------------------------------------------------------------------------------------
// Replicates: runs on beds of other seeds, compared as means with their scatter.

// law_points of each replicate r with the lunar power factor moon_power[r] and the Earth power
// factor earth_power[r] (one speed list for all).
std::vector<StudyPoint> replicate_law_points(const std::vector<double>& earth_rpm, const std::vector<double>& moon_power,
                                             const std::vector<double>& earth_power) {
  std::vector<StudyPoint> out;
  for (std::size_t r = 0; r < moon_power.size(); ++r) {
    for (StudyPoint p : law_points(earth_rpm, moon_power[r], 1.0)) {
      if (p.gravity_label == "earth") p.power_W *= earth_power[r];
      p.replicate = r;
      out.push_back(p);
    }
  }
  return out;
}

double sample_sd(const std::vector<double>& x) {
  double m = 0, ss = 0;
  for (double v : x) m += v;
  m /= static_cast<double>(x.size());
  for (double v : x) ss += (v - m) * (v - m);
  return std::sqrt(ss / static_cast<double>(x.size() - 1));
}

TEST(StudyReplicates, TheMeansAreComparedWithTheScatterBeside) {
  const std::vector<std::pair<std::string, scaling::VehicleKind>> craft = {{"craft", scaling::VehicleKind::screw}};
  for (const std::vector<double>& rpm : {std::vector<double>{30, 75}, std::vector<double>{30}}) {
    // Lunar power 0, 10 and 20 % above the law on three beds, Earth the same on all: the means
    // miss by 10 %, the single replicates by 0 / 10 / 20 % (sd 0.1, standard error 0.1 / sqrt 3).
    nlohmann::json c = study_scaling_comparison(replicate_law_points(rpm, {1.0, 1.1, 1.2}, {1, 1, 1}), rpm, kEarthMoon,
                                                craft);
    EXPECT_EQ(c["replicates"], 3u);
    const auto& e = c["entries"][0];
    EXPECT_EQ(e["method"], rpm.size() > 1 ? "linear fits" : "matched runs");
    ASSERT_EQ(e["rows"].size(), rpm.size());
    for (const auto& r : e["rows"]) {
      EXPECT_EQ(r["replicates"], 3u);
      EXPECT_NEAR(r["power_error"].get<double>(), 0.1, 1e-12);
      EXPECT_NEAR(r["power_error_sd"].get<double>(), 0.1, 1e-12);
      EXPECT_NEAR(r["power_error_sem"].get<double>(), 0.1 / std::sqrt(3.0), 1e-12);
      EXPECT_NEAR(r["earth_power_W_sd"].get<double>(), 0.0, 1e-15);
      EXPECT_NEAR(r["simulated_power_W_sd"].get<double>(), 0.1 * r["predicted_power_W"].get<double>(), 1e-12);
      EXPECT_NEAR(r["velocity_error"].get<double>(), 0.0, 1e-12);
      EXPECT_NEAR(r["velocity_error_sd"].get<double>(), 0.0, 1e-12);
    }
    // Earth power 10 % low and high on two of the beds, the Moon on the law of the mean Earth
    // power: the means agree (error 0), each replicate misses by 1 / e - 1.
    c = study_scaling_comparison(replicate_law_points(rpm, {1, 1, 1}, {0.9, 1.0, 1.1}), rpm, kEarthMoon, craft);
    for (const auto& r : c["entries"][0]["rows"]) {
      EXPECT_NEAR(r["power_error"].get<double>(), 0.0, 1e-12);
      const double sd = sample_sd({1 / 0.9 - 1, 0.0, 1 / 1.1 - 1});
      EXPECT_NEAR(r["power_error_sd"].get<double>(), sd, 1e-12);
      EXPECT_NEAR(r["power_error_sem"].get<double>(), sd / std::sqrt(3.0), 1e-12);
      EXPECT_NEAR(r["earth_power_W_sd"].get<double>(), 0.1 * r["earth_power_W"].get<double>(), 1e-12);
    }
  }
  // A replicate whose lunar runs failed: the means of what finished, its rows from two beds.
  std::vector<StudyPoint> partial;
  for (const auto& p : replicate_law_points({30, 75}, {1.0, 1.1, 1.2}, {1, 1, 1})) {
    if (!(p.replicate == 2 && p.gravity_label == "moon")) partial.push_back(p);
  }
  const nlohmann::json c =
      study_scaling_comparison(partial, {30, 75}, kEarthMoon, {{"craft", scaling::VehicleKind::screw}});
  for (const auto& r : c["entries"][0]["rows"]) {
    EXPECT_EQ(r["replicates"], 2u);
    EXPECT_NEAR(r["power_error"].get<double>(), 0.05, 1e-12);
    EXPECT_NEAR(r["power_error_sem"].get<double>(), sample_sd({0.0, 0.1}) / std::sqrt(2.0), 1e-12);
  }
  // One replicate: no scatter, as before.
  const nlohmann::json one = study_scaling_comparison(replicate_law_points({30, 75}, {1.1}, {1}), {30, 75}, kEarthMoon,
                                                      {{"craft", scaling::VehicleKind::screw}});
  EXPECT_FALSE(one.contains("replicates"));
  EXPECT_FALSE(one["entries"][0]["rows"][0].contains("power_error_sd"));
}

TEST(StudyReplicates, DesignPairsAreComparedAsMeansWithTheScatterBeside) {
  // The companion at the law's power on one bed and 20 % above it on the other.
  std::vector<StudyPoint> points;
  for (std::size_t r = 0; r < 2; ++r) {
    for (StudyPoint p : pairs::points(r == 0 ? 1.0 : 1.2, 1.0)) {
      p.replicate = r;
      points.push_back(p);
    }
  }
  const nlohmann::json c = study_design_comparison(points, pairs::kEarth, {pairs::kBase, pairs::kCompanion},
                                                   {{"gsl1", "gsl2", ""}});
  EXPECT_EQ(c["replicates"], 2u);
  const auto& rows = c["entries"][0]["rows"];
  ASSERT_EQ(rows.size(), 15u);
  for (const auto& r : rows) {
    EXPECT_EQ(r["replicates"], 2u) << r.dump();
    EXPECT_NEAR(r["power_error"].get<double>(), 0.1, 1e-9);
    EXPECT_NEAR(r["power_error_sd"].get<double>(), sample_sd({0.0, 0.2}), 1e-9);
    EXPECT_NEAR(r["power_error_sem"].get<double>(), 0.1, 1e-9);
    EXPECT_NEAR(r["base_power_W_sd"].get<double>(), 0.0, 1e-15);
  }
}

TEST(StudyReplicates, EachReplicateHasItsOwnSeedBedsAndFolders) {
  const std::string dir = scratch_dir("replicates_plan");
  const Study s = load_study(write_file(dir, "craft.toml", craft_config(R"([study]
rpm = [30, 75]
gravity = ["earth", "moon"]
replicates = 3
)")));
  EXPECT_EQ(s.spec.replicates, 3);
  const StudyPlan plan = plan_study(s, {});
  ASSERT_EQ(plan.replicates, 3u);
  ASSERT_EQ(plan.runs.size(), 3u * 2u * 2u);
  std::set<std::string> folders, beds;
  for (std::size_t i = 0; i < plan.runs.size(); ++i) {
    const StudyRun& r = plan.runs[i];
    // Replicate by replicate: a study cut short has whole replicates.
    EXPECT_EQ(r.replicate, i / 4);
    EXPECT_EQ(r.bed_seed, 5u + r.replicate);  // the tiny bed's seed is 5
    EXPECT_EQ(fs::path(r.folder).filename(), fmt::format("seed_{}", r.bed_seed));
    folders.insert(r.folder);
    beds.insert(r.bed_file);
    const StudyRunInputs in = study_run_inputs(s.designs[0], plan.gravities[r.gravity], r);
    EXPECT_EQ(in.setup.bed.seed, r.bed_seed);
    EXPECT_EQ(in.setup.bed.file, r.bed_file);
  }
  EXPECT_EQ(folders.size(), plan.runs.size());
  EXPECT_EQ(beds.size(), 3u * 2u);  // one per seed and gravity, shared by the speeds
  // Replicate 0 keeps the config's own beds; the others add their seed to the name.
  EXPECT_EQ(plan.runs[0].bed_file, s.designs[0].setup.bed.file);
  EXPECT_EQ(fs::path(plan.runs[2].bed_file).filename(), "bed_moon.ckpt");
  EXPECT_EQ(fs::path(plan.runs[4].bed_file).filename(), "bed_seed6.ckpt");
  EXPECT_EQ(fs::path(plan.runs[10].bed_file).filename(), "bed_moon_seed7.ckpt");
  // Other seeds are other bed inputs (a bed file of one seed is never reused for another), and
  // the runs' hashes differ (no restart across replicates).
  const auto inputs = [&](std::size_t i) {
    return bed_inputs_json(study_run_inputs(s.designs[0], plan.gravities[plan.runs[i].gravity], plan.runs[i]).setup);
  };
  EXPECT_NE(inputs(0), inputs(4));
  EXPECT_EQ(inputs(0), inputs(1));
  EXPECT_NE(study_run_inputs(s.designs[0], plan.gravities[0], plan.runs[0]).setup.config_hash,
            study_run_inputs(s.designs[0], plan.gravities[0], plan.runs[4]).setup.config_hash);
  // --replicates replaces [study]'s; one replicate keeps the old folders.
  StudyOptions o;
  o.replicates = 1;
  const StudyPlan single = plan_study(s, o);
  ASSERT_EQ(single.runs.size(), 4u);
  EXPECT_EQ(fs::path(single.runs[0].folder).filename(), "rpm_30");
  // Out of range.
  for (const char* bad : {"0", "101", "\"3\"", "2.5"}) {
    const std::string e = error_of(dir, craft_config(fmt::format("[study]\nrpm = [30]\nreplicates = {}\n", bad)));
    EXPECT_NE(e.find("key 'replicates'"), std::string::npos) << bad << " -> " << e;
  }
}

TEST(StudyReplicates, TinyCraftOnTwoBedSeedsAtEarthAndTheMoon) {
  const std::string dir = scratch_dir("replicates_run");
  const Study s = load_study(write_file(dir, "craft.toml", craft_config(R"([study]
rpm = [30]
gravity = ["earth", "moon"]
scale_speed_with_gravity = true
replicates = 2
)")));
  StudyOptions o;
  o.run.quiet = true;
  o.run_figures = false;
  const nlohmann::json result = study_json(run_study(s, o));
  ASSERT_EQ(result["failed_runs"].get<std::size_t>(), 0u) << result.dump(1);
  EXPECT_EQ(result["replicates"], 2u);
  const auto& runs = result["runs"];
  ASSERT_EQ(runs.size(), 4u);
  // The two seeds settle different beds (same inputs but the seed): the grains differ.
  const CheckpointData a = load_checkpoint(runs[0]["bed_file"].get<std::string>());
  const CheckpointData b = load_checkpoint(runs[2]["bed_file"].get<std::string>());
  EXPECT_EQ(runs[2]["bed_seed"], 6u);
  EXPECT_EQ(nlohmann::json::parse(b.metadata_json)["bed_inputs"]["bed"]["seed"], 6u);
  ASSERT_GT(a.state.body_count(), 0u);
  EXPECT_GT((a.state.body_x[0] - b.state.body_x[0]).norm(), 0.0);
  // study.csv: one row per run with its replicate and seed.
  const scaling::CsvFile table = scaling::read_csv(result["table"].get<std::string>());
  ASSERT_EQ(table.rows.size(), 4u);
  const std::size_t seed_column = static_cast<std::size_t>(
      std::find(table.header.begin(), table.header.end(), "bed_seed") - table.header.begin());
  ASSERT_LT(seed_column, table.header.size());
  EXPECT_EQ(table.header[seed_column], "bed_seed");
  EXPECT_EQ(table.rows[0].cells[seed_column], "5");
  EXPECT_EQ(table.rows[3].cells[seed_column], "6");
  // The comparison of the means, the lunar power mean over both seeds.
  const auto& e = result["scaling_comparison"]["entries"][0];
  ASSERT_EQ(e["rows"].size(), 1u) << e.dump(1);
  const auto& r = e["rows"][0];
  EXPECT_EQ(r["replicates"], 2u);
  const double moon_mean =
      0.5 * (runs[1]["vehicle"]["total_power_W"].get<double>() + runs[3]["vehicle"]["total_power_W"].get<double>());
  EXPECT_NEAR(r["simulated_power_W"].get<double>(), moon_mean, 1e-12 * std::abs(moon_mean) + 1e-300);
  EXPECT_TRUE(r.contains("power_error_sem"));
  const scaling::CsvFile comparison = scaling::read_csv(result["comparison_table"].get<std::string>());
  EXPECT_EQ(comparison.header, scaling_comparison_columns());
  ASSERT_EQ(comparison.rows.size(), 1u);
  // The figure is drawn (or matplotlib is missing), and its data carry the means' standard
  // errors as error bars: sd / sqrt(2).
  if (result.contains("plot_note")) {
    EXPECT_NE(result["plot_note"].get<std::string>().find("matplotlib"), std::string::npos) << result["plot_note"];
  } else {
    ASSERT_EQ(result["plots"].size(), 1u);
    EXPECT_TRUE(fs::exists(result["plots"][0].get<std::string>()));
  }
  const scaling::CsvFile figure = scaling::read_csv((fs::path(s.output) / "scaling_craft_moon.csv").string());
  ASSERT_EQ(figure.header.back(), "actual_error");
  ASSERT_FALSE(figure.rows.empty());
  EXPECT_EQ(figure.rows[0].cells[0], "power");
  EXPECT_NEAR(std::stod(figure.rows[0].cells.back()), r["simulated_power_W_sd"].get<double>() / std::sqrt(2.0),
              1e-9 * r["simulated_power_W_sd"].get<double>());
}

}  // namespace
}  // namespace helica

namespace helica {
namespace {

// ---------------------------------------------------------------------------------------------
// The runs shared among ranks: every run exactly once, the longest first to the least loaded.

StudyPlan plan_of_durations(const std::vector<double>& durations) {
  StudyPlan plan;
  for (double d : durations) {
    StudyRun r;
    r.duration = d;
    plan.runs.push_back(r);
  }
  return plan;
}

TEST(StudyRanks, EachRunGoesToOneRankLongestFirstToTheLeastLoaded) {
  // Three Earth runs of 0.6 s and three lunar runs of 1.476 s (time scaled x 2.461) on 2 ranks:
  // two lunar runs (2.952 s) on one, the rest (3.276 s) on the other, where taking every other
  // run would load one rank with 3.552 s.
  const StudyPlan study = plan_of_durations({0.6, 0.6, 0.6, 1.476, 1.476, 1.476});
  EXPECT_EQ(study_points_of_rank(study, 0, 2), (std::vector<std::size_t>{3, 5}));
  EXPECT_EQ(study_points_of_rank(study, 1, 2), (std::vector<std::size_t>{0, 1, 2, 4}));
  // Any plan on 1 to 5 ranks: every run exactly once, each rank's in plan order, and no rank
  // more loaded than the least by more than the longest run (the greedy rule's bound).
  const StudyPlan mixed = plan_of_durations({1, 3, 2, 2, 5, 1, 1, 4, 0.5});
  for (int ranks = 1; ranks <= 5; ++ranks) {
    std::vector<int> owner(mixed.runs.size(), -1);
    std::vector<double> load(ranks, 0.0);
    for (int r = 0; r < ranks; ++r) {
      const std::vector<std::size_t> mine = study_points_of_rank(mixed, r, ranks);
      EXPECT_TRUE(std::is_sorted(mine.begin(), mine.end()));
      for (std::size_t i : mine) {
        EXPECT_EQ(owner[i], -1) << "run " << i << " twice";
        owner[i] = r;
        load[r] += mixed.runs[i].duration;
      }
    }
    for (std::size_t i = 0; i < owner.size(); ++i) EXPECT_NE(owner[i], -1) << "run " << i << " on no rank";
    EXPECT_LE(*std::max_element(load.begin(), load.end()) - *std::min_element(load.begin(), load.end()), 5.0)
        << ranks << " ranks";
  }
  // More ranks than runs: the extra ranks have none.
  EXPECT_TRUE(study_points_of_rank(study, 6, 7).empty());
}

}  // namespace
}  // namespace helica
