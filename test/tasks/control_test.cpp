#include "gannet/tasks/thrust_allocation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/random.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/speed_controller.hpp"
#include "guidance_harness.hpp"

namespace gannet::tasks {
namespace {

using testing::ControlLoop;
using testing::setpoint;

constexpr double kB = 1.2;     // Morvarid thruster separation (REFERENCE.md §2.1)
constexpr double kMax = 445.0;  // per-thruster limit ahead and astern

TEST(ThrustAllocation, InvertsTheReferenceThrustModelInsideLimits) {
  const AllocationResult r = allocate_differential(200.0, 60.0, kB, kMax, kMax);
  const math::Vec3 w = math::thrust_to_wrench(r.port_n, r.stbd_n, kB);
  EXPECT_NEAR(w.x(), 200.0, 1e-9);
  EXPECT_NEAR(w.z(), 60.0, 1e-9);
  EXPECT_FALSE(r.yaw_limited);
  EXPECT_FALSE(r.surge_limited);
}

TEST(ThrustAllocation, PositiveYawMomentPushesPortHarderToTurnToStarboard) {
  const AllocationResult r = allocate_differential(0.0, 100.0, kB, kMax, kMax);
  EXPECT_GT(r.port_n, 0.0);
  EXPECT_LT(r.stbd_n, 0.0);
}

TEST(ThrustAllocation, KeepsYawMomentAndGivesUpSurgeWhenAThrusterSaturates) {
  // 800 N ahead plus 200 N·m: port would need 566.7 N. Yaw priority keeps the full difference.
  const AllocationResult p = allocate_differential(800.0, 200.0, kB, kMax, kMax, true);
  const math::Vec3 wp = math::thrust_to_wrench(p.port_n, p.stbd_n, kB);
  EXPECT_NEAR(wp.z(), 200.0, 1e-9);
  EXPECT_NEAR(p.port_n, kMax, 1e-9);
  EXPECT_TRUE(p.surge_limited);
  EXPECT_FALSE(p.yaw_limited);
  // Clipping each thruster instead loses most of the moment.
  const AllocationResult n = allocate_differential(800.0, 200.0, kB, kMax, kMax, false);
  EXPECT_LT(math::thrust_to_wrench(n.port_n, n.stbd_n, kB).z(), 0.7 * 200.0);
}

TEST(ThrustAllocation, KeepingTheSurgeDirectionCutsTheMomentBeforeItDrivesAheadUnasked) {
  // DELFIM's limits (94 N ahead, 56.4 N astern, 1.6 m apart): its full moment, 120.3 N·m, needs
  // port +94 / starboard −56.4, a surge of +37.6 N whatever was asked.
  constexpr double kFwd = 94.0, kRev = 56.4, kSep = 1.6;
  const AllocationResult plain = allocate_differential(-10.0, 200.0, kSep, kFwd, kRev, true);
  EXPECT_NEAR(plain.port_n + plain.stbd_n, kFwd - kRev, 1e-9);
  // Astern asked: the moment is cut to 2 × 56.4 N of difference, the surge to zero (the nearest
  // to −10 N that the cut moment allows without going ahead).
  const AllocationResult kept = allocate_differential(-10.0, 200.0, kSep, kFwd, kRev, true, true);
  EXPECT_NEAR(kept.port_n - kept.stbd_n, 2.0 * kRev, 1e-9);
  EXPECT_NEAR(kept.port_n + kept.stbd_n, 0.0, 1e-9);
  EXPECT_TRUE(kept.yaw_limited);
  // Ahead asked: nothing changes (the full moment's surge is ahead anyway).
  const AllocationResult ahead = allocate_differential(50.0, 200.0, kSep, kFwd, kRev, true, true);
  const AllocationResult ahead_plain = allocate_differential(50.0, 200.0, kSep, kFwd, kRev, true);
  EXPECT_EQ(ahead.port_n, ahead_plain.port_n);
  EXPECT_EQ(ahead.stbd_n, ahead_plain.stbd_n);
  // Equal limits (Morvarid): never a change.
  for (double x : {-300.0, 0.0, 300.0}) {
    const AllocationResult a = allocate_differential(x, 700.0, kB, kMax, kMax, true, true);
    const AllocationResult b = allocate_differential(x, 700.0, kB, kMax, kMax, true);
    EXPECT_EQ(a.port_n, b.port_n);
    EXPECT_EQ(a.stbd_n, b.stbd_n);
  }
}

TEST(ThrustAllocation, RandomDemandsStayInLimitsAndAreBestFeasible) {
  math::Rng rng(7);
  for (int i = 0; i < 2000; ++i) {
    const double x = rng.uniform(-1200.0, 1200.0);
    const double n = rng.uniform(-700.0, 700.0);
    const double fwd = rng.uniform(100.0, 500.0);
    const double rev = rng.uniform(0.0, 500.0);
    const AllocationResult r = allocate_differential(x, n, kB, fwd, rev);
    ASSERT_LE(r.port_n, fwd + 1e-9);
    ASSERT_GE(r.port_n, -rev - 1e-9);
    ASSERT_LE(r.stbd_n, fwd + 1e-9);
    ASSERT_GE(r.stbd_n, -rev - 1e-9);
    const math::Vec3 w = math::thrust_to_wrench(r.port_n, r.stbd_n, kB);
    const double max_yaw = 0.5 * (fwd + rev) * kB;
    // Yaw: exact when feasible, else the largest of the right sign.
    ASSERT_NEAR(w.z(), std::clamp(n, -max_yaw, max_yaw), 1e-6);
    // Surge: no feasible pair with that yaw moment is closer to the demand (brute force).
    const double h = w.z() / kB;
    double best = 1e18;
    for (int k = 0; k <= 4000; ++k) {
      const double c = -rev + (fwd + rev) * k / 4000.0;
      if (c + h > fwd || c + h < -rev || c - h > fwd || c - h < -rev) continue;
      best = std::min(best, std::abs(2.0 * c - x));
    }
    ASSERT_LE(std::abs(w.x() - x), best + 1e-6) << x << " " << n;
  }
}

TEST(ThrustAllocation, TaskSaturatesDirectThrustAndStopsOnStop) {
  const auto def = testing::morvarid();
  ThrustAllocation a(def.hull, def.thrusters);
  ASSERT_TRUE(a.configure({{"max_forward_n", 150.0}}).empty());
  a.start(math::Time{});
  GuidanceCommand g;
  g.mode = GuidanceCommand::Mode::Thrust;
  g.port_n = 300.0;
  g.stbd_n = -600.0;
  a.set_demand(g, {});
  a.update(math::Time{}, {});
  EXPECT_DOUBLE_EQ(a.command().port_n, 150.0);  // the seed's runs limit thrust to 150 N
  EXPECT_DOUBLE_EQ(a.command().stbd_n, -445.0);
  g.mode = GuidanceCommand::Mode::Stop;
  a.set_demand(g, {});
  a.update(math::Time{}, {});
  EXPECT_EQ(a.command().port_n, 0.0);
  EXPECT_EQ(a.command().stbd_n, 0.0);
}

TEST(ThrustAllocation, SlewsAtTheVehicleRateLimitKeepingTheSplit) {
  const auto def = testing::morvarid();  // max_rate 220 N/s
  ASSERT_DOUBLE_EQ(def.thrusters.max_rate_nps, 220.0);
  ThrustAllocation a(def.hull, def.thrusters);
  ASSERT_TRUE(a.configure({}).empty());
  a.start(math::Time{});
  GuidanceCommand g;
  g.mode = GuidanceCommand::Mode::Thrust;
  g.port_n = 300.0;
  g.stbd_n = 100.0;
  a.set_demand(g, {});
  const auto dt = std::chrono::milliseconds(20);
  math::Time t{};
  a.update(t, dt);
  // The larger step (300 N) moves by 220 N/s × 20 ms; the other by the same fraction.
  EXPECT_NEAR(a.command().port_n, 4.4, 1e-9);
  EXPECT_NEAR(a.command().stbd_n, 4.4 / 3.0, 1e-9);
  int steps = 1;
  while (a.command().port_n < 300.0 && steps < 1000) a.update(t += dt, dt), ++steps;
  EXPECT_EQ(steps, 69);  // ⌈300 / 4.4⌉
  EXPECT_DOUBLE_EQ(a.command().stbd_n, 100.0);
  g.mode = GuidanceCommand::Mode::Stop;  // stopping is slewed too
  a.set_demand(g, {});
  a.update(t += dt, dt);
  EXPECT_NEAR(a.command().port_n, 300.0 - 4.4, 1e-9);
}

TEST(SpeedController, TurnFirstAsksForNoMoreSpeedThanTheHullCanMakeTheTurnAt) {
  // The heading loop's own curve for Morvarid: 0.15 rad/s up to about 1.2 m/s, falling beyond
  // (the hull is directionally unstable at speed). With the default gain 0.25 /s, a heading
  // error e needs 0.25 |e| rad/s: the limit is where the curve crosses that.
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  ASSERT_TRUE(h.configure({}).empty());
  SpeedController s(def.hull, def.thrusters);
  ASSERT_TRUE(s.configure({}).empty());
  std::array<double, TurnRateCurve::kSamples> rates{};
  const double step = 3.8 / static_cast<double>(rates.size() - 1);
  for (std::size_t i = 0; i < rates.size(); ++i) rates[i] = h.max_turn_rate_at(static_cast<double>(i) * step);
  EXPECT_EQ(s.turn_limited_speed_mps(0.3), std::numeric_limits<double>::infinity());  // no curve yet: no limit
  TurnRateCurve curve;
  curve.set(rates, step);
  s.set_turn_rate_curve(curve);
  for (double e_deg : {5.0, 10.0, 20.0, 30.0, 45.0}) {
    const double e = math::deg_to_rad(e_deg), u = s.turn_limited_speed_mps(e);
    ASSERT_TRUE(std::isfinite(u)) << e_deg;
    // At the limit the hull sustains the turn asked, a little faster it does not.
    EXPECT_NEAR(h.max_turn_rate_at(u), 0.25 * e, 0.01) << e_deg;
    EXPECT_LT(h.max_turn_rate_at(u + 0.2), 0.25 * e) << e_deg;
  }
  EXPECT_LT(s.turn_limited_speed_mps(math::deg_to_rad(30.0)), s.turn_limited_speed_mps(math::deg_to_rad(10.0)));
  EXPECT_EQ(s.turn_limited_speed_mps(math::deg_to_rad(0.1)), std::numeric_limits<double>::infinity());
  // Sharper than the hull turns at any speed (0.25 × π > 0.3 rad/s): in place, not at the speed
  // of its fastest turn (that is the dock's choice, TurnRateCurve::Beyond).
  EXPECT_EQ(s.turn_limited_speed_mps(std::numbers::pi), 0.0);
  EXPECT_GE(curve.fastest_speed_sustaining(0.25 * std::numbers::pi), 0.0);
  // In the loop: 30° off at 1.5 m/s asked, turn first, the reference settles at the limit.
  math::NavState n;
  n.valid = true;
  n.vel_water_body_mps = {1.0, 0.0};
  s.set_nav(n);
  GuidanceCommand g = setpoint(math::deg_to_rad(30.0), 1.5);
  g.turn_first = true;
  s.set_command(g);
  s.start(math::Time{});
  for (int i = 0; i < 500; ++i) s.update(math::time_at(0.02 * i), std::chrono::milliseconds(20));
  EXPECT_NEAR(s.reference_mps(), s.turn_limited_speed_mps(math::deg_to_rad(30.0)), 1e-9);
  EXPECT_LT(s.reference_mps(), 1.5 * std::cos(math::deg_to_rad(30.0)));
  // The limit off: the cosine alone.
  s.stop(math::Time{});
  ASSERT_TRUE(s.configure({{"turn_limit_gain_per_s", 0.0}}).empty());
  s.start(math::Time{});
  for (int i = 0; i < 500; ++i) s.update(math::time_at(0.02 * i), std::chrono::milliseconds(20));
  EXPECT_NEAR(s.reference_mps(), 1.5 * std::cos(math::deg_to_rad(30.0)), 1e-9);
}

TEST(HeadingController, ErrorToStarboardGivesPositiveMomentAndSaturates) {
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  // A reference model as fast as the period, so one update sees the whole step.
  ASSERT_TRUE(h.configure({{"max_turn_rate_rps", 5.0}, {"reference_bandwidth_rps", 10.0}}).empty());
  const math::Duration period = std::chrono::seconds(1);
  auto moment_for = [&](double heading, double desired) {
    h.stop(math::Time{});
    h.start(math::Time{});
    math::NavState n;
    n.valid = true;
    n.heading_rad = heading;
    n.vel_water_body_mps = {1.0, 0.0};
    h.set_nav(n);
    h.set_command(setpoint(desired, 1.0));
    for (int i = 0; i < 5; ++i) h.update(math::time_at(static_cast<double>(i)), period);
    return h.wrench().yaw_nm;
  };
  EXPECT_GT(moment_for(0.0, 0.05), 0.0);
  EXPECT_FALSE(h.saturated());
  EXPECT_LT(moment_for(0.0, -0.05), 0.0);
  // Across ±π the short way round: from 179° to −179° is 2° to starboard.
  EXPECT_GT(moment_for(math::deg_to_rad(179.0), math::deg_to_rad(-179.0)), 0.0);
  EXPECT_DOUBLE_EQ(moment_for(0.0, 3.0), h.max_yaw_moment_nm());
  EXPECT_TRUE(h.saturated());
  EXPECT_NEAR(h.max_yaw_moment_nm(), 445.0 * 1.2, 1e-9);  // (445 + 445) · B / 2
}

TEST(HeadingController, ReferenceTurnsAtTheRateLimit) {
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  ASSERT_TRUE(h.configure({}).empty());
  h.start(math::Time{});
  math::NavState n;
  n.valid = true;
  h.set_nav(n);
  h.set_command(setpoint(2.0, 1.0));
  for (int i = 0; i < 50; ++i) h.update(math::time_at(0.02 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(20));
  EXPECT_NEAR(h.reference_heading_rad(), 0.3 * 0.98, 1e-9);  // 49 periods at rest: low_speed_turn_rate_rps 0.3
  // At speed the limit is max_turn_rate_rps (0.15), from low_speed_mps (0.5 m/s) on; halfway
  // there it is halfway between.
  EXPECT_NEAR(h.nominal_turn_rate(0.0), 0.3, 1e-12);
  EXPECT_NEAR(h.nominal_turn_rate(0.25), 0.225, 1e-12);
  EXPECT_NEAR(h.nominal_turn_rate(0.5), 0.15, 1e-12);
  EXPECT_NEAR(h.nominal_turn_rate(1.5), 0.15, 1e-12);
  EXPECT_NEAR(h.max_turn_rate_at(0.0), 0.3, 1e-3);  // Morvarid's hull holds 0.3 rad/s at rest on half its moment
  EXPECT_NEAR(h.max_turn_rate_at(1.0), 0.15, 1e-3);
  HeadingController at_speed(def.hull, def.thrusters);
  ASSERT_TRUE(at_speed.configure({}).empty());
  at_speed.start(math::Time{});
  n.vel_water_body_mps = {1.0, 0.0};
  at_speed.set_nav(n);
  at_speed.set_command(setpoint(2.0, 1.0));
  for (int i = 0; i < 50; ++i)
    at_speed.update(math::time_at(0.02 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(20));
  EXPECT_NEAR(at_speed.reference_heading_rad(), 0.15 * 0.98, 1e-9);  // 49 periods at 0.15 rad/s at 1 m/s
}

TEST(HeadingController, ATurnToTheOppositeHeadingGoesOnTheWayItBegan) {
  // A setpoint dithering either side of dead astern (bow into a freshly estimated current):
  // the shortest way flips every cycle. The reference must still turn, one way, at the limit.
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  ASSERT_TRUE(h.configure({}).empty());
  h.start(math::Time{});
  math::NavState n;
  n.valid = true;
  h.set_nav(n);
  double previous = 0.0, way = 0.0;
  for (int i = 0; i < 100; ++i) {  // 2 s: the reference reaches 17°, still far from the setpoint
    const double dither = (i % 2 == 0 ? 1.0 : -1.0) * math::deg_to_rad(3.0);
    h.set_command(setpoint(math::wrap_pi(std::numbers::pi + dither), 0.0));
    h.update(math::time_at(0.02 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(20));
    const double moved = math::angle_difference(h.reference_heading_rad(), previous);
    if (i == 1) way = moved > 0.0 ? 1.0 : -1.0;
    if (i >= 1) {
      EXPECT_GT(moved * way, 0.0) << i;
    }
    previous = h.reference_heading_rad();
  }
  EXPECT_NEAR(std::abs(h.reference_heading_rad()), 0.3 * 1.98, 1e-9);  // 99 periods at 0.3 rad/s (at rest), one way
  // Once the setpoint leaves the band about the opposite heading, the short way applies again.
  const double ref = h.reference_heading_rad();
  h.set_command(setpoint(-ref, 0.0));
  h.update(math::time_at(2.0), std::chrono::milliseconds(20));
  EXPECT_LT(std::abs(h.reference_heading_rad()), std::abs(ref));
}

TEST(HeadingController, GainsAreScheduledOnSpeedAndEveryDesignIsStable) {
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  ASSERT_TRUE(h.configure({}).empty());
  const auto& m = def.hull;
  // The schedule spans the model's top speed (full thrust, steady surge: 3.8 m/s).
  const std::size_t last = HeadingController::kScheduleSize - 1;
  EXPECT_NEAR(h.schedule_speed_mps(last), 3.8, 0.01);
  for (std::size_t i = 0; i <= last; ++i) {
    EXPECT_GT(h.design_spectral_radius(i), 0.0) << i;  // 0 would be a failed Riccati solution
    EXPECT_LT(h.design_spectral_radius(i), 1.0) << i;
  }
  // At rest the sway–yaw coupling vanishes and the sway gain with it; at speed the sway
  // feedback grows (the Munk moment grows like u²) and stays of the sign that counters it.
  EXPECT_NEAR(h.gains_at(0.0).k_sway, 0.0, 1e-6);
  EXPECT_LT(h.gains_at(1.0).k_sway, 0.0);
  EXPECT_LT(h.gains_at(3.8).k_sway, h.gains_at(1.0).k_sway);
  EXPECT_DOUBLE_EQ(h.gains_at(-1.0).k_sway, -h.gains_at(1.0).k_sway);
  EXPECT_GT(h.gains_at(3.8).k_yaw_rate, h.gains_at(0.0).k_yaw_rate);
  EXPECT_GT(h.gains_at(1.0).k_heading, 0.0);
  // Independent check of the turn-rate limit on the model (REFERENCE.md §2.1 at ṙ = v̇ = 0):
  // the steady-turn moment at the limit is at most half the full moment, and the limit falls
  // with speed once the hull is directionally unstable.
  auto turn_moment = [&](double u, double r) {
    const double side = -m.m11_kg * u * r;
    double lo = -10.0, hi = 10.0;  // d_v(v) = side, monotone
    for (int i = 0; i < 100; ++i) {
      const double v = 0.5 * (lo + hi);
      (math::axis_damping(m.dv, m.dv2, m.dv3, v) < side ? lo : hi) = v;
    }
    return math::axis_damping(m.dr, m.dr2, m.dr3, r) - (m.m11_kg - m.m22_kg) * u * lo;
  };
  double previous = 1.0;
  for (double u : {1.0, 1.5, 2.0, 3.0, 3.8}) {
    const double r = h.max_turn_rate_at(u);
    EXPECT_LE(std::abs(turn_moment(u, r)), 0.5 * h.max_yaw_moment_nm() * 1.02) << u;
    EXPECT_LT(r, previous) << u;
    previous = r;
  }
  EXPECT_NEAR(h.max_turn_rate_at(3.8), 0.011, 0.001);
  EXPECT_NEAR(h.max_yaw_moment_nm(), 445.0 * 1.2, 1e-9);
  EXPECT_NEAR(h.max_moment_rate_nmps(), 220.0 * 1.2, 1e-9);  // both thrusters slewing oppositely
}

TEST(HeadingController, NinetyDegreeStepSettlesWithSmallOvershoot) {
  ControlLoop loop;
  loop.start({{0, 0}, 0.0, {1.0, 0, 0}});
  const double target = math::deg_to_rad(90.0);
  double max_heading = -10.0;
  double settle_t = -1.0;
  for (int i = 0; i < 3000; ++i) {  // 60 s
    loop.step(setpoint(target, 1.0));
    const double h = loop.sim.truth().heading_rad;
    max_heading = std::max(max_heading, h);
    const bool inside = std::abs(math::angle_difference(h, target)) < math::deg_to_rad(2.0);
    if (!inside) settle_t = -1.0;
    else if (settle_t < 0.0) settle_t = loop.t_s();
  }
  // ω ≈ 0.4 rad/s, ζ = 0.9 on the linear model; the model's quadratic yaw damping and the
  // rate limit of saturation make it slower: 25 s to ±2° and ≤ 5° overshoot is the honest bound.
  ASSERT_GT(settle_t, 0.0);
  EXPECT_LT(settle_t, 25.0);
  EXPECT_LT(math::rad_to_deg(max_heading - target), 5.0);
}

TEST(HeadingController, IntegralRemovesSteadyErrorFromAWeakThruster) {
  drivers::SimulationConfig cfg;
  ControlLoop loop(cfg);
  loop.start({{0, 0}, 0.0, {1.0, 0, 0}});
  loop.sim.set_thruster_effectiveness(1.0, 0.7);  // a constant turning moment to starboard
  double sum = 0.0;
  int count = 0;
  for (int i = 0; i < 15000; ++i) {  // 300 s; integral time 30 s
    loop.step(setpoint(0.0, 1.0));
    if (loop.t_s() > 200.0) {
      sum += math::angle_difference(loop.sim.truth().heading_rad, 0.0);
      ++count;
    }
  }
  // Without the integral the steady error would be N_fault / kp ≈ 9 N·m / 165 N·m/rad ≈ 3°.
  EXPECT_LT(std::abs(math::rad_to_deg(sum / count)), 0.3);
}

TEST(HeadingController, AntiWindupLimitsOvershootAfterLongSaturation) {
  ControlLoop loop;
  loop.start({{0, 0}, 0.0, {1.0, 0, 0}});
  double max_heading = -10.0;
  const double target = math::deg_to_rad(179.0);
  for (int i = 0; i < 4000; ++i) {
    loop.step(setpoint(target, 1.0));
    max_heading = std::max(max_heading, loop.sim.truth().heading_rad);
  }
  // A wound-up integral (179° × ~10 s saturated) would carry the heading far past the target
  // and across ±π; with conditional integration it stays within a few degrees.
  EXPECT_LT(math::rad_to_deg(max_heading - target), 5.0);
  EXPECT_LT(std::abs(math::rad_to_deg(math::angle_difference(loop.sim.truth().heading_rad, target))), 1.0);
}

TEST(SpeedController, StepToOnePointFiveTracksWithoutOvershoot) {
  // The controller's own response: without the vehicle file's thruster rate limit, which the
  // controller does not model (with it the overshoot is 1.568 m/s, docs/validation.md).
  drivers::VehicleDefinition def = testing::morvarid();
  def.thrusters.max_rate_nps = 0.0;
  ControlLoop loop({}, def);
  loop.start();
  double max_u = 0.0;
  double u_at_20 = 0.0;
  for (int i = 0; i < 3000; ++i) {
    loop.step(setpoint(0.0, 1.5));
    max_u = std::max(max_u, loop.sim.truth().nu_water.x());
    if (i == 999) u_at_20 = loop.sim.truth().nu_water.x();
  }
  // Slew 0.2 m/s² → the reference reaches 1.5 m/s at 7.5 s; loop bandwidth 0.3 rad/s.
  EXPECT_NEAR(u_at_20, 1.5, 0.05);
  EXPECT_LT(max_u, 1.55);
  EXPECT_NEAR(loop.sim.truth().nu_water.x(), 1.5, 0.01);
}

TEST(SpeedController, IntegralRemovesErrorFromWeakThrusters) {
  ControlLoop loop;
  loop.start();
  loop.sim.set_thruster_effectiveness(0.8, 0.8);
  for (int i = 0; i < 6000; ++i) loop.step(setpoint(0.0, 1.0));
  // Pure feedforward + P would settle ≈ 0.05 m/s low; the integral (Ti = 20 s) removes it.
  EXPECT_NEAR(loop.sim.truth().nu_water.x(), 1.0, 0.01);
}

TEST(SpeedController, TurningInPlaceStemsTheCurrentAlongTheBow) {
  // Turn first with the setpoint dead astern: the cosine factor holds the speed at zero, and the
  // surge that stems the estimated current along the bow takes its place. Bow north, a 0.2 m/s
  // current towards north (from astern): 0.2 m/s astern through the water; without the current
  // estimate (or with the option off), zero.
  const auto def = testing::morvarid();
  for (const int mode : {0, 1, 2}) {  // stemming; no current estimate; option off
    SpeedController s(def.hull, def.thrusters);
    ASSERT_TRUE(s.configure({{"stem_current_in_turns", mode != 2}}).empty());
    s.start(math::Time{});
    math::NavState n;
    n.valid = true;
    n.current_valid = mode != 1;
    n.current_ned_mps = {0.2, 0.0};
    s.set_nav(n);
    GuidanceCommand c = setpoint(math::kPi, 1.0);
    c.turn_first = true;
    s.set_command(c);
    for (int i = 0; i < 100; ++i) s.update(math::time_at(0.02 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(20));
    EXPECT_NEAR(s.reference_mps(), mode == 0 ? -0.2 : 0.0, 1e-9) << mode;  // 2 s at 0.2 m/s² reaches it
  }
}

TEST(Controllers, StopAndInvalidNavigationGiveZeroOutput) {
  const auto def = testing::morvarid();
  HeadingController h(def.hull, def.thrusters);
  SpeedController s(def.hull, def.thrusters);
  ASSERT_TRUE(h.configure({}).empty());
  ASSERT_TRUE(s.configure({}).empty());
  h.start(math::Time{});
  s.start(math::Time{});
  math::NavState n;  // valid = false
  h.set_nav(n);
  s.set_nav(n);
  h.set_command(setpoint(1.0, 1.0));
  s.set_command(setpoint(1.0, 1.0));
  h.update(math::Time{}, {});
  s.update(math::Time{}, {});
  EXPECT_EQ(h.wrench().yaw_nm, 0.0);
  EXPECT_EQ(s.wrench().surge_n, 0.0);
  EXPECT_EQ(h.health().level, HealthLevel::Degraded);
  EXPECT_EQ(h.health().reason, "control.nav_invalid");
}

TEST(Controllers, UpdatesAllocateNothing) {
  ControlLoop loop;
  loop.start({{0, 0}, 0.0, {1.0, 0, 0}});
  loop.step(setpoint(0.5, 1.0));
  test::AllocationCounter counter;
  for (int i = 0; i < 500; ++i) loop.step(setpoint(0.5, 1.0));
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::tasks
