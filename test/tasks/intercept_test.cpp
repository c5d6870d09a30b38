#include "gannet/tasks/dlqr.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/random.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/intercept_guidance.hpp"
#include "gannet/tasks/target_tracker.hpp"

namespace gannet::tasks {
namespace {

using math::Vec3;

TEST(Dlqr, ScalarCaseMatchesTheClosedForm) {
  // x' = x + u, q = r = 1: P² − P − 1 = 0 → P = golden ratio, K = P / (1 + P).
  const auto res = solve_dlqr<1, 1>(math::Mat<1, 1>::Constant(1.0), math::Mat<1, 1>::Constant(1.0),
                                    math::Mat<1, 1>::Constant(1.0), math::Mat<1, 1>::Constant(1.0));
  ASSERT_TRUE(res.converged);
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  EXPECT_NEAR(res.riccati(0, 0), phi, 1e-12);
  EXPECT_NEAR(res.gain(0, 0), phi / (1.0 + phi), 1e-12);
}

TEST(Dlqr, DoubleIntegratorAgreesWithRiccatiIterationAndStabilises) {
  math::Mat<6, 6> f;
  math::Mat<6, 3> h;
  double_integrator_3d(1.0, f, h);
  math::Vec<6> qd;
  qd << 500, 500, 500, 0, 0, 0;  // seed 002 intercept weights
  const math::Mat<6, 6> q = qd.asDiagonal();
  const math::Mat3 r = math::Mat3::Identity();
  const auto res = solve_dlqr<6, 3>(f, h, q, r);
  ASSERT_TRUE(res.converged);
  EXPECT_LT(res.residual, 1e-10);
  // Independent check: iterate the Riccati difference equation to its fixed point.
  math::Mat<6, 6> p = q;
  for (int i = 0; i < 5000; ++i) {
    const math::Mat<3, 6> k = (r + h.transpose() * p * h).inverse() * h.transpose() * p * f;
    p = f.transpose() * p * f - f.transpose() * p * h * k + q;
  }
  const math::Mat<3, 6> k_iter = (r + h.transpose() * p * h).inverse() * h.transpose() * p * f;
  EXPECT_LT((k_iter - res.gain).norm(), 1e-8 * k_iter.norm());
  // Closed loop F − H K is stable (every eigenvalue inside the unit circle) iff its powers go
  // to zero: by Gelfand's formula ‖A^k‖^(1/k) → ρ(A), so ‖A^256‖ < 1e-6 bounds ρ below 0.95.
  // (Checked by powers rather than Eigen's EigenSolver, whose instantiation alone took GCC a
  // minute of this file's compile time.)
  math::Mat<6, 6> power = f - h * res.gain;
  for (int i = 0; i < 8; ++i) power = power * power;  // A^256
  EXPECT_LT(power.norm(), 1e-6);
  // Decoupled axes: K = [k1 I, k2 I].
  EXPECT_NEAR(res.gain(0, 0), res.gain(1, 1), 1e-9);
  EXPECT_NEAR(res.gain(0, 1), 0.0, 1e-9);
  EXPECT_GT(res.gain(0, 3), 0.0);
}

TEST(InterceptLaws, PursuitTurnsTowardsTheTargetAndSaturates) {
  const math::Vec2 right = intercept::pursuit({100.0, 10.0, 0.0}, 3.0, 0.5);
  EXPECT_GT(right.x(), 0.0);                    // target to starboard → yaw to starboard
  EXPECT_NEAR(right.x(), 3.0 * std::atan2(10.0, std::hypot(100.0, 10.0)), 1e-12);
  const math::Vec2 below = intercept::pursuit({100.0, 0.0, 10.0}, 3.0, 0.5);
  EXPECT_GT(below.y(), 0.0);                    // body z down: turn downwards
  const math::Vec2 big = intercept::pursuit({10.0, 50.0, 50.0}, 3.0, 0.5);
  EXPECT_NEAR(big.norm(), 0.5, 1e-12);          // |(q, r)| ≤ 0.5 rad/s, direction kept
  EXPECT_NEAR(big.x(), big.y(), 1e-12);
}

TEST(InterceptLaws, ProportionalNavigationNullsTheLineOfSightRate) {
  // Target ahead drifting to starboard: LOS rotates to starboard → turn to starboard.
  const math::Vec2 u = intercept::proportional_navigation({200.0, 0.0, 0.0}, {-40.0, 5.0, 0.0}, 20.0, 4.0, 0.5);
  // |ω| = 5/200, magnitude 4·|vb|·|ω|/20.
  EXPECT_NEAR(u.x(), 4.0 * std::hypot(40.0, 5.0) * (5.0 / 200.0) / 20.0, 1e-12);
  EXPECT_NEAR(u.y(), 0.0, 1e-12);
  // Collision course: relative velocity along the line of sight → no command.
  const math::Vec2 z = intercept::proportional_navigation({200.0, 30.0, -10.0}, {-40.0, -6.0, 2.0}, 20.0, 4.0, 0.5);
  EXPECT_NEAR(z.norm(), 0.0, 1e-12);
}

TEST(InterceptGuidance, RejectsUnknownLawAndFaultsLqrWithoutRange) {
  InterceptGuidance g;
  const auto d = g.configure({{"law", std::string("magic")}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "intercept.law");
  ASSERT_TRUE(g.configure({{"law", std::string("lqr")}}).empty());
  g.start(math::Time{});
  math::KinematicState3D own;
  own.speed_mps = 20.0;
  g.set_own(own);
  g.set_target_angles({0.1, 0.0, 0.01, 0.0});
  g.update(math::Time{}, {});
  EXPECT_FALSE(g.command().valid);
  EXPECT_EQ(g.health().level, HealthLevel::Fault);
  EXPECT_EQ(g.health().reason, "intercept.lqr_needs_range");
}

TEST(InterceptGuidance, PitchesDownForATargetBelowAndAllocatesNothing) {
  InterceptGuidance g;
  ASSERT_TRUE(g.configure({{"law", std::string("pursuit")}}).empty());
  g.start(math::Time{});
  math::KinematicState3D own;
  own.heading_rad = math::kPi / 2;
  own.speed_mps = 20.0;
  g.set_own(own);
  g.set_target({0.0, 500.0, 80.0}, {0.0, -40.0, 0.0});  // ahead (east) and 80 m deeper
  g.update(math::Time{}, {});
  ASSERT_TRUE(g.command().valid);
  EXPECT_LT(g.command().pitch_rate_rps, 0.0);
  EXPECT_NEAR(g.command().yaw_rate_rps, 0.0, 1e-12);
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) g.update(math::time_at(0.1 * i), std::chrono::milliseconds(100));
  EXPECT_EQ(counter.count(), 0u);
}

// A restored law keeps its latches: restored just after the closest approach, it declares the
// pass at the same update as the uninterrupted one; a fresh one (never saw it close in) never does.
TEST(InterceptGuidance, ARestoredLawDeclaresThePassWhereTheUninterruptedOneDoes) {
  InterceptGuidance a, b, fresh;
  for (InterceptGuidance* g : {&a, &b, &fresh}) ASSERT_TRUE(g->configure({{"law", std::string("pn")}}).empty());
  a.start(math::Time{});
  math::KinematicState3D own;
  own.heading_rad = math::kPi / 2;
  own.speed_mps = 5.0;
  const Vec3 p0{5.0, 100.0, 0.0}, v{0.0, -10.0, 0.0};  // closest 5 m at t = 10 s
  auto step = [&](InterceptGuidance& g, int k) {
    g.set_own(own);
    g.set_target(p0 + 0.1 * k * v, v);
    g.update(math::time_at(0.1 * k), std::chrono::milliseconds(100));
    TaskEvent e;
    bool passed = false;
    while (g.poll_event(e)) passed = passed || (e.kind == TaskEventKind::Done && e.code == "intercept.passed");
    return passed;
  };
  int k = 0;
  for (; k <= 101; ++k) ASSERT_FALSE(step(a, k));  // 0.1 m past the closest point: opening
  const TaskSnapshot s = a.snapshot();
  EXPECT_EQ(s.version, 1u);
  b.start(math::time_at(0.1 * k));
  fresh.start(math::time_at(0.1 * k));
  ASSERT_EQ(b.restore(s), RestoreResult::Ok);
  int passed_a = -1, passed_b = -1, passed_fresh = -1;
  for (; k <= 200; ++k) {
    if (step(a, k) && passed_a < 0) passed_a = k;
    if (step(b, k) && passed_b < 0) passed_b = k;
    if (step(fresh, k) && passed_fresh < 0) passed_fresh = k;
    EXPECT_EQ(b.command().yaw_rate_rps, a.command().yaw_rate_rps);
  }
  EXPECT_GT(passed_a, 101);
  EXPECT_EQ(passed_b, passed_a);
  EXPECT_EQ(passed_fresh, -1);
  EXPECT_EQ(b.snapshot(), a.snapshot());
}

TEST(TargetTracker, NoiseFreeObservationsConvergeToTheTrueTrack) {
  TargetTracker t;
  ASSERT_TRUE(t.configure({}).empty());
  t.start(math::Time{});
  const Vec3 p0{800.0, -300.0, 50.0};
  const Vec3 v{-3.0, 4.0, 0.5};
  for (int k = 0; k <= 600; ++k) {
    const math::Time now = math::time_at(0.1 * k);
    const Vec3 own{2.0 * k * 0.1, 0.0, 10.0};
    t.push(observe(own, p0 + 0.1 * k * v, now));
    t.update(now, std::chrono::milliseconds(100));
  }
  EXPECT_LT((t.position_ned_m() - (p0 + 60.0 * v)).norm(), 0.01);
  EXPECT_LT((t.velocity_ned_mps() - v).norm(), 0.01);
}

TEST(TargetTracker, RangeAngleFilterIsConsistent) {
  // Average NEES over 200 seeded runs at t = 60 s, with a process intensity near zero to match
  // the constant-velocity target (q = 1 would model manoeuvres that never come and make the
  // filter conservative: NEES ≈ 3). The filter is then exact but for the linearised
  // conversion of (r, α, β) to position (1° at ≥ 400 m keeps it small), so the mean NEES
  // should be that of χ²(6), 6; the 95 % band of a 200-sample mean is 6 ± 0.5. A wider band,
  // [5, 7], allows for the conversion's second-order bias and no more.
  double nees = 0.0;
  const int runs = 200;
  for (int run = 0; run < runs; ++run) {
    math::Rng rng(11, static_cast<std::uint64_t>(run));
    TargetTracker t;
    ASSERT_TRUE(t.configure({{"process_intensity", 1e-3}}).empty());
    t.start(math::Time{});
    const Vec3 p0{1500.0, 400.0, 80.0};
    const Vec3 v{-10.0, 3.0, 0.0};
    for (int k = 0; k <= 600; ++k) {
      const math::Time now = math::time_at(0.1 * k);
      TargetObservation o = observe(Vec3::Zero(), p0 + 0.1 * k * v, now);
      o.range_m += 10.0 * rng.normal();
      o.bearing_rad += math::deg_to_rad(1.0) * rng.normal();
      o.elevation_rad += math::deg_to_rad(1.0) * rng.normal();
      t.push(o);
      t.update(now, std::chrono::milliseconds(100));
    }
    math::Vec<6> e;
    e << t.position_ned_m() - (p0 + 60.0 * v), t.velocity_ned_mps() - v;
    nees += e.dot(t.covariance().ldlt().solve(e));
  }
  nees /= runs;
  EXPECT_GT(nees, 5.0);
  EXPECT_LT(nees, 7.0);
}

// A mothership on a steady 1.5°/s turn at 1 m/s, seen from 5 m with dock's small process
// noise (q = 0.001) and the range error the sensor has there (±0.5 m, 10 % of the range): the
// constant-velocity filter lags her by a / ω_n² (metres); with the turn model (turn_rate_time_s)
// the velocity turns in the prediction and the lag goes. Largest error after 400 s, measured:
// 1.68 m and 0.16 m.
TEST(TargetTracker, TurnModelTracksASteadyTurnWithoutTheConstantVelocityLag) {
  const double w = math::deg_to_rad(1.5), u = 1.0, radius = u / w;
  auto truth = [&](double t) { return Vec3{radius * std::sin(w * t), radius * (1.0 - std::cos(w * t)), 0.0}; };
  double err[2] = {0, 0};
  for (int model = 0; model < 2; ++model) {
    math::Rng rng(5, 1);
    TargetTracker t;
    ASSERT_TRUE(t.configure({{"process_intensity", 1e-3}, {"turn_rate_time_s", model == 0 ? 0.0 : 60.0}}).empty());
    t.start(math::Time{});
    for (int k = 0; k <= 6000; ++k) {
      const double ts = 0.1 * k;
      const math::Time now = math::time_at(ts);
      const Vec3 target = truth(ts);
      const Vec3 own = target + Vec3{5.0 * std::sin(w * ts), -5.0 * std::cos(w * ts), 0.0};  // 5 m abeam
      TargetObservation o = observe(own, target, now);
      o.range_m += std::clamp(10.0 * rng.normal(), -0.5, 0.5);
      o.bearing_rad += math::deg_to_rad(1.0) * rng.normal();
      t.push(o);
      t.update(now, std::chrono::milliseconds(100));
      if (ts >= 400.0) err[model] = std::max(err[model], (t.position_ned_m() - target).norm());
    }
    if (model == 1) {
      EXPECT_NEAR(t.turn_rate_rps(), w, 0.1 * w);
    }
  }
  EXPECT_GT(err[0], 1.0);  // the constant-velocity lag this model is for
  EXPECT_LT(err[1], 0.3);  // the docking tolerance's scale
}

TEST(TargetTracker, AngleOnlyFilterEstimatesTheLineOfSightRate) {
  TargetTracker t;
  ASSERT_TRUE(t.configure({{"mode", std::string("angle")}}).empty());
  t.start(math::Time{});
  for (int k = 0; k <= 300; ++k) {
    const math::Time now = math::time_at(0.1 * k);
    TargetObservation o;
    o.stamp = now;
    o.bearing_rad = 0.2 + 0.01 * 0.1 * k;  // 0.01 rad/s
    o.elevation_rad = -0.1 - 0.002 * 0.1 * k;
    t.push(o);
    t.update(now, std::chrono::milliseconds(100));
  }
  EXPECT_NEAR(t.angles()[2], 0.01, 1e-4);
  EXPECT_NEAR(t.angles()[3], -0.002, 1e-4);
  EXPECT_FALSE(t.configure({{"mode", std::string("sonar")}}).empty());
}

TEST(DockingGuidance, SwitchesStagesOnTheStatedConditions) {
  DockingGuidance d;
  ASSERT_TRUE(d.configure({{"side", std::string("port")}}).empty());
  d.start(math::Time{});
  const Vec3 pp{100.0, 0.0, 0.0};
  const Vec3 pv{1.0, 0.0, 0.0};  // platform going north at 1 m/s
  math::KinematicState3D own;
  own.heading_rad = 0.0;
  own.speed_mps = 1.0;
  // Stage 1 goal: 10 m astern, 20 m to port (west) → (90, −20).
  own.pos_ned_m = {90.0, -16.0, 0.0};  // 4 m away: not yet
  d.set_own(own);
  d.set_platform(pp, pv);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Approach);
  EXPECT_NEAR(d.goal_error().y(), -4.0, 1e-9);
  own.pos_ned_m = {90.0, -17.5, 0.0};  // 2.5 m < 3 m
  d.set_own(own);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Alongside);
  own.pos_ned_m = {100.5, -5.5, 0.0};  // 0.7 m from (100, −5) < 1 m
  d.set_own(own);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Final);
  own.pos_ned_m = {100.1, -0.1, 0.0};  // 0.14 m, same velocity as the platform
  d.set_own(own);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Docked);
  TaskEvent ev;
  bool done = false;
  while (d.poll_event(ev)) done = done || (ev.kind == TaskEventKind::Done && ev.code == "dock.docked");
  EXPECT_TRUE(done);
  own.pos_ned_m = {103.0, 0.0, 0.0};  // pushed 3 m off: back to the final approach
  d.set_own(own);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Final);
  EXPECT_EQ(d.health().reason, "dock.lost");
}

