// The energy model shared by the battery supervisor and the plan checker (math/energy.hpp).
#include "gannet/math/energy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gannet::math {
namespace {

constexpr double kPi = 3.14159265358979323846;

BatterySpec battery(double hotel_w = 80.0) {
  BatterySpec b;
  b.capacity_j = 8000.0 * kJoulesPerWattHour;
  b.hotel_w = hotel_w;
  b.propeller_diameter_m = 0.3;
  b.efficiency = 0.5;
  return b;
}

/// Morvarid's surge damping (REFERENCE.md §2.1, drivers/vehicles/morvarid.json).
HullCoefficients morvarid() {
  HullCoefficients h;
  h.m11_kg = 735, h.m22_kg = 1453, h.m33_kgm2 = 1150;
  h.du = 73.5, h.du2 = 14.7, h.du3 = 7.35;
  h.dv = 290.6, h.dr = 575;
  h.thruster_separation_m = 1.2;
  return h;
}

TEST(Energy, BollardPowerIsTheActuatorDiscsOverTheEfficiency) {
  const BatterySpec b = battery();
  const double area = 0.25 * kPi * 0.3 * 0.3;
  for (double t : {10.0, 100.0, 445.0}) {
    const double ideal = std::pow(t, 1.5) / std::sqrt(2.0 * kSeaWaterDensity_kgpm3 * area);
    EXPECT_NEAR(thruster_power_w(b, t, 0.0), ideal / 0.5, 1e-9 * ideal) << t;
    EXPECT_NEAR(thruster_power_w(b, -t, 1.0), ideal / 0.5, 1e-9 * ideal) << "astern counts as at rest";
  }
  EXPECT_EQ(thruster_power_w(b, 0.0, 1.0), 0.0);
}

TEST(Energy, UnderWayTheDiscHasFroudesIdealEfficiency) {
  // Useful power T·Va over the ideal power is 2 / (1 + sqrt(1 + T / (½ρA Va²))).
  const BatterySpec b = battery();
  const double area = 0.25 * kPi * 0.3 * 0.3;
  for (double va : {0.5, 1.2, 3.0}) {
    const double t = 60.0;
    const double froude = 2.0 / (1.0 + std::sqrt(1.0 + t / (0.5 * kSeaWaterDensity_kgpm3 * area * va * va)));
    const double ideal = thruster_power_w(b, t, va) * b.efficiency;
    EXPECT_NEAR(t * va / ideal, froude, 1e-12) << va;
  }
  EXPECT_GT(thruster_power_w(b, 60.0, 2.0), thruster_power_w(b, 60.0, 1.0));
}

TEST(Energy, CruisePowerIsTheThrustThatHoldsTheSpeed) {
  const BatterySpec b = battery();
  const HullCoefficients h = morvarid();
  // The seed's cruise: 2 x 60 N gives the model's equilibrium speed (REFERENCE.md §2.1).
  const double u = equilibrium_surge_speed(h, 120.0);
  EXPECT_NEAR(u, 1.18, 0.01);
  EXPECT_NEAR(cruise_power_w(b, h, u), 80.0 + 2.0 * thruster_power_w(b, 60.0, u), 1e-6);
  EXPECT_NEAR(cruise_power_w(b, h, 0.0), 80.0, 1e-12);  // at rest only the hotel load
}

TEST(Energy, CheapestTransitBalancesHotelLoadAgainstDrag) {
  const HullCoefficients h = morvarid();
  const double top = equilibrium_surge_speed(h, 890.0);
  // Without a hotel load the slowest way is the cheapest; with one, an interior speed.
  const TransitEstimate free = cheapest_transit(battery(0.0), h, top, 1000.0);
  EXPECT_LT(free.speed_mps, 0.2);
  const TransitEstimate loaded = cheapest_transit(battery(80.0), h, top, 1000.0);
  EXPECT_GT(loaded.speed_mps, 0.3);
  EXPECT_LT(loaded.speed_mps, top - 0.1);
  // It is the minimum: neighbouring speeds cost more per metre.
  for (double du : {-0.1, 0.1}) {
    const double u = loaded.speed_mps + du;
    EXPECT_GE(cruise_power_w(battery(80.0), h, u) * 1000.0 / u, loaded.energy_j * (1 - 1e-9)) << u;
  }
  EXPECT_NEAR(loaded.time_s, 1000.0 / loaded.speed_mps, 1e-9);
  // Twice as far, twice the energy; distance 0, nothing.
  EXPECT_NEAR(cheapest_transit(battery(80.0), h, top, 2000.0).energy_j, 2.0 * loaded.energy_j, 1e-6 * loaded.energy_j);
  EXPECT_EQ(cheapest_transit(battery(80.0), h, top, 0.0).energy_j, 0.0);
}

TEST(Energy, CurrentsHelpHinderAndCanMakeTheWayImpossible) {
  const BatterySpec b = battery();
  const HullCoefficients h = morvarid();
  const double top = equilibrium_surge_speed(h, 890.0);
  const double calm = cheapest_transit(b, h, top, 1000.0).energy_j;
  EXPECT_LT(cheapest_transit(b, h, top, 1000.0, 0.3, 0.0).energy_j, calm);
  EXPECT_GT(cheapest_transit(b, h, top, 1000.0, -0.3, 0.0).energy_j, calm);
  EXPECT_GT(cheapest_transit(b, h, top, 1000.0, 0.0, 0.3).energy_j, calm);  // crabbing costs too
  EXPECT_EQ(cheapest_transit(b, h, top, 1000.0, -(top + 0.1), 0.0).energy_j, std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace gannet::math
