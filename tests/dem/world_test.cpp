// Engine-level checks: checkpoint round trip and corruption, determinism (repeat and thread
// count), contact history across neighbour rebuilds, settled-bed packing, config errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>

#include "core/error.hpp"
#include "dem/bed.hpp"
#include "dem/checkpoint.hpp"
#include "dem/setup.hpp"
#include "dem_test_util.hpp"
#include "io/config.hpp"
#include "../test_support.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

std::string scratch(const std::string& name) {
  const fs::path p = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "dem" / name;
  fs::create_directories(p.parent_path());
  return p.string();
}

// A small, fast bed config: 2 mm bispheres (or spheres) in a 1.6 cm box (about 300 grains).
std::string small_config(int threads = 1, const std::string& extra_sim = "", const std::string& shape = "bisphere") {
  return R"(
[medium]
material = "glass_beads"
shape = ")" + shape + "\"\n" + (shape == "bisphere" ? "aspect_ratio = 1.1\n" : "") + R"(
diameter = 0.002
size_sd = 0.0001
[container]
type = "box"
max = [0.016, 0.016, 0.05]
material = "abs"
[bed]
fill_height = 0.01
settle_time_max = 0.5
settle_drag_rate = 30.0
[simulation]
threads = )" + std::to_string(threads) + "\n" + extra_sim + "\n";
}

// Poured, not settled: 300 grains falling onto the floor for a few thousand steps.
DemWorld poured_world(int threads, const std::string& shape = "bisphere") {
  ConfigDocument doc = ConfigDocument::from_string(small_config(threads, "", shape), "small.toml");
  DemSetup s = read_dem_setup(doc);
  DemWorld w(s.model);
  DemSetup quick = s;
  quick.bed.settle_time_max = 0.002;  // insertion, the free fall from the lattice and a few milliseconds
  build_bed(w, quick);
  return w;
}

// A world with w's model but for `change` to its settings, starting from w's state.
DemWorld twin_with(const DemWorld& w, const std::function<void(DemSettings&)>& change) {
  DemModel model = w.model();
  change(model.settings);
  DemWorld twin(model);
  twin.set_state(w.state());
  return twin;
}

TEST(Determinism, RepeatedRunsAreBitIdentical) {
  DemWorld a = poured_world(1), b = poured_world(1);
  a.run(2000);
  b.run(2000);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  EXPECT_GT(a.stats().contacts, 100);
}

TEST(Determinism, RepeatedTwoThreadRunsAreBitIdentical) {
  DemWorld a = poured_world(2), b = poured_world(2);
  a.run(2000);
  b.run(2000);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
}

TEST(Determinism, ThreadsProvidedDoNotChangeTheResult) {
  // The force chunks (two per thread of the setting) are fixed by the setting and the neighbour
  // list; a team of two runs them in two contiguous runs, a team of one (a system below
  // min_grains_per_thread per thread) one after the other: the same sums, the same bits.
  DemWorld serial = poured_world(2);
  DemWorld team = twin_with(serial, [](DemSettings& s) { s.min_grains_per_thread = 1; });
  serial.run(1500);
  team.run(1500);
  EXPECT_EQ(serialize_state(serial.state()), serialize_state(team.state()));
  EXPECT_GT(serial.stats().contacts, 100);
}