// The constant-bearing law asks for the platform's velocity plus at most the stage's margin
// towards the goal: far away the full margin along the line to it, near it proportionally
// (U_a/Δ = cb_bandwidth_per_s), and no turn rates.
TEST(DockingGuidance, ConstantBearingAsksForThePlatformsVelocityPlusTheMarginTowardsTheGoal) {
  DockingGuidance d;
  ASSERT_TRUE(d.configure({{"side", std::string("port")}, {"law", std::string("constant_bearing")}, {"max_speed_mps", 2.0}}).empty());
  d.start(math::Time{});
  const Vec3 pp{100.0, 0.0, 0.0};
  const Vec3 pv{1.0, 0.0, 0.0};
  math::KinematicState3D own;
  own.speed_mps = 1.0;
  own.pos_ned_m = {90.0, -520.0, 0.0};  // 500 m west of the stage 1 goal (90, −20)
  d.set_own(own);
  d.set_platform(pp, pv);
  d.update(math::Time{}, {});
  TurnRateCommand c = d.command();
  ASSERT_TRUE(c.valid && c.has_velocity);
  EXPECT_EQ(c.yaw_rate_rps, 0.0);
  // 1 m/s north plus 2 m/s (the approach margin) east, times 500/√(500² + 20²): 2.23 m/s, capped at 2.
  const Vec3 uncapped = pv + 2.0 * 500.0 / std::sqrt(500.0 * 500.0 + 20.0 * 20.0) * Vec3{0.0, 1.0, 0.0};
  EXPECT_NEAR(uncapped.norm(), 2.2346, 1e-4);
  EXPECT_NEAR(c.speed_mps, 2.0, 1e-9);
  EXPECT_NEAR(c.velocity_ned_mps.normalized().dot(uncapped.normalized()), 1.0, 1e-12);
  // 1 m from the goal, abeam: Δ = 2 / 0.1 = 20 m, so 2/√401 ≈ 0.1 m/s towards it.
  own.pos_ned_m = {90.0, -21.0, 0.0};
  d.set_own(own);
  d.update(math::Time{}, {});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Alongside);  // inside the 3 m switch: stage 2's goal now
  c = d.command();
  const Vec3 e = Vec3{100.0, -5.0, 0.0} - own.pos_ned_m;
  const Vec3 expected = pv + 1.0 / std::sqrt(e.squaredNorm() + 10.0 * 10.0) * e;  // stage 2: margin 1, Δ 10 m
  EXPECT_NEAR((c.velocity_ned_mps - expected).norm(), 0.0, 1e-9);
}

