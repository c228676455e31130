#include "io/config.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "core/error.hpp"

namespace helica {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Config, ReadsTypedValues) {
  auto doc = ConfigDocument::from_string("a = 1.5\nb = 2\nc = 'x'\nv = [1, 2, 3]\n[t]\nd = true\n", "t.toml");
  const auto& r = doc.root();
  EXPECT_DOUBLE_EQ(r.require_double("a"), 1.5);
  EXPECT_DOUBLE_EQ(r.require_double("b"), 2.0);  // integers are accepted as numbers
  EXPECT_EQ(r.require_string("c"), "x");
  EXPECT_EQ(r.require_vec3("v"), Vec3(1, 2, 3));
  EXPECT_TRUE(r.require_table("t").get_bool("d", false));
  EXPECT_DOUBLE_EQ(r.get_double("missing", 7.0), 7.0);
}

TEST(Config, UnknownKeyNamesFileLineAndSuggestion) {
  auto doc = ConfigDocument::from_string("[sim]\ntime_step = 1e-6\ndurration = 2.0\n", "run.toml");
  auto sim = doc.root().require_table("sim");
  sim.get_double("time_step", 0);
  sim.get_double("duration", 1.0);
  const std::string msg = error_of([&] { sim.finish(); });
  EXPECT_NE(msg.find("run.toml:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'durration'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'duration'"), std::string::npos) << msg;
}

TEST(Config, AMissingRequiredKeyOrSectionNamesTheMisspellingBesideIt) {
  auto doc = ConfigDocument::from_string("[medum]\ndiamter = 0.002\n[bed]\nseed = 1\n", "m.toml");
  const auto& r = doc.root();
  const std::string section = error_of([&] { r.require_table("medium"); });
  EXPECT_NE(section.find("section is required but missing"), std::string::npos) << section;
  EXPECT_NE(section.find("'medum': a misspelling of 'medium'?"), std::string::npos) << section;
  const auto medium = r.require_table("medum");
  const std::string key = error_of([&] { medium.require_positive("diameter"); });
  EXPECT_NE(key.find("'diamter': a misspelling of 'diameter'?"), std::string::npos) << key;
  // A key already read is not offered, and nothing is offered when no key is close.
  const auto bed = r.require_table("bed");
  bed.get_int("seed", 0);
  const std::string far = error_of([&] { bed.require_double("seeds"); });
  EXPECT_NE(far.find("required but missing"), std::string::npos) << far;
  EXPECT_EQ(far.find("misspelling"), std::string::npos) << far;
}

