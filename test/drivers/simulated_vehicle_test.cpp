#include "gannet/drivers/simulated_vehicle.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::drivers {
namespace {

using math::Vec2;
using math::Vec3;
using std::chrono::milliseconds;

VehicleDefinition vehicle(const char* name) { return load_builtin_vehicle(name).vehicle.value(); }

/// Runs `seconds` at 50 Hz with constant thrust.
void run(SimulatedVehicle& sim, double port, double stbd, double seconds) {
  const int steps = static_cast<int>(std::lround(seconds / 0.02));
  for (int i = 0; i < steps; ++i) sim.step({sim.truth().stamp, port, stbd}, milliseconds(20));
}

TEST(SimulatedVehicle, SteadySpeedAtTwoTimesSixtyNewtonsIsModelEquilibrium) {
  // REFERENCE.md §2.1: 2 × 60 N → ≈ 1.18 m/s. After 150 s (≈ 28 surge time constants at this
  // speed, m11 / d'(u) ≈ 5.3 s) the residual transient is < 1e-9 m/s; RK4 at 10 ms is exact to
  // far better than the 1e-6 tolerance on the equilibrium.
  const auto def = vehicle("morvarid");
  SimulatedVehicle sim(def);
  run(sim, 60.0, 60.0, 150.0);
  const auto& t = sim.truth();
  EXPECT_NEAR(t.nu_water.x(), math::equilibrium_surge_speed(def.hull, 120.0), 1e-6);
  EXPECT_NEAR(t.nu_water.x(), 1.18, 0.01);  // exact root 1.18521, quoted truncated as 1.18
  EXPECT_NEAR(t.nu_water.y(), 0.0, 1e-12);  // symmetric thrust: straight ahead
  EXPECT_NEAR(t.nu_water.z(), 0.0, 1e-12);
  EXPECT_NEAR(t.heading_rad, 0.0, 1e-12);
  EXPECT_GT(t.pos_ned_m.x(), 150.0);
}

TEST(SimulatedVehicle, TurningCircleIsSteadyAndToStarboard) {
  // Port thrust above starboard turns the bow to starboard (REFERENCE.md §2.1). In the steady
  // turn the track is a circle of radius U / r centred to starboard; we check the state is
  // stationary (ν̇ ≈ 0), and that positions over one revolution lie on that circle to 0.5 %.
  const auto def = vehicle("morvarid");
  SimulatedVehicle sim(def);
  run(sim, 150.0, 30.0, 200.0);
  const Vec3 nu = sim.truth().nu_water;
  ASSERT_GT(nu.z(), 0.0);
  const Vec3 tau = math::thrust_to_wrench(150.0, 30.0, def.hull.thruster_separation_m);
  EXPECT_LT(math::body_acceleration(def.hull, nu, tau).norm(), 1e-8);
  const double speed = nu.head<2>().norm();
  const double radius = speed / nu.z();
  // Centre: perpendicular to the velocity, to starboard of it.
  const double course = sim.truth().heading_rad + std::atan2(nu.y(), nu.x());
  const Vec2 centre = sim.truth().pos_ned_m + radius * Vec2{std::cos(course + math::kPi / 2), std::sin(course + math::kPi / 2)};
  const double period = math::kTwoPi / nu.z();
  double max_dev = 0.0;
  for (double t = 0.0; t < period; t += 0.02) {
    run(sim, 150.0, 30.0, 0.02);
    max_dev = std::max(max_dev, std::abs((sim.truth().pos_ned_m - centre).norm() - radius));
  }
  EXPECT_LT(max_dev, 0.005 * radius) << "radius " << radius << " m, period " << period << " s";
}

TEST(SimulatedVehicle, DriftsExactlyWithCurrentWhenAtRestInWater) {
  SimulationConfig cfg;
  cfg.current.mean_ned_mps = math::current_velocity_ned(0.5, math::deg_to_rad(45.0));
  SimulatedVehicle sim(vehicle("morvarid"), cfg);
  run(sim, 0.0, 0.0, 100.0);
  EXPECT_LT((sim.truth().pos_ned_m - 100.0 * cfg.current.mean_ned_mps).norm(), 1e-9);
  EXPECT_LT((sim.truth().vel_ned_mps - cfg.current.mean_ned_mps).norm(), 1e-12);
}

TEST(SimulatedVehicle, VehicleAtRestOverGroundIsCarriedUpToCurrentVelocity) {
  // Starting still over the ground in a 0.5 m/s current, with no thrust, hydrodynamic damping
  // accelerates the hull to the current's velocity. The slowest mode is surge (10 s at low
  // speed), so after 150 s the residual is e^-15 of the initial 0.5 m/s; 1e-4 m/s is generous.
  SimulationConfig cfg;
  cfg.current.mean_ned_mps = math::current_velocity_ned(0.5, math::deg_to_rad(120.0));
  SimulatedVehicle sim(vehicle("morvarid"), cfg);
  VehicleInitialState init;
  init.heading_rad = math::deg_to_rad(30.0);
  init.nu_water << math::ned_to_body(-cfg.current.mean_ned_mps, init.heading_rad), 0.0;
  sim.reset(math::Time{}, init);
  EXPECT_LT(sim.truth().vel_ned_mps.norm(), 1e-12);
  run(sim, 0.0, 0.0, 150.0);
  EXPECT_LT((sim.truth().vel_ned_mps - cfg.current.mean_ned_mps).norm(), 1e-4);
}

TEST(SimulatedVehicle, Rk4ConvergesAtFourthOrder) {
  // Halving the sub-step should shrink the global error by ~2^4 = 16; we require > 10 to allow
  // for the error's higher-order terms. Reference: 0.5 ms sub-steps.
  const auto def = vehicle("otter");  // the fastest dynamics of the three (0.1 s thrusters)
  auto final_state = [&](int substep_ms_x10) {
    SimulationConfig cfg;
    cfg.max_substep = std::chrono::microseconds(substep_ms_x10 * 100);
    SimulatedVehicle sim(def, cfg);
    for (int i = 0; i < 20; ++i) sim.step({sim.truth().stamp, 120.0, i < 10 ? -40.0 : 80.0}, milliseconds(200));
    const auto& t = sim.truth();
    return math::Vec<5>{t.pos_ned_m.x(), t.pos_ned_m.y(), t.nu_water.x(), t.nu_water.y(), t.nu_water.z()};
  };
  const auto ref = final_state(5);
  const double e_coarse = (final_state(400) - ref).norm();
  const double e_fine = (final_state(200) - ref).norm();
  EXPECT_GT(e_coarse / e_fine, 10.0) << e_coarse << " vs " << e_fine;
}

TEST(SimulatedVehicle, ThrusterFollowsFirstOrderResponseAndSaturates) {
  const auto def = vehicle("morvarid");  // τ = 0.5 s, ±445 N
  SimulatedVehicle sim(def);
  run(sim, 100.0, 1000.0, 0.5);
  // After one time constant: 1 − e^-1 of the (saturated) step; RK4 error ≪ 1e-6 N.
  EXPECT_NEAR(sim.truth().thruster_state_n.x(), 100.0 * (1.0 - std::exp(-1.0)), 1e-6);
  EXPECT_NEAR(sim.truth().thruster_state_n.y(), 445.0 * (1.0 - std::exp(-1.0)), 1e-6);
  run(sim, 100.0, 1000.0, 10.0);
  EXPECT_NEAR(sim.truth().thruster_state_n.y(), 445.0, 1e-6);
}

TEST(SimulatedVehicle, LostThrusterEffectivenessTurnsTowardsTheWeakSide) {
  SimulatedVehicle sim(vehicle("morvarid"));
  sim.set_thruster_effectiveness(0.5, 1.0);
  run(sim, 60.0, 60.0, 30.0);
  EXPECT_NEAR(sim.truth().delivered_thrust_n.x(), 30.0, 1e-6);
  EXPECT_LT(sim.truth().nu_water.z(), 0.0);  // weak port thruster: bow goes to port
}

TEST(SimulatedVehicle, DisturbanceIsBoundedSeededAndReproducible) {
  SimulationConfig cfg;
  cfg.disturbance.max_wrench = {20.0, 15.0, 10.0};
  cfg.seed = 3;
  SimulatedVehicle a(vehicle("morvarid"), cfg);
  SimulatedVehicle b(vehicle("morvarid"), cfg);
  cfg.seed = 4;
  SimulatedVehicle c(vehicle("morvarid"), cfg);
  Vec3 peak = Vec3::Zero();
  bool differs = false;
  for (int i = 0; i < 30000; ++i) {
    a.step({a.truth().stamp, 60.0, 60.0}, milliseconds(20));
    b.step({b.truth().stamp, 60.0, 60.0}, milliseconds(20));
    c.step({c.truth().stamp, 60.0, 60.0}, milliseconds(20));
    peak = peak.cwiseMax(a.truth().disturbance.cwiseAbs());
    ASSERT_EQ(a.truth().pos_ned_m, b.truth().pos_ned_m);
    differs = differs || a.truth().disturbance != c.truth().disturbance;
  }
  EXPECT_TRUE(differs);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(peak[k], cfg.disturbance.max_wrench[k]);
    EXPECT_GT(peak[k], 0.5 * cfg.disturbance.max_wrench[k]);  // it is really there
  }
}