TEST(Determinism, StepsInARowEqualStepsOneByOne) {
  // run() lets each step's finish make the next step's first kick and drift (step(true)); one
  // step() at a time makes them in their own walk. Spheres, and bispheres (whose two half kicks
  // and rotation are then one loop), a pour with rebuilds, one and two threads: the same bits.
  for (const std::string shape : {"sphere", "bisphere"}) {
  for (int threads : {1, 2}) {
    SCOPED_TRACE(shape + " on " + std::to_string(threads) + " threads");
    DemWorld in_a_row = poured_world(threads, shape);
    DemWorld one_by_one = twin_with(in_a_row, [](DemSettings&) {});
    const std::int64_t builds0 = in_a_row.state().neighbours.builds;
    // Every step but the last drifts the next one, except the steps that check the state.
    const std::int64_t s0 = in_a_row.state().step;
    const int every = in_a_row.model().settings.check_interval;
    const std::int64_t checked = (s0 + 1499) / every - s0 / every;
    const std::int64_t drifts0 = in_a_row.drifts_ahead();  // the pour's own
    in_a_row.run(1500);
    for (int k = 0; k < 1500; ++k) one_by_one.step();
    EXPECT_FALSE(in_a_row.drifted_ahead());
    EXPECT_EQ(in_a_row.drifts_ahead() - drifts0, 1499 - checked);
    EXPECT_GT(checked, 10);
    EXPECT_EQ(one_by_one.drifts_ahead(), 0);
    EXPECT_GT(in_a_row.state().neighbours.builds, builds0 + 1);
    EXPECT_GT(in_a_row.stats().contacts, 100);
    EXPECT_EQ(serialize_state(in_a_row.state()), serialize_state(one_by_one.state()));
    // Between step(true) and the next step the grains are half a step ahead: reading or
    // editing them is refused; the next step() completes the state.
    in_a_row.step(true);
    EXPECT_TRUE(in_a_row.drifted_ahead());
    EXPECT_THROW(in_a_row.stats(), std::logic_error);
    EXPECT_THROW(in_a_row.invalidate_neighbours(), std::logic_error);
    in_a_row.step();
    one_by_one.step();
    one_by_one.step();
    EXPECT_FALSE(in_a_row.drifted_ahead());
    EXPECT_EQ(serialize_state(in_a_row.state()), serialize_state(one_by_one.state()));
  }
  }
}

TEST(Determinism, ThreadCountChangesOnlyRoundOff) {
  // The fast kernel sums the loads at the seams between thread chunks in another order, so
  // one and two threads differ by round-off, which the chaotic dynamics then amplifies: after
  // 20 steps the positions still agree to far below a nanometre.
  DemWorld a = poured_world(1);
  DemWorld b = twin_with(a, [](DemSettings& s) { s.threads = 2; });
  a.run(20);
  b.run(20);
  double d = 0;
  for (std::size_t i = 0; i < a.state().body_count(); ++i) {
    d = std::max(d, (a.state().body_x[i] - b.state().body_x[i]).norm());
  }
  EXPECT_LT(d, 1e-12);
  EXPECT_EQ(a.state().body_id, b.state().body_id);
}

TEST(Checkpoint, RoundTripContinuesBitIdentically) {
  DemWorld a = poured_world(2);
  a.run(1500);
  const std::string path = scratch("roundtrip.ckpt");
  CheckpointData cp{a.state(), a.model().shapes, {"glass_beads", "abs"}, "{}", "", ""};
  save_checkpoint(path, cp);
  a.run(1500);
  CheckpointData loaded = load_checkpoint(path);
  DemWorld b(a.model());
  b.set_state(loaded.state);
  b.run(1500);
  EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  EXPECT_EQ(loaded.material_names, (std::vector<std::string>{"glass_beads", "abs"}));
  EXPECT_GT(a.state().neighbours.builds, 1);
}

// A run's checkpoint is streamed to the file from its own state (no copy of the state, no
// copy of the file in memory): the same bytes as the in-memory serialisation, verbatim.
TEST(Checkpoint, StreamedFileHoldsTheInMemorySerialisation) {
  DemWorld a = poured_world(2);
  a.run(300);
  const std::string copied = scratch("copied.ckpt"), streamed = scratch("streamed.ckpt");
  save_checkpoint(copied, CheckpointData{a.state(), a.model().shapes, {"glass_beads", "abs"}, "{\"k\":1}", "xyz", ""});
  save_checkpoint(streamed, a.state(), a.model().shapes, {"glass_beads", "abs"}, "{\"k\":1}", "xyz");
  auto bytes_of = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string file = bytes_of(streamed);
  EXPECT_TRUE(file == bytes_of(copied));
  const std::string state = serialize_state(a.state());
  ASSERT_GT(state.size(), 100000u);
  // magic, version, size, payload (shapes, names, metadata, state, coupling, job), checksum
  const std::size_t at = file.find(state);
  ASSERT_NE(at, std::string::npos);
  // The coupling string (size, "xyz"), the empty job string (size), the sum.
  EXPECT_EQ(file.size(), at + state.size() + 8 + 3 + 8 + 8);
  EXPECT_EQ(file.compare(at + state.size() + 8, 3, "xyz"), 0);
  const CheckpointData loaded = load_checkpoint(streamed);
  EXPECT_TRUE(serialize_state(loaded.state) == state);
  EXPECT_EQ(loaded.metadata_json, "{\"k\":1}");
  EXPECT_EQ(loaded.coupling_state, "xyz");
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, StateWithoutBuildPositionsIsRefused) {
  // A valid neighbour list needs a build position per sphere (the rebuild trigger and the force
  // chunks' split read them).
  DemWorld a = poured_world(1);
  DemState state = a.state();
  ASSERT_TRUE(state.neighbours.valid);
  state.neighbours.position_at_build.pop_back();
  DemWorld b(a.model());
  EXPECT_NE(error_of([&] { b.set_state(state); }).find("neighbour list does not match the particle arrays"),
            std::string::npos);
}