// With dock_dwell_s the contact is declared only once the vehicle has stayed inside the
// radius for the dwell and the goal error moved by less than the relative-speed bound times
// that time; swinging through the point at 0.3 m/s does not dock, holding it does.
TEST(DockingGuidance, DwellDocksOnAHeldPointNotOnASwingThroughIt) {
  DockingGuidance d;
  ASSERT_TRUE(d.configure({{"law", std::string("constant_bearing")}, {"dock_dwell_s", 3.0}}).empty());
  d.start(math::Time{});
  const Vec3 pv{1.0, 0.0, 0.0};
  math::KinematicState3D own;
  own.speed_mps = 1.0;
  auto step = [&](double t_s, const Vec3& rel) {  // rel: own position minus the platform's
    const Vec3 pp = pv * t_s;
    own.pos_ned_m = pp + rel;
    d.set_own(own);
    d.set_platform(pp, pv);
    d.update(math::time_at(t_s), std::chrono::milliseconds(100));
  };
  // Stage 1 goal (10 m astern, 20 m to starboard), then stage 2's (5 m abeam), then final.
  step(0.0, {-10.0, 20.0, 0.0});
  step(0.1, {0.0, 5.0, 0.0});
  step(0.2, {0.0, 0.5, 0.0});
  ASSERT_EQ(d.stage(), DockingGuidance::Stage::Final);
  // Through the point at 0.3 m/s across: inside 0.2 m for 1.3 s, never docked.
  double t = 0.3;
  for (double y = 0.5; y > -0.5; y -= 0.03, t += 0.1) step(t, {0.0, y, 0.0});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Final);
  // Held 0.1 m off, creeping at 0.02 m/s: docked after 3 s, not before.
  for (int k = 0; k < 29; ++k, t += 0.1) step(t, {0.0, 0.1 - 0.002 * k, 0.0});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Final);
  for (int k = 0; k < 3; ++k, t += 0.1) step(t, {0.0, 0.04, 0.0});
  EXPECT_EQ(d.stage(), DockingGuidance::Stage::Docked);
}

