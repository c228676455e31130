// Material values and gravity are bounded to plausible ranges before use: a Young's modulus of
// 1e300 Pa gave a time step of 1e-152 s, a density of 1e300 one of 1e143 s, and a gravity
// vector was not bounded at all while a magnitude was.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "../test_support.hpp"
#include "core/error.hpp"
#include "io/config.hpp"
#include "materials/gravity.hpp"
#include "materials/material.hpp"

namespace helica {
namespace {

using testing_support::error_of;

std::string read_material(const std::string& keys) {
  return error_of([&] {
    auto doc = ConfigDocument::from_string("[materials.grain]\n" + keys, "m.toml");
    MaterialLibrary lib;
    lib.read_config(doc.root());
  });
}

TEST(MaterialBounds, YoungsModulusAndDensityOutsideTheirRangesAreRefused) {
  const std::string e = read_material("density = 2500.0\nyoungs_modulus = 1e300\npoisson_ratio = 0.25\n");
  EXPECT_NE(e.find("'youngs_modulus': must be in [1e3, 1e13] Pa, got 1e+300"), std::string::npos) << e;
  const std::string rho = read_material("density = 1e300\nyoungs_modulus = 7e7\npoisson_ratio = 0.25\n");
  EXPECT_NE(rho.find("'density': must be in [1, 1e5] kg/m^3, got 1e+300"), std::string::npos) << rho;
  const std::string soft = read_material("density = 2500.0\nyoungs_modulus = 10.0\npoisson_ratio = 0.25\n");
  EXPECT_NE(soft.find("'youngs_modulus'"), std::string::npos) << soft;
  // The presets and the reduced stiffnesses in use lie inside.
  EXPECT_EQ(read_material("density = 2500.0\nyoungs_modulus = 7e6\npoisson_ratio = 0.24\n"), "");
  EXPECT_EQ(read_material("preset = 'abs'\n"), "");
  EXPECT_THROW(MaterialLibrary().add({"x", 2500.0, 1e300, 0.25}), Error);
}

TEST(GravityBounds, AVectorIsBoundedAsAMagnitudeIs) {
  auto vec = ConfigDocument::from_string("gravity = [0, 0, -1e30]\n", "g.toml");
  const std::string msg = error_of([&] { gravity_from_config(vec.root()); });
  EXPECT_NE(msg.find("g.toml:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("must be in [0, 1000] m/s^2"), std::string::npos) << msg;
  auto tilted = ConfigDocument::from_string("gravity = [0.5, 0, -9.8]\n", "t.toml");
  EXPECT_EQ(gravity_from_config(tilted.root()), Vec3(0.5, 0, -9.8));
}

}  // namespace
}  // namespace helica