TEST(SimulatedVehicle, SlowlyVaryingCurrentStaysWithinBound) {
  SimulationConfig cfg;
  cfg.current.mean_ned_mps = {0.3, 0.0};
  cfg.current.walk_sigma_mps_per_sqrt_s = 0.01;
  cfg.current.walk_time_constant_s = 300.0;
  cfg.current.max_deviation_mps = 0.1;
  SimulatedVehicle sim(vehicle("delfim"), cfg);
  double max_dev = 0.0;
  for (int i = 0; i < 50000; ++i) {
    sim.step({sim.truth().stamp, 0.0, 0.0}, milliseconds(20));
    max_dev = std::max(max_dev, (sim.truth().current_ned_mps - cfg.current.mean_ned_mps).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(max_dev, 0.1 + 1e-12);  // (mean + deviation) − mean rounds
  EXPECT_GT(max_dev, 0.01);
}

TEST(SimulatedVehicle, StepDoesNotAllocate) {
  SimulationConfig cfg;
  cfg.disturbance.max_wrench = {20.0, 15.0, 10.0};
  cfg.current.walk_sigma_mps_per_sqrt_s = 0.01;
  SimulatedVehicle sim(vehicle("morvarid"), cfg);
  test::AllocationCounter counter;
  run(sim, 80.0, 40.0, 10.0);
  sim.set_thruster_effectiveness(0.5, 1.0);
  sim.set_current_mean({0.1, 0.2});
  run(sim, 80.0, 40.0, 1.0);
  EXPECT_EQ(counter.count(), 0u);
}

TEST(SimulatedVehicle, AllocationCounterSeesAllocations) {
  // Guards the test above against a counter that never counts.
  test::AllocationCounter counter;
  auto p = std::make_unique<VehicleDefinition>();
  EXPECT_GE(counter.count(), 1u);
}

}  // namespace
}  // namespace gannet::drivers
