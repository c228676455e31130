// `helica bench` driven in-process on a tiny bed: a relaxed state saved after the warm-up and
// reused, and the refusals of a state that does not fit the bench's settings.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "dem/checkpoint.hpp"

namespace helica::cli {
namespace {

namespace fs = std::filesystem;

int run_bench(std::vector<std::string> args) {
  CLI::App app{"helica"};
  app.require_subcommand(1);
  CommandSet commands;
  register_dem_commands(app, commands);
  args.insert(args.begin(), {"helica", "bench"});
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), const_cast<char**>(argv.data()));
  return commands.run_parsed();
}

class BenchCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "bench_cli" /
          ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir);
    fs::create_directories(dir);
    // 6 x 6 x 4 grains of 2 mm on a 2.1 mm lattice in an 8 x 8 mm box (LAMMPS atom_style sphere).
    std::ofstream out(path("bed.data"));
    out << "tiny bed\n\n144 atoms\n1 atom types\n\n0 0.0126 xlo xhi\n0 0.0126 ylo yhi\n0 0.01 zlo zhi\n\n"
           "Atoms # sphere\n\n";
    int id = 1;
    for (int k = 0; k < 4; ++k) {
      for (int j = 0; j < 6; ++j) {
        for (int i = 0; i < 6; ++i) {
          out << id++ << " 1 0.002 2500 " << 0.00105 + 0.0021 * i << ' ' << 0.00105 + 0.0021 * j << ' '
              << 0.00105 + 0.0021 * k << " 0 0 0\n";
        }
      }
    }
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string path(const std::string& name) const { return (dir / name).string(); }
  fs::path dir;
};

TEST_F(BenchCli, SavedStateIsReusedAndMustFitTheBench) {
  const std::string state = path("relaxed.ckpt");
  ASSERT_EQ(run_bench({"--data", path("bed.data"), "--shape", "bisphere", "--warmup", "30", "--steps", "5",
                       "--relax-drag", "50", "--save-state", state}),
            0);
  const CheckpointData saved = load_checkpoint(state);
  ASSERT_EQ(saved.state.body_count(), 144u);
  EXPECT_EQ(saved.state.sphere_count(), 288u);
  EXPECT_EQ(saved.state.step, 30);  // after the warm-up, before the timed steps
  EXPECT_EQ(saved.shapes.at(0).name, "bisphere");
  EXPECT_TRUE(saved.state.neighbours.valid);

  EXPECT_EQ(run_bench({"--data", path("bed.data"), "--shape", "bisphere", "--warmup", "0", "--steps", "5",
                       "--start-state", state}),
            0);
  // Another shape, skin or step than the state was made with is refused, naming the file.
  for (const auto& extra : std::vector<std::vector<std::string>>{
           {"--shape", "sphere"}, {"--shape", "bisphere", "--skin", "3e-4"}, {"--shape", "bisphere", "--dt", "4e-6"}}) {
    std::vector<std::string> args{"--data", path("bed.data"), "--warmup", "0", "--steps", "1", "--start-state", state};
    args.insert(args.end(), extra.begin(), extra.end());
    try {
      run_bench(args);
      ADD_FAILURE() << "accepted " << extra.back();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(state), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace helica::cli