TurnRateCurve curve_of(std::span<const double> rates, double step) {
  TurnRateCurve c;
  c.set(rates, step);
  return c;
}

// The speed limit for a turn: the fastest speed at which the hull's sustainable turn rate is
// turn_gain_per_s × |heading error|, read off the curve with the crossing interpolated; no limit
// without a gain, without a curve, or when even the top speed's rate suffices; the speed of the
// fastest turn for a turn faster than any; never below min_speed_mps. A synthetic curve, exact in
// binary steps of 0.05 rad/s per m/s: 0.15 rad/s up to 1 m/s, then 0.05 rad/s less per m/s.
TEST(DockingGuidance, TurnLimitedSpeedIsTheFastestAtWhichTheHullMakesTheTurnAsked) {
  std::array<double, TurnRateCurve::kSamples> rate{};
  for (std::size_t i = 0; i < rate.size(); ++i) rate[i] = std::max(0.01, 0.15 - 0.05 * std::max(0.0, 0.1 * static_cast<double>(i) - 1.0));
  DockingGuidance off;
  ASSERT_TRUE(off.configure({{"law", std::string("constant_bearing")}}).empty());  // turn_gain_per_s 0
  off.set_turn_rate_curve(curve_of(rate, 0.1));
  EXPECT_TRUE(std::isinf(off.turn_limited_speed_mps(1.0)));
  DockingGuidance d;
  ASSERT_TRUE(d.configure({{"law", std::string("constant_bearing")}, {"turn_gain_per_s", 0.25}, {"min_speed_mps", 0.3}}).empty());
  EXPECT_TRUE(std::isinf(d.turn_limited_speed_mps(1.0)));  // no curve yet
  d.set_turn_rate_curve(curve_of(rate, 0.1));
  EXPECT_TRUE(std::isinf(d.turn_limited_speed_mps(0.0)));   // on course: the top speed turns enough
  EXPECT_TRUE(std::isinf(d.turn_limited_speed_mps(0.02)));  // 0.005 rad/s: 4 m/s still gives 0.01
  EXPECT_NEAR(d.turn_limited_speed_mps(0.2), 3.0, 1e-9);    // 0.05 rad/s at 3 m/s
  EXPECT_NEAR(d.turn_limited_speed_mps(-0.3), 2.5, 1e-9);   // 0.075 rad/s, either way round
  EXPECT_NEAR(d.turn_limited_speed_mps(0.5), 1.5, 1e-9);    // 0.125 rad/s
  EXPECT_NEAR(d.turn_limited_speed_mps(math::kPi), 1.0, 1e-9);  // beyond 0.15: the fastest turn's speed
  DockingGuidance floor;
  ASSERT_TRUE(floor.configure({{"law", std::string("constant_bearing")}, {"turn_gain_per_s", 0.25}, {"min_speed_mps", 1.2}}).empty());
  floor.set_turn_rate_curve(curve_of(rate, 0.1));
  EXPECT_NEAR(floor.turn_limited_speed_mps(math::kPi), 1.2, 1e-12);
  test::AllocationCounter counter;
  double sum = 0.0;
  for (int i = 0; i < 100; ++i) sum += d.turn_limited_speed_mps(0.01 * i);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(sum, 0.0);
}

