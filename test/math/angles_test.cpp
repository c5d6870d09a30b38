#include "gannet/math/angles.hpp"

#include <gtest/gtest.h>

#include "gannet/math/random.hpp"

namespace gannet::math {
namespace {

TEST(Angles, WrapPiMapsIntoHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(wrap_pi(0.0), 0.0);
  EXPECT_DOUBLE_EQ(wrap_pi(kPi), -kPi);  // [-π, π): +π maps to −π
  EXPECT_DOUBLE_EQ(wrap_pi(-kPi), -kPi);
  EXPECT_NEAR(wrap_pi(3.0 * kPi / 2.0), -kPi / 2.0, 1e-15);
  EXPECT_NEAR(wrap_pi(-7.0 * kPi / 2.0), kPi / 2.0, 1e-14);
}

TEST(Angles, WrapPiPreservesAngleForRandomInputs) {
  // Property: the wrapped angle is in [-π, π) and differs from the input by a multiple of 2π.
  Rng rng(7);
  for (int i = 0; i < 10000; ++i) {
    const double a = rng.uniform(-1e3, 1e3);
    const double w = wrap_pi(a);
    ASSERT_GE(w, -kPi);
    ASSERT_LT(w, kPi);
    const double turns = (a - w) / kTwoPi;
    ASSERT_NEAR(turns, std::round(turns), 1e-9);
  }
}

TEST(Angles, WrapTwoPiAndDifference) {
  EXPECT_NEAR(wrap_two_pi(-kPi / 2.0), 3.0 * kPi / 2.0, 1e-15);
  EXPECT_NEAR(angle_difference(deg_to_rad(350.0), deg_to_rad(10.0)), deg_to_rad(-20.0), 1e-12);
  EXPECT_NEAR(angle_difference(deg_to_rad(10.0), deg_to_rad(350.0)), deg_to_rad(20.0), 1e-12);
}

TEST(Angles, UnitConversions) {
  EXPECT_DOUBLE_EQ(rad_to_deg(deg_to_rad(123.0)), 123.0);
  EXPECT_NEAR(knots_to_mps(5.0), 2.5722, 1e-4);  // 1 kn = 1852 m / 3600 s
  EXPECT_NEAR(mps_to_knots(knots_to_mps(6.0)), 6.0, 1e-12);
}

}  // namespace
}  // namespace gannet::math
