// steps_in: a time becomes a step count only when the count is finite and at most kMaxSteps;
// --duration 1e20 completed with 0 steps and --stop-after 1e20 stopped after one before.
#include "core/step_count.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.hpp"

namespace helica {
namespace {

std::string error_of(double seconds, double dt) {
  try {
    steps_in(seconds, dt, "--duration");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(StepCount, RoundsAnOrdinaryTimeToSteps) {
  EXPECT_EQ(steps_in(0.05, 1e-5, "d"), 5000);
  EXPECT_EQ(steps_in(0.0, 1e-5, "d"), 0);
  EXPECT_EQ(steps_in(1e6, 1e-6, "d"), 1000000000000);  // exactly the bound
}

TEST(StepCount, HugeNonFiniteAndNegativeTimesAreRefusedByName) {
  EXPECT_NE(error_of(1e20, 1e-5).find("--duration: 1e+20 s at a time step of 1e-05 s is 1e+25 steps"),
            std::string::npos)
      << error_of(1e20, 1e-5);
  EXPECT_NE(error_of(1.0, 4.7e-152).find("more than the 1e+12"), std::string::npos);
  EXPECT_NE(error_of(std::nan(""), 1e-5).find("not a finite, non-negative time"), std::string::npos);
  EXPECT_NE(error_of(-1.0, 1e-5).find("not a finite, non-negative time"), std::string::npos);
  EXPECT_NE(error_of(1.0, 0.0).find("time step"), std::string::npos);
  EXPECT_NE(error_of(1.0, std::nan("")).find("time step"), std::string::npos);
}

}  // namespace
}  // namespace helica