TEST(Checkpoint, CorruptTruncatedAndForeignFilesAreRefused) {
  DemWorld a = poured_world(1);
  const std::string path = scratch("corrupt.ckpt");
  save_checkpoint(path, {a.state(), a.model().shapes, {"glass_beads", "abs"}, "{}", "", ""});
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto write = [&](const std::string& p, const std::string& b) {
    std::ofstream out(p, std::ios::binary);
    out << b;
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  write(scratch("flipped.ckpt"), flipped);
  EXPECT_NE(error_of([&] { load_checkpoint(scratch("flipped.ckpt")); }).find("checksum mismatch"), std::string::npos);
  write(scratch("short.ckpt"), bytes.substr(0, bytes.size() - 100));
  EXPECT_NE(error_of([&] { load_checkpoint(scratch("short.ckpt")); }).find("truncated"), std::string::npos);
  write(scratch("foreign.ckpt"), "hello world, not a checkpoint at all");
  EXPECT_NE(error_of([&] { load_checkpoint(scratch("foreign.ckpt")); }).find("not a Helica checkpoint"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load_checkpoint(scratch("missing.ckpt")); }).find("cannot open"), std::string::npos);
  EXPECT_FALSE(testing_support::temporary_left_beside(path));  // atomic write left no temporary behind
}

// A file with a valid checksum whose body entries point outside the sphere arrays (made by a
// bug or on purpose) is refused when read, before any array is indexed with them.
TEST(Checkpoint, BodyEntriesOutsideTheSphereArraysAreRefused) {
  DemWorld a = poured_world(1);
  ASSERT_GT(a.state().body_count(), 2u);
  const auto refusal = [&](const std::function<void(DemState&)>& damage) {
    DemState s = a.state();
    damage(s);
    const std::string path = scratch("damaged_bodies.ckpt");
    save_checkpoint(path, {s, a.model().shapes, {"glass_beads", "abs"}, "{}", "", ""});
    return error_of([&] { load_checkpoint(path); });
  };
  EXPECT_NE(refusal([](DemState& s) { s.body_first_sphere[1] = 4000000000u; }).find("body 1 refers to spheres outside"),
            std::string::npos);
  EXPECT_NE(refusal([](DemState& s) { s.body_sphere_count.back() = 4000000000u; }).find("refers to spheres outside"),
            std::string::npos);
  EXPECT_NE(refusal([](DemState& s) { s.body_sphere_count[0] = 0; }).find("body 0 refers to spheres outside"),
            std::string::npos);
  EXPECT_NE(refusal([](DemState& s) { std::swap(s.body_first_sphere[0], s.body_first_sphere[1]); })
                .find("and its spheres do not match"),
            std::string::npos);
  EXPECT_NE(refusal([](DemState& s) {
              auto& st = s.neighbours.pair_start;
              st[1] = st[2] + 1;
            }).find("neighbour list offsets run backwards"),
            std::string::npos);
  EXPECT_EQ(refusal([](DemState&) {}), "");  // the undamaged state loads
}

