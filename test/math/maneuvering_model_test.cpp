#include "gannet/math/maneuvering_model.hpp"

#include <gtest/gtest.h>

#include "gannet/math/random.hpp"

namespace gannet::math {
namespace {

// Morvarid, REFERENCE.md §2.1.
HullCoefficients morvarid() {
  HullCoefficients h;
  h.m11_kg = 735;
  h.m22_kg = 1453;
  h.m33_kgm2 = 1150;
  h.du = 73.5;
  h.du2 = 0.2 * h.du;
  h.du3 = 0.1 * h.du;
  h.dv = 290.6;
  h.dv2 = 0.2 * h.dv;
  h.dv3 = 0.1 * h.dv;
  h.dr = 575;
  h.dr2 = 0.2 * h.dr;
  h.dr3 = 0.1 * h.dr;
  h.thruster_separation_m = 1.2;
  return h;
}

TEST(ManeuveringModel, EquilibriumSpeedMatchesReference) {
  // REFERENCE.md §2.1: 2 × 60 N → ≈ 1.18 m/s; 2 × 445 N → ≈ 3.8 m/s. The exact root is
  // 1.18521 m/s (check: 73.5·1.18521 + 14.7·1.18521² + 7.35·1.18521³ = 120.00 N), which the
  // reference truncates to 1.18: hence 0.01 m/s against the quoted figure, 1e-5 against the root.
  EXPECT_NEAR(equilibrium_surge_speed(morvarid(), 120.0), 1.18521, 1e-5);
  EXPECT_NEAR(equilibrium_surge_speed(morvarid(), 120.0), 1.18, 0.01);
  EXPECT_NEAR(equilibrium_surge_speed(morvarid(), 890.0), 3.8, 0.01);
  EXPECT_DOUBLE_EQ(equilibrium_surge_speed(morvarid(), 0.0), 0.0);
  EXPECT_NEAR(equilibrium_surge_speed(morvarid(), -120.0), -1.18521, 1e-5);
}

TEST(ManeuveringModel, PortThrustTurnsToStarboard) {
  const Vec3 tau = thrust_to_wrench(100.0, 50.0, 1.2);
  EXPECT_DOUBLE_EQ(tau.x(), 150.0);
  EXPECT_DOUBLE_EQ(tau.z(), 30.0);  // (100 − 50) · 1.2 / 2
  EXPECT_GT(body_acceleration(morvarid(), Vec3::Zero(), tau).z(), 0.0);
}

TEST(ManeuveringModel, JacobianMatchesCentralDifferences) {
  // Central differences with step 1e-6 have truncation error O(1e-12) × third derivative;
  // 1e-6 absolute covers it for these magnitudes.
  const HullCoefficients h = morvarid();
  Rng rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec3 nu{rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-0.5, 0.5)};
    const Vec3 tau{rng.uniform(-800, 800), 0.0, rng.uniform(-200, 200)};
    const Mat3 j = body_acceleration_jacobian(h, nu);
    for (int k = 0; k < 3; ++k) {
      Vec3 d = Vec3::Zero();
      d[k] = 1e-6;
      const Vec3 numeric = (body_acceleration(h, nu + d, tau) - body_acceleration(h, nu - d, tau)) / 2e-6;
      EXPECT_NEAR((j.col(k) - numeric).norm(), 0.0, 1e-6);
    }
  }
}

TEST(ManeuveringModel, ThrusterSaturatesAndResponds) {
  ThrusterSpec t{445.0, 300.0, 0.5};
  EXPECT_DOUBLE_EQ(t.saturate(1000.0), 445.0);
  EXPECT_DOUBLE_EQ(t.saturate(-1000.0), -300.0);
  EXPECT_DOUBLE_EQ(t.saturate(std::nan("")), 0.0);
  // One time constant reaches 1 − 1/e of the step.
  EXPECT_NEAR(t.respond(0.0, 100.0, 0.5), 100.0 * (1.0 - std::exp(-1.0)), 1e-12);
}

}  // namespace
}  // namespace gannet::math