TEST(Config, IntegersAreRangeCheckedBeforeTheyAreNarrowed) {
  auto doc = ConfigDocument::from_string("threads = 4294967297\nok = 7\n", "n.toml");
  const auto& r = doc.root();
  const std::string msg = error_of([&] { r.get_int_in_range("threads", 1, 1, 1024); });
  EXPECT_NE(msg.find("n.toml:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("must be in [1, 1024], got 4294967297"), std::string::npos) << msg;
  EXPECT_EQ(r.get_int_in_range("ok", 1, 1, 1024), 7);
  EXPECT_EQ(r.get_int_in_range("absent", 3, 1, 1024), 3);
}

TEST(Config, TypeAndRangeErrors) {
  auto doc = ConfigDocument::from_string("x = 'abc'\ny = -1.0\nz = 0.7\n", "c.toml");
  const auto& r = doc.root();
  EXPECT_NE(error_of([&] { r.get_double("x", 0); }).find("expected a number"), std::string::npos);
  EXPECT_NE(error_of([&] { r.require_positive("y"); }).find("must be > 0"), std::string::npos);
  EXPECT_NE(error_of([&] { r.get_in_range("z", 0, -1, 0.5, true, true); }).find("must be in (-1, 0.5)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { r.require_double("w"); }).find("required"), std::string::npos);
}

TEST(Config, SyntaxErrorHasLocation) {
  const std::string msg = error_of([] { ConfigDocument::from_string("a = \n", "bad.toml"); });
  EXPECT_NE(msg.find("bad.toml:1"), std::string::npos) << msg;
}

TEST(Config, MissingFile) {
  const std::string msg = error_of([] { ConfigDocument::from_file("/nonexistent/x.toml"); });
  EXPECT_NE(msg.find("/nonexistent/x.toml: cannot open"), std::string::npos) << msg;
}


// ---------------------------------------------------------------------------------------------
// extends: a config inherits its base's keys and overrides them.

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "io" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

TEST(ConfigExtends, ChildKeysOverrideTheBaseTablesMergeAndArraysOfTablesAreTakenWhole) {
  const fs::path d = scratch("extends_override");
  write(d / "base" / "full.toml",
        "[bed]\nfill_height = 0.1\nseed = 1\n[medium]\ndiameter = 0.002\nshape = 'sphere'\n"
        "[[bodies]]\nname = 'left'\n[[bodies]]\nname = 'right'\n[output]\ndirectory = 'out/full'\n");
  write(d / "reduced.toml",
        "extends = 'base/full.toml'\n[bed]\nseed = 7\n[medium]\ndiameter = 0.008\n[[bodies]]\nname = 'one'\n");
  const ConfigDocument doc = ConfigDocument::from_file((d / "reduced.toml").string());
  const ConfigTable bed = doc.root().require_table("bed");
  EXPECT_EQ(bed.require_int("seed"), 7);                 // the child's
  EXPECT_DOUBLE_EQ(bed.require_double("fill_height"), 0.1);  // the base's
  const ConfigTable medium = doc.root().require_table("medium");
  EXPECT_DOUBLE_EQ(medium.require_double("diameter"), 0.008);
  EXPECT_EQ(medium.require_string("shape"), "sphere");
  const auto bodies = doc.root().table_array("bodies");
  ASSERT_EQ(bodies.size(), 1u);  // the child's list replaces the base's
  EXPECT_EQ(bodies[0].require_string("name"), "one");
  // A relative path resolves against the folder of the file that gives it.
  EXPECT_EQ(doc.root().require_table("output").get_path("directory"), (d / "base" / "out" / "full").string());
  EXPECT_EQ(doc.root().require_table("bed").get_path("file", "out/bed.ckpt"), (d / "out" / "bed.ckpt").string());
  EXPECT_EQ(doc.files().size(), 2u);
  // The content hash covers both files: a change in the base changes it.
  const std::string before = doc.content_hash();
  write(d / "base" / "full.toml",
        "[bed]\nfill_height = 0.2\nseed = 1\n[medium]\ndiameter = 0.002\nshape = 'sphere'\n");
  EXPECT_NE(ConfigDocument::from_file((d / "reduced.toml").string()).content_hash(), before);
  // The merged config as TOML: the child's values, the base's others, no `extends`.
  const std::string merged = ConfigDocument::from_file((d / "reduced.toml").string()).resolved_toml();
  EXPECT_NE(merged.find("seed = 7"), std::string::npos) << merged;
  EXPECT_NE(merged.find("fill_height = 0.2"), std::string::npos) << merged;
  EXPECT_EQ(merged.find("extends"), std::string::npos) << merged;
}

TEST(ConfigExtends, AMisspelledKeyIsNamedWithTheFileThatHoldsIt) {
  const fs::path d = scratch("extends_typo");
  write(d / "base.toml", "[bed]\nfill_height = 0.1\nsed = 1\n");
  write(d / "child.toml", "extends = 'base.toml'\n[bed]\nfil_height = 0.2\n");
  const ConfigDocument doc = ConfigDocument::from_file((d / "child.toml").string());
  const ConfigTable bed = doc.root().require_table("bed");
  bed.get_double("fill_height", 0);
  bed.get_int("seed", 0);
  const std::string msg = error_of([&] { bed.finish(); });
  // The child's own typo comes first (its file, line 3), then, fixed, the base's.
  EXPECT_NE(msg.find("child.toml:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fil_height'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'fill_height'"), std::string::npos) << msg;
  write(d / "child.toml", "extends = 'base.toml'\n[bed]\nfill_height = 0.2\n");
  const ConfigDocument fixed = ConfigDocument::from_file((d / "child.toml").string());
  const ConfigTable bed2 = fixed.root().require_table("bed");
  bed2.get_double("fill_height", 0);
  bed2.get_int("seed", 0);
  const std::string base_msg = error_of([&] { bed2.finish(); });
  EXPECT_NE(base_msg.find("base.toml:3"), std::string::npos) << base_msg;
  EXPECT_NE(base_msg.find("'sed'"), std::string::npos) << base_msg;
  EXPECT_NE(base_msg.find("did you mean 'seed'"), std::string::npos) << base_msg;
}

TEST(ConfigExtends, ACycleAndAMissingBaseAreRefused) {
  const fs::path d = scratch("extends_cycle");
  write(d / "a.toml", "extends = 'b.toml'\nx = 1\n");
  write(d / "b.toml", "extends = 'a.toml'\ny = 2\n");
  std::string msg = error_of([&] { ConfigDocument::from_file((d / "a.toml").string()); });
  EXPECT_NE(msg.find("b.toml:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("comes back to"), std::string::npos) << msg;
  write(d / "self.toml", "extends = 'self.toml'\n");
  msg = error_of([&] { ConfigDocument::from_file((d / "self.toml").string()); });
  EXPECT_NE(msg.find("comes back to"), std::string::npos) << msg;
  write(d / "orphan.toml", "x = 1\nextends = 'nowhere/base.toml'\n");
  msg = error_of([&] { ConfigDocument::from_file((d / "orphan.toml").string()); });
  EXPECT_NE(msg.find("orphan.toml:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nowhere/base.toml"), std::string::npos) << msg;
  write(d / "number.toml", "extends = 3\n");
  msg = error_of([&] { ConfigDocument::from_file((d / "number.toml").string()); });
  EXPECT_NE(msg.find("must be the path of the base config"), std::string::npos) << msg;
  // A base's own syntax error names the base.
  write(d / "broken.toml", "[bed\n");
  write(d / "uses_broken.toml", "extends = 'broken.toml'\n");
  msg = error_of([&] { ConfigDocument::from_file((d / "uses_broken.toml").string()); });
  EXPECT_NE(msg.find("broken.toml:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("TOML syntax error"), std::string::npos) << msg;
}

}  // namespace
}  // namespace helica