// Two spheres pressed together and sheared slowly: the tangential spring must not reset
// when the neighbour list is rebuilt (tiny skin -> rebuilds every few steps).
Vec3 sheared_pair_force(double skin, std::int64_t* builds) {
  DemModel m = test::simple_model(7e7, 0.24, 2500, 0.5, 0.5, 0.0, 2e-7, Vec3::Zero());
  m.settings.skin = skin;
  m.shapes.push_back(sphere_shape(0.002));
  DemWorld w(std::move(m));
  w.add_body(0, 1.0, 0, Vec3(0, 0, 0));
  w.add_body(0, 1.0, 0, Vec3(0.00199, 0, 0), Quat::Identity(), Vec3(0, 0.01, 0));
  // Hold the pair: undo the contact forces by resetting velocities each step (kinematic drive).
  for (int i = 0; i < 1500; ++i) {
    w.step();
    DemState s = w.state();
    s.body_v[0].setZero();
    s.body_v[1] = Vec3(0, 0.01, 0);
    s.body_w[0].setZero();
    s.body_w[1].setZero();
    s.body_x[0].setZero();
    s.body_x[1].x() = 0.00199;
    w.set_state(std::move(s));
  }
  *builds = w.state().neighbours.builds;
  return w.state().body_force[1];
}

TEST(ContactHistory, SurvivesNeighbourRebuilds) {
  std::int64_t many = 0, few = 0;
  // 3 um of shear stays below the Coulomb limit, so the spring force carries the history.
  const Vec3 f_rebuilt = sheared_pair_force(5e-8, &many);
  const Vec3 f_kept = sheared_pair_force(1e-3, &few);
  EXPECT_GT(many, 50);
  EXPECT_EQ(few, 1);
  EXPECT_GT(std::abs(f_kept.y()), 1e-3);  // a real tangential force built up
  EXPECT_LT(std::abs(f_kept.y()), 0.9 * 0.5 * std::abs(f_kept.x()));  // below mu |F_n|: not sliding
  EXPECT_NEAR(f_rebuilt.y(), f_kept.y(), 1e-12 * std::abs(f_kept.y()) + 1e-18);
  EXPECT_NEAR(f_rebuilt.x(), f_kept.x(), 1e-12 * std::abs(f_kept.x()));
}

TEST(Bed, MonodisperseFrictionalSpheresPackAtRandomPackingFraction) {
  // SPEC section 2: a settled bed of monodisperse frictional spheres reaches 0.57-0.64.
  const std::string cfg = R"(
[materials.grain]
density = 2500.0
youngs_modulus = 1.0e7
poisson_ratio = 0.25
[interactions.grain-grain]
restitution = 0.5
friction = 0.5
rolling_friction = 0.0
[interactions.grain-abs]
restitution = 0.5
friction = 0.5
rolling_friction = 0.0
[medium]
material = "grain"
shape = "sphere"
diameter = 0.002
[container]
type = "box"
max = [0.024, 0.024, 0.08]
material = "abs"
[bed]
fill_height = 0.02
settle_time_max = 1.0
settle_drag_rate = 20.0
[simulation]
threads = 2
)";
  ConfigDocument doc = ConfigDocument::from_string(cfg, "pack.toml");
  DemSetup s = read_dem_setup(doc);
  DemWorld w(s.model);
  const BedReport r = build_bed(w, s);
  EXPECT_TRUE(r.settled);
  EXPECT_GT(r.grains, 1000u);
  EXPECT_GE(r.solid_fraction, 0.57);
  EXPECT_LE(r.solid_fraction, 0.64);
  EXPECT_NEAR(r.bulk_density, 2500 * r.solid_fraction, 1e-9);
  EXPECT_NEAR(r.surface_mean, 0.02, 0.003);
  EXPECT_LT(r.surface_roughness, 0.002);
}