// approach_turn_limit: on the outside of a turn the approach goal (10 m astern, 20 m to port of a
// 1.5 m/s platform turning 0.08 rad/s to starboard) would move at |(1.5 + 1.6, −0.8)| = 3.2 m/s,
// while the hull sustains 1.25 × 0.08 = 0.1 rad/s only up to 2 m/s (the curve of the test above):
// the offset is scaled by k with |(1.5 + 1.6 k, −0.8 k)| = 2, 3.2 k² + 4.8 k − 1.75 = 0,
// k = 0.3033. Inside the turn (starboard) the goal is slower than that and keeps its place.
TEST(DockingGuidance, ApproachGoalOutsideATurnMovesNoFasterThanTheHullSustainsHerTurn) {
  std::array<double, TurnRateCurve::kSamples> rate{};
  for (std::size_t i = 0; i < rate.size(); ++i) rate[i] = std::max(0.01, 0.15 - 0.05 * std::max(0.0, 0.1 * static_cast<double>(i) - 1.0));
  constexpr double kOmega = 0.08, kSpeed = 1.5, kDt = 0.1;
  auto goal_offset = [&](const std::string& side, bool limit) {
    DockingGuidance d;
    EXPECT_TRUE(d.configure({{"law", std::string("constant_bearing")}, {"side", side}, {"approach_turn_limit", limit},
                             {"course_rate_time_s", 0.1}})
                    .empty());
    d.set_turn_rate_curve(curve_of(rate, 0.1));
    d.start(math::Time{});
    math::KinematicState3D own;
    own.pos_ned_m = {1000.0, 1000.0, 0.0};
    double course = 0.0;
    for (int k = 0; k < 60; ++k, course += kOmega * kDt) {
      d.set_own(own);
      d.set_platform(Vec3::Zero(), kSpeed * Vec3{std::cos(course), std::sin(course), 0.0});
      d.update(math::time_at(kDt * k), std::chrono::milliseconds(100));
    }
    EXPECT_EQ(d.stage(), DockingGuidance::Stage::Approach);
    const double c = course - kOmega * kDt;  // the platform's course at the last update
    const Vec3 r = d.goal_error() + own.pos_ned_m;  // the goal's offset from the platform (at the origin)
    return Vec3{std::cos(c) * r.x() + std::sin(c) * r.y(), -std::sin(c) * r.x() + std::cos(c) * r.y(), 0.0};  // ahead, right
  };
  const double k = (-4.8 + std::sqrt(4.8 * 4.8 + 4.0 * 3.2 * 1.75)) / (2.0 * 3.2);
  EXPECT_NEAR(k, 0.3033, 1e-4);
  const Vec3 port = goal_offset("port", true);
  EXPECT_NEAR(port.x(), -10.0 * k, 1e-6);
  EXPECT_NEAR(port.y(), -20.0 * k, 1e-6);
  const Vec3 port_fixed = goal_offset("port", false);
  EXPECT_NEAR(port_fixed.x(), -10.0, 1e-9);
  EXPECT_NEAR(port_fixed.y(), -20.0, 1e-9);
  const Vec3 starboard = goal_offset("starboard", true);  // inside: |(1.5 − 1.6, −0.8)| = 0.81 m/s
  EXPECT_NEAR(starboard.x(), -10.0, 1e-9);
  EXPECT_NEAR(starboard.y(), 20.0, 1e-9);
}

TEST(DockingGuidance, ValidatesSideAndSpeedLaw) {
  DockingGuidance d;
  const auto diags =
      d.configure({{"side", std::string("up")}, {"speed_law", std::string("fast")}, {"law", std::string("pid")}});
  ASSERT_EQ(diags.size(), 3u);
  EXPECT_EQ(diags[0].code, "dock.side");
  EXPECT_EQ(diags[1].code, "dock.law");
  EXPECT_EQ(diags[2].code, "dock.speed_law");
}

}  // namespace
}  // namespace gannet::tasks
