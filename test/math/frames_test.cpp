#include "gannet/math/frames.hpp"

#include <gtest/gtest.h>

#include "gannet/math/angles.hpp"

namespace gannet::math {
namespace {

TEST(Frames, ForwardAtHeadingEastPointsEast) {
  // Heading 90° (east), moving forward: NED velocity is +east.
  const Vec2 v = body_to_ned({1.0, 0.0}, deg_to_rad(90.0));
  EXPECT_NEAR(v.x(), 0.0, 1e-15);
  EXPECT_NEAR(v.y(), 1.0, 1e-15);
}

TEST(Frames, StarboardAtHeadingNorthPointsEast) {
  const Vec2 v = body_to_ned({0.0, 1.0}, 0.0);
  EXPECT_NEAR(v.x(), 0.0, 1e-15);
  EXPECT_NEAR(v.y(), 1.0, 1e-15);
}

TEST(Frames, BodyNedRoundTripAndMatrixAgree) {
  for (double deg = -720.0; deg <= 720.0; deg += 17.0) {
    const double psi = deg_to_rad(deg);
    const Vec2 b{0.3, -1.7};
    const Vec2 n = body_to_ned(b, psi);
    EXPECT_NEAR((rotation_body_to_ned(psi) * b - n).norm(), 0.0, 1e-14);
    EXPECT_NEAR((ned_to_body(n, psi) - b).norm(), 0.0, 1e-14);
  }
}

TEST(Frames, CurrentFlowsTowardsItsDirection) {
  const Vec2 c = current_velocity_ned(0.5, deg_to_rad(270.0));  // flowing towards west
  EXPECT_NEAR(c.x(), 0.0, 1e-15);
  EXPECT_NEAR(c.y(), -0.5, 1e-15);
  EXPECT_NEAR(wrap_two_pi(bearing_of(c)), deg_to_rad(270.0), 1e-12);
}

}  // namespace
}  // namespace gannet::math