TEST(Config, BadInputsGiveClearErrors) {
  auto err = [](const std::string& text) {
    return error_of([&] {
      ConfigDocument doc = ConfigDocument::from_string(text, "bad.toml");
      read_dem_setup(doc);
    });
  };
  const std::string base = small_config();
  // Misspelled key, with file, line and suggestion.
  std::string e = err(base + "durration = 1.0\n");
  EXPECT_NE(e.find("bad.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'duration'"), std::string::npos) << e;
  // Unsafe time step refused with the bound, accepted when forced.
  e = err(base + "time_step = 2.0e-5\n");
  EXPECT_NE(e.find("safe bound is 40 %"), std::string::npos) << e;
  EXPECT_EQ(err(base + "time_step = 2.0e-5\nallow_unsafe_time_step = true\n"), "");
  // Force kernel names.
  e = err(base + "force_kernel = \"quick\"\n");
  EXPECT_NE(e.find("unknown force kernel 'quick' (fast, reference)"), std::string::npos) << e;
  EXPECT_EQ(err(base + "force_kernel = \"reference\"\n"), "");
  // Partner prefetch settings.
  e = err(base + "prefetch = \"always\"\n");
  EXPECT_NE(e.find("unknown prefetch setting 'always' (auto, on, off)"), std::string::npos) << e;
  EXPECT_EQ(err(base + "prefetch = \"off\"\n"), "");
  // Out-of-range material values.
  e = err("[materials.x]\ndensity = 1000.0\nyoungs_modulus = 1e7\npoisson_ratio = 0.6\n" + base);
  EXPECT_NE(e.find("poisson_ratio"), std::string::npos) << e;
  e = err("[interactions.glass_beads-glass_beads]\nrestitution = 1.5\n" + base);
  EXPECT_NE(e.find("restitution"), std::string::npos) << e;
  EXPECT_NE(e.find("(0, 1]"), std::string::npos) << e;
  // Unknown material and shape names.
  e = err(std::string(base).replace(base.find("\"glass_beads\""), 13, "\"glas_beads\""));
  EXPECT_NE(e.find("did you mean 'glass_beads'"), std::string::npos) << e;
  e = err(std::string(base).replace(base.find("\"bisphere\""), 10, "\"cube\""));
  EXPECT_NE(e.find("unknown shape 'cube'"), std::string::npos) << e;
  // A grain size in millimetres by mistake.
  e = err(std::string(base).replace(base.find("0.002"), 5, "2.0"));
  EXPECT_NE(e.find("SI units"), std::string::npos) << e;
  // Fill height outside the container.
  e = err(std::string(base).replace(base.find("fill_height = 0.01"), 18, "fill_height = 0.09"));
  EXPECT_NE(e.find("fill_height"), std::string::npos) << e;
  // Missing interaction for a user material.
  e = err("[materials.sand]\ndensity = 2650.0\nyoungs_modulus = 7e7\npoisson_ratio = 0.25\n" +
          std::string(base).replace(base.find("\"glass_beads\""), 13, "\"sand\""));
  EXPECT_NE(e.find("no interaction defined for 'sand'-'sand'"), std::string::npos) << e;
}

TEST(Failure, ExplodingParticleStopsWithDiagnostic) {
  DemModel m = test::simple_model(7e7, 0.24, 2500, 0.5, 0.5, 0.0, 1e-5, Vec3::Zero());
  m.shapes.push_back(sphere_shape(0.002));
  m.settings.max_overlap_ratio = 0.05;
  DemWorld w(std::move(m));
  w.add_body(0, 1.0, 0, Vec3(0, 0, 0));
  w.add_body(0, 1.0, 0, Vec3(0.0025, 0, 0), Quat::Identity(), Vec3(-50, 0, 0));  // absurd impact speed
  const std::string e = error_of([&] { w.run(100); });
  EXPECT_NE(e.find("overlap"), std::string::npos) << e;
  EXPECT_NE(e.find("sphere id"), std::string::npos) << e;

  DemModel m2 = test::simple_model(7e7, 0.24, 2500, 0.5, 0.5, 0.0, 1e-5, Vec3::Zero());
  m2.shapes.push_back(sphere_shape(0.002));
  m2.settings.domain_lo = Vec3::Constant(-0.1);
  m2.settings.domain_hi = Vec3::Constant(0.1);
  m2.settings.check_interval = 1;
  DemWorld w2(std::move(m2));
  w2.add_body(0, 1.0, 0, Vec3(0.0, 0, 0), Quat::Identity(), Vec3(100, 0, 0));
  const std::string e2 = error_of([&] { w2.run(1000); });
  EXPECT_NE(e2.find("left the domain"), std::string::npos) << e2;
  EXPECT_NE(e2.find("particle id 0"), std::string::npos) << e2;
}

}  // namespace
}  // namespace helica
