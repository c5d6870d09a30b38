#include "gannet/tasks/path.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/tasks/los_guidance.hpp"
#include "gannet/tasks/obstacle_avoidance.hpp"
#include "gannet/tasks/search_ball_guidance.hpp"
#include "gannet/tasks/serret_frenet_guidance.hpp"
#include "gannet/tasks/station_keeping.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/intercept_guidance.hpp"
#include "gannet/tasks/target_tracker.hpp"
#include "guidance_harness.hpp"

namespace gannet::tasks {
namespace {

using testing::ControlLoop;

Path straight_east(double length_m, double speed_mps = 1.0) {
  return Path({{{0.0, 0.0}, speed_mps, false}, {{0.0, length_m}, speed_mps, false}});
}

math::NavState nav_at(double n, double e, double heading) {
  math::NavState s;
  s.valid = true;
  s.pos_ned_m = {n, e};
  s.heading_rad = heading;
  s.vel_water_body_mps = {1.0, 0.0};
  s.vel_ned_mps = math::body_to_ned({1.0, 0.0}, heading);
  return s;
}

TEST(Path, SurveyHasThreeLinesAndTwoUTurnsOfTheReferenceScenario) {
  SurveySpec spec;  // REFERENCE.md §2.3: 800 m lines, 150 m apart
  spec.line_heading_rad = math::kPi / 2;  // lines run east
  const Path p = make_survey_path(spec);
  ASSERT_TRUE(p.validate().empty());
  // 3 × 800 m + 2 semicircles of radius 75 m, sampled as chords of ≤ 2 m (length error < 0.01 %).
  EXPECT_NEAR(p.length(), 2400.0 + 2.0 * math::kPi * 75.0, 0.1);
  EXPECT_NEAR(p.points().back().pos_ned_m.x(), 300.0, 1e-9);  // third line 300 m to port (north)
  EXPECT_NEAR(p.points().back().pos_ned_m.y(), 800.0, 1e-9);
  double line_length = 0.0;
  double max_curv = 0.0;
  for (std::size_t i = 0; i < p.segments(); ++i) {
    if (!p.point(i).turn) line_length += p.segment_length(i);
    max_curv = std::max(max_curv, std::abs(p.curvature(i)));
  }
  EXPECT_NEAR(line_length, 2400.0, 1e-6);
  EXPECT_NEAR(max_curv, 1.0 / 75.0, 1e-4);
  // The first U-turn turns to port, the second to starboard (lawn-mowing).
  std::size_t i = 0;
  while (!p.point(i).turn) ++i;
  EXPECT_LT(p.curvature(i + 5), 0.0);
  while (p.point(i).turn) ++i;
  while (!p.point(i).turn) ++i;
  EXPECT_GT(p.curvature(i + 5), 0.0);
}

TEST(PathTracker, CrossTrackIsPositiveToStarboardAndSegmentsAdvance) {
  const Path p({{{0, 0}, 1.0, false}, {{100, 0}, 2.0, false}, {{100, 100}, 2.0, false}});
  PathTracker t;
  PathProgress pr = t.update(p, {50.0, 3.0}, 0.0, 2.0);  // north-going segment, vehicle to the east
  EXPECT_EQ(pr.segment, 0u);
  EXPECT_NEAR(pr.cross_track_m, 3.0, 1e-12);
  EXPECT_NEAR(pr.speed_ref_mps, 1.5, 1e-12);  // profile interpolated along the segment
  pr = t.update(p, {99.0, 10.0}, 2.0, 2.0);   // within the switch distance of the corner
  EXPECT_EQ(pr.segment, 1u);
  EXPECT_NEAR(pr.cross_track_m, 1.0, 1e-12);  // south of an east-going path is starboard
  EXPECT_NEAR(pr.path_angle_rad, math::kPi / 2, 1e-12);
  EXPECT_FALSE(pr.finished);
  pr = t.update(p, {100.0, 99.0}, 0.0, 2.0);
  EXPECT_TRUE(pr.finished);
  pr = t.update(p, {0.0, 0.0}, 0.0, 2.0);  // never goes back
  EXPECT_EQ(pr.segment, 1u);
}

TEST(LosGuidance, SteersToPortWhenToStarboardOfThePath) {
  LosGuidance g;
  ASSERT_TRUE(g.configure({{"integral_gain", 0.0}}).empty());
  ASSERT_TRUE(g.set_path(straight_east(500.0)));
  g.start(math::Time{});
  g.set_nav(nav_at(-5.0, 10.0, math::kPi / 2));  // south of an east-going path: starboard
  g.update(math::Time{}, {});
  ASSERT_EQ(g.command().mode, GuidanceCommand::Mode::Setpoint);
  EXPECT_NEAR(g.command().heading_rad, math::kPi / 2 - std::atan(5.0 / 8.0), 1e-12);
  g.set_nav(nav_at(5.0, 10.0, math::kPi / 2));
  g.update(math::Time{}, {});
  EXPECT_GT(g.command().heading_rad, math::kPi / 2);
}

TEST(LosGuidance, CurrentFeedforwardCrabsIntoTheEstimatedCurrent) {
  // On the path, heading east at 1 m/s, a 0.2 m/s current towards north (to port): the course
  // over the ground is east when the bow is asin(0.2) to starboard of it (off: on the path).
  for (const bool on : {false, true}) {
    LosGuidance g;
    ASSERT_TRUE(g.configure({{"integral_gain", 0.0}, {"current_feedforward", on}}).empty());
    ASSERT_TRUE(g.set_path(straight_east(500.0)));
    g.start(math::Time{});
    math::NavState s = nav_at(0.0, 10.0, math::kPi / 2);
    s.current_valid = true;
    s.current_ned_mps = {0.2, 0.0};
    g.set_nav(s);
    g.update(math::Time{}, {});
    EXPECT_NEAR(g.command().heading_rad, math::kPi / 2 + (on ? std::asin(0.2) : 0.0), 1e-12) << on;
  }
}

TEST(LosGuidance, RefusesPathWhileRunningAndFailsWithoutPath) {
  LosGuidance g;
  ASSERT_TRUE(g.configure({}).empty());
  g.start(math::Time{});
  EXPECT_FALSE(g.set_path(straight_east(100.0)));
  g.set_nav(nav_at(0, 0, 0));
  g.update(math::Time{}, {});
  EXPECT_EQ(g.command().mode, GuidanceCommand::Mode::Stop);
  TaskEvent ev;
  ASSERT_TRUE(g.poll_event(ev));  // Started
  ASSERT_TRUE(g.poll_event(ev));
  EXPECT_EQ(ev.kind, TaskEventKind::Failed);
  EXPECT_EQ(ev.code, "path.empty");
}

/// Runs a law on the Morvarid with perfect navigation; returns the mean |cross-track| over
/// the last `average_s` seconds of `duration_s`.
double steady_cross_track(PathFollower& law, const drivers::SimulationConfig& cfg, double duration_s,
                          double average_s) {
  ControlLoop loop(cfg);
  loop.start({{-20.0, 0.0}, math::kPi / 2, {1.0, 0.0, 0.0}});
  law.start(loop.now());
  double sum = 0.0;
  int n = 0;
  bool first = true;
  while (loop.t_s() < duration_s) {
    law.set_nav(loop.nav());
    law.update(loop.now(), first ? math::Duration::zero() : math::Duration(ControlLoop::kStep));
    first = false;
    loop.step(law.command());
    if (loop.t_s() > duration_s - average_s) {
      sum += std::abs(law.progress().cross_track_m);
      ++n;
    }
  }
  return sum / n;
}

TEST(LosGuidance, IntegralActionRemovesTheOffsetOfACrossCurrent) {
  drivers::SimulationConfig cfg;
  cfg.current.mean_ned_mps = {0.3, 0.0};  // 0.3 m/s towards north across an east-going line
  LosGuidance ilos;
  ASSERT_TRUE(ilos.configure({}).empty());
  ASSERT_TRUE(ilos.set_path(straight_east(2000.0)));
  LosGuidance plain;
  ASSERT_TRUE(plain.configure({{"integral_gain", 0.0}}).empty());
  ASSERT_TRUE(plain.set_path(straight_east(2000.0)));
  const double e_ilos = steady_cross_track(ilos, cfg, 600.0, 100.0);
  const double e_plain = steady_cross_track(plain, cfg, 600.0, 100.0);
  // Plain LOS needs a crab angle atan(0.3/1) ≈ 17° that only an offset e = Δ tan 17° ≈ 2.4 m
  // can produce; the integral state takes that role and drives e to ~0.
  EXPECT_GT(e_plain, 1.5);
  EXPECT_LT(e_ilos, 0.1);
}

TEST(LosGuidance, RaisesDoneOnceAndStopsAtTheEnd) {
  LosGuidance g;
  ASSERT_TRUE(g.configure({}).empty());
  ASSERT_TRUE(g.set_path(straight_east(60.0)));
  ControlLoop loop;
  loop.start({{0.0, 0.0}, math::kPi / 2, {1.0, 0.0, 0.0}});
  g.start(loop.now());
  int done = 0;
  bool first = true;
  for (int i = 0; i < 6000; ++i) {
    g.set_nav(loop.nav());
    g.update(loop.now(), first ? math::Duration::zero() : math::Duration(ControlLoop::kStep));
    first = false;
    loop.step(g.command());
    TaskEvent ev;
    while (g.poll_event(ev)) done += ev.kind == TaskEventKind::Done ? 1 : 0;
  }
  EXPECT_EQ(done, 1);
  EXPECT_EQ(g.command().mode, GuidanceCommand::Mode::Stop);
  EXPECT_EQ(loop.last_thrust.port_n, 0.0);
  // It coasts to rest a few metres past the end instead of circling back (Morvarid's surge
  // time constant is m11/du = 10 s: about 8 m of coasting from 1 m/s).
  EXPECT_LT(loop.sim.truth().nu_water.x(), 0.05);
  EXPECT_LT(std::abs(loop.sim.truth().pos_ned_m.y() - 60.0), 12.0);
}

// A path that ends the mission (stop_decel_mps2 > 0) brakes towards rest at its end: the speed
// over the ground at most sqrt(2 a (d + corner radius)), d the distance left to the arrival
// circle, the current along the leg taken off, and the command brakes while that binds; without
// it the path runs on at its speed.
TEST(LosGuidance, StopDecelBringsTheSpeedDownToRestAtTheEnd) {
  for (const double a : {0.0, 0.05}) {
    LosGuidance g;
    ASSERT_TRUE(g.configure({{"stop_decel_mps2", a}}).empty());
    ASSERT_TRUE(g.set_path(straight_east(100.0)));
    g.start(math::Time{});
    for (const double current : {0.0, 0.2}) {  // still water, then a current from astern
      for (const double e : {50.0, 95.0}) {
        math::NavState s = nav_at(0.0, e, math::kPi / 2);
        s.current_valid = current > 0.0;
        s.current_ned_mps = {0.0, current};
        g.set_nav(s);
        g.update(math::Time{}, {});
        ASSERT_EQ(g.command().mode, GuidanceCommand::Mode::Setpoint);
        const double to_circle = 100.0 - e - 2.0;  // arrival_radius_m 2, corner_radius_m 1.5 (defaults)
        const double expected = a > 0.0 ? std::min(1.0, std::sqrt(2.0 * a * (to_circle + 1.5)) - current) : 1.0;
        EXPECT_NEAR(g.command().speed_mps, expected, 1e-9) << a << " " << current << " " << e;
        EXPECT_EQ(g.command().brake, expected < 1.0) << a << " " << current << " " << e;
      }
    }
  }
}

TEST(LosGuidance, UpdateAllocatesNothing) {
  LosGuidance g;
  ASSERT_TRUE(g.configure({}).empty());
  ASSERT_TRUE(g.set_path(make_survey_path({})));
  g.start(math::Time{});
  g.set_nav(nav_at(1.0, 2.0, 0.0));
  g.update(math::Time{}, {});
  test::AllocationCounter counter;
  for (int i = 0; i < 1000; ++i) {
    g.set_nav(nav_at(0.01 * i, 2.0, 0.0));
    g.update(math::time_at(0.02 * i), std::chrono::milliseconds(20));
  }
  EXPECT_EQ(counter.count(), 0u);
}


/// Runs a path follower on the Morvarid (perfect navigation) for `seconds`; calls `each` after
/// every period.
template <class F>
void fly(PathFollower& law, ControlLoop& loop, double seconds, F&& each) {
  law.start(loop.now());
  bool first = true;
  const double end = loop.t_s() + seconds;
  while (loop.t_s() < end) {
    law.set_nav(loop.nav());
    law.update(loop.now(), first ? math::Duration::zero() : math::Duration(ControlLoop::kStep));
    first = false;
    loop.step(law.command());
    each();
  }
}

TEST(SearchBallGuidance, ThrustLawTurnsTowardsThePathOnEitherSide) {
  SearchBallGuidance g;
  ASSERT_TRUE(g.configure({}).empty());
  ASSERT_TRUE(g.set_path(Path([] {
    std::vector<PathPoint> pts;
    for (int i = 0; i <= 200; ++i) pts.push_back({{0.0, 2.0 * i}, 1.0, false});  // dense points, east
    return pts;
  }())));
  g.start(math::Time{});
  g.set_nav(nav_at(-3.0, 20.0, math::kPi / 2));  // 3 m to starboard (south) of the path, heading along it
  g.update(math::Time{}, {});
  ASSERT_EQ(g.command().mode, GuidanceCommand::Mode::Thrust);
  EXPECT_EQ(g.goals_found(), 2);
  EXPECT_GT(g.command().stbd_n, g.command().port_n);  // more starboard thrust: bow to port, towards the path
  g.set_nav(nav_at(3.0, 20.0, math::kPi / 2));
  g.update(math::Time{}, {});
  EXPECT_GT(g.command().port_n, g.command().stbd_n);
  // On the path but pointing 10° to starboard of it: the heading term turns it back to port.
  g.set_nav(nav_at(0.0, 20.0, math::kPi / 2 + math::deg_to_rad(10.0)));
  g.update(math::Time{}, {});
  EXPECT_GT(g.command().stbd_n, g.command().port_n);
  EXPECT_LE(std::max(std::abs(g.command().port_n), std::abs(g.command().stbd_n)), 150.0);  // seed runs' limit
}

TEST(SearchBallGuidance, StopsAtTheEndWhereThePublishedLawOscillates) {
  auto run = [](bool faithful, double& thrust_after, double& travel_after) {
    SearchBallGuidance g;
    EXPECT_TRUE(g.configure({{"faithful_end", faithful}}).empty());
    std::vector<PathPoint> pts;
    for (int i = 0; i <= 50; ++i) pts.push_back({{0.0, 2.0 * i}, 1.0, false});  // 100 m east
    EXPECT_TRUE(g.set_path(Path(pts)));
    ControlLoop loop;
    loop.start({{0.0, 0.0}, math::kPi / 2, {1.0, 0.0, 0.0}});
    double done_t = -1.0;
    math::Vec2 last = loop.sim.truth().pos_ned_m;
    thrust_after = travel_after = 0.0;
    fly(g, loop, 400.0, [&] {
      if (done_t < 0.0 && g.finished()) done_t = loop.t_s();
      if (done_t >= 0.0 && loop.t_s() > done_t + 60.0) {  // after the coast-down
        thrust_after += std::abs(loop.last_thrust.port_n) + std::abs(loop.last_thrust.stbd_n);
        travel_after += (loop.sim.truth().pos_ned_m - last).norm();
      }
      last = loop.sim.truth().pos_ned_m;
    });
    EXPECT_GT(done_t, 0.0);
  };
  double thrust = 0.0, travel = 0.0;
  run(false, thrust, travel);
  EXPECT_EQ(thrust, 0.0);  // the fix: Stop, zero thrust
  EXPECT_LT(travel, 1.0);  // at rest (no current)
  run(true, thrust, travel);
  EXPECT_GT(thrust, 0.0);   // the seed's behaviour: still motoring after the last goal ...
  EXPECT_GT(travel, 20.0);  // ... and hunting around it
}

TEST(SerretFrenetGuidance, ConvergesToThePathWhileTrackingTheSpeedProfile) {
  // 600 m east at 1.5 m/s, then 600 m at 0.8 m/s; start 30 m to port; 0.2 m/s cross current.
  std::vector<PathPoint> pts;
  for (int i = 0; i <= 600; ++i) pts.push_back({{0.0, 2.0 * i}, i < 300 ? 1.5 : 0.8, false});
  SerretFrenetGuidance g;
  ASSERT_TRUE(g.configure({}).empty());
  ASSERT_TRUE(g.set_path(Path(pts)));
  drivers::SimulationConfig cfg;
  cfg.current.mean_ned_mps = {0.2, 0.0};
  ControlLoop loop(cfg);
  loop.start({{30.0, 0.0}, math::kPi / 2, {1.0, 0.0, 0.0}});
  double max_e_late = 0.0, max_fast_err = 0.0, max_slow_err = 0.0;
  fly(g, loop, 1000.0, [&] {
    const double east = loop.sim.truth().pos_ned_m.y();
    const double u = loop.sim.truth().nu_water.x();
    if (east > 200.0) max_e_late = std::max(max_e_late, std::abs(g.progress().cross_track_m));
    if (east > 300.0 && east < 580.0) max_fast_err = std::max(max_fast_err, std::abs(u - 1.5));
    if (east > 700.0 && east < 1180.0) max_slow_err = std::max(max_slow_err, std::abs(u - 0.8));
  });
  // 30 m off at tanh approach (θa = 1 rad, k = 0.1 /m): captured well within 200 m; the
  // measured crab angle cancels the current, so no steady offset remains. The largest error
  // left (0.6 m measured) is at the speed step, where the crab angle the current needs jumps
  // from 7.6° to 14° and the 5 s crab filter lags it: 1 m bounds that transient.
  EXPECT_LT(max_e_late, 1.0);
  // Speed profile: within 0.05 m/s of 1.5 and 0.8 once each step has settled (100 m after it).
  EXPECT_LT(max_fast_err, 0.05);
  EXPECT_LT(max_slow_err, 0.05);
}

math::NavState moving_nav(double n, double e, double heading, double speed) {
  math::NavState s = nav_at(n, e, heading);
  s.vel_water_body_mps = {speed, 0.0};
  s.vel_ned_mps = math::body_to_ned({speed, 0.0}, heading);
  return s;
}

TEST(ObstacleAvoidance, PassesThroughWhenClearAndTakesTheTangentWhenBlocked) {
  ObstacleAvoidance a;
  ASSERT_TRUE(a.configure({}).empty());
  a.start(math::Time{});
  a.set_nav(moving_nav(0.0, 0.0, math::kPi / 2, 1.0));
  GuidanceCommand c = testing::setpoint(math::kPi / 2, 1.0);
  a.set_command(c);
  a.update(math::Time{}, {});
  EXPECT_FALSE(a.active());
  EXPECT_EQ(a.command().heading_rad, c.heading_rad);
  // A 70 m obstacle 60 m ahead, its centre 5 m to starboard (south) of the course: pass to port.
  const Obstacle o{1, {-5.0, 60.0}, 70.0, {0.0, 0.0}};
  a.set_obstacles(&o, 1);
  a.update(math::Time{}, {});
  EXPECT_TRUE(a.active());
  const double radius = 35.0 + 15.0 + 1.9;
  const double tangent = math::bearing_of(o.centre_ned_m) - std::asin(radius / o.centre_ned_m.norm());
  EXPECT_NEAR(a.command().heading_rad, tangent, 1e-9);
  EXPECT_LT(a.command().heading_rad, math::kPi / 2);  // to port
  // The side sticks even if noise puts the centre just to port of the course.
  const Obstacle o2{1, {1.0, 60.0}, 70.0, {0.0, 0.0}};
  a.set_obstacles(&o2, 1);
  a.update(math::Time{}, {});
  EXPECT_LT(a.command().heading_rad, math::kPi / 2);
}

TEST(ObstacleAvoidance, EmergencyStopWithHysteresis) {
  ObstacleAvoidance a;
  ASSERT_TRUE(a.configure({}).empty());
  a.start(math::Time{});
  a.set_command(testing::setpoint(0.0, 1.0));
  const Obstacle o{7, {0.0, 0.0}, 10.0, {0.0, 0.0}};
  a.set_obstacles(&o, 1);
  a.set_nav(moving_nav(-9.0, 0.0, 0.0, 1.0));  // edge 4 m, hull edge 2.1 m: inside 3 m
  a.update(math::Time{}, {});
  EXPECT_TRUE(a.emergency());
  EXPECT_EQ(a.command().mode, GuidanceCommand::Mode::Stop);
  EXPECT_EQ(a.health().level, HealthLevel::Fault);
  a.set_nav(moving_nav(-11.0, 0.0, 0.0, 1.0));  // 4.1 m: still inside the 6 m release distance
  a.update(math::Time{}, {});
  EXPECT_TRUE(a.emergency());
  a.set_nav(moving_nav(-14.0, 0.0, 0.0, 1.0));  // 7.1 m: released
  a.update(math::Time{}, {});
  EXPECT_FALSE(a.emergency());
  EXPECT_NE(a.command().mode, GuidanceCommand::Mode::Stop);
}

TEST(ObstacleAvoidance, SlowsDownStepByStepForCrossingTraffic) {
  ObstacleAvoidance a;
  ASSERT_TRUE(a.configure({}).empty());
  a.start(math::Time{});
  // A 4 m craft 60 m north, 60 m east, heading south at 1 m/s: it reaches our eastward track
  // where we will be in 60 s.
  const Obstacle o{3, {60.0, 60.0}, 4.0, {-1.0, 0.0}};
  double speed = 1.0;
  for (int i = 0; i <= 400; ++i) {  // 8 s at 50 Hz: steps every 2 s
    // The vehicle makes good the speed commanded (its own velocity is judged too).
    a.set_nav(moving_nav(0.0, 0.0, math::kPi / 2, speed));
    a.set_obstacles(&o, 1);
    a.set_command(testing::setpoint(math::kPi / 2, 1.0));
    a.update(math::time_at(0.02 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(20));
    speed = a.command().speed_mps;
  }
  EXPECT_TRUE(a.active());
  // 1.0 → 0.75 → 0.5 m/s: at 0.5 m/s the craft crosses 30 m ahead of us, outside the 18.9 m
  // safety radius, and the speed holds there (0.75 would bring the conflict back).
  EXPECT_DOUBLE_EQ(speed, 0.5);
}

TEST(ObstacleAvoidance, PotentialFieldRepelsAwayFromTheObstacleSide) {
  ObstacleAvoidance a;
  ASSERT_TRUE(a.configure({}).empty());
  a.start(math::Time{});
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Thrust;
  c.port_n = c.stbd_n = 48.0;
  const Obstacle o{5, {-10.0, 50.0}, 20.0, {0.0, 0.0}};  // ahead, to starboard
  a.set_obstacles(&o, 1);
  for (int i = 0; i < 10; ++i) {
    a.set_nav(moving_nav(0.0, 0.2 * i, math::kPi / 2, 1.0));  // closing: k1 grows
    a.set_command(c);
    a.update(math::time_at(0.1 * i), i == 0 ? math::Duration{} : std::chrono::milliseconds(100));
  }
  EXPECT_LT(a.command().port_n, 48.0);  // seed eq. 18: obstacle right → T_port −, T_stbd +
  EXPECT_GT(a.command().stbd_n, 48.0);
}

TEST(StationKeeping, HoldsInACurrentWithTheThrustersMostlyOff) {
  StationKeeping sk;
  ASSERT_TRUE(sk.configure({{"north_m", 50.0}, {"east_m", 0.0}, {"radius_m", 10.0}}).empty());
  drivers::SimulationConfig cfg;
  cfg.current.mean_ned_mps = {0.0, 0.15};  // 0.15 m/s towards east
  ControlLoop loop(cfg);
  loop.start();
  sk.start(loop.now());
  double max_d = 0.0;
  long off = 0, total = 0;
  bool first = true;
  while (loop.t_s() < 1500.0) {
    sk.set_nav(loop.nav());
    sk.update(loop.now(), first ? math::Duration::zero() : math::Duration(ControlLoop::kStep));
    first = false;
    loop.step(sk.command());
    if (loop.t_s() > 300.0) {  // after the 50 m transit and the first cycles
      max_d = std::max(max_d, (loop.sim.truth().pos_ned_m - math::Vec2(50.0, 0.0)).norm());
      off += sk.command().mode == GuidanceCommand::Mode::Stop ? 1 : 0;
      ++total;
    }
  }
  // Drift reaches 10 m, then the return overshoots by the glide: 1.3 R is the honest bound.
  EXPECT_LT(max_d, 13.0);
  // Minimal thrust: the thrusters are off most of the time (a continuous hold would be 0 %).
  EXPECT_GT(static_cast<double>(off) / static_cast<double>(total), 0.5);
}

TEST(Guidance, EveryLawAndTheAvoidanceUpdateWithoutAllocating) {
  const Path survey = make_survey_path({});
  SearchBallGuidance sb;
  SerretFrenetGuidance sf;
  LosGuidance ilos;
  for (PathFollower* f : std::initializer_list<PathFollower*>{&sb, &sf, &ilos}) {
    ASSERT_TRUE(f->configure({}).empty());
    ASSERT_TRUE(f->set_path(survey));
    f->start(math::Time{});
  }
  ObstacleAvoidance avoid;
  ASSERT_TRUE(avoid.configure({}).empty());
  avoid.start(math::Time{});
  StationKeeping sk;
  ASSERT_TRUE(sk.configure({}).empty());
  sk.start(math::Time{});
  const Obstacle obs[2] = {{1, {5.0, 30.0}, 20.0, {0.0, 0.0}}, {2, {40.0, 40.0}, 4.0, {-1.0, 0.0}}};
  test::AllocationCounter counter;
  for (int i = 0; i < 500; ++i) {
    const math::NavState n = moving_nav(0.5 * std::sin(0.01 * i), 0.02 * i, math::kPi / 2, 1.0);
    const math::Time t = math::time_at(0.02 * i);
    for (PathFollower* f : std::initializer_list<PathFollower*>{&sb, &sf, &ilos}) {
      f->set_nav(n);
      f->update(t, std::chrono::milliseconds(20));
      avoid.set_nav(n);
      avoid.set_obstacles(obs, 2);
      avoid.set_command(f->command());
      avoid.update(t, std::chrono::milliseconds(20));
    }
    sk.set_nav(n);
    sk.update(t, std::chrono::milliseconds(20));
  }
  EXPECT_EQ(counter.count(), 0u);
}

TEST(Guidance, EverySchemaIsCompleteAndItsDefaultsConfigure) {
  const auto def = testing::morvarid();
  HeadingController heading(def.hull, def.thrusters);
  SpeedController speed(def.hull, def.thrusters);
  ThrustAllocation allocation(def.hull, def.thrusters);
  LosGuidance ilos;
  SearchBallGuidance sb;
  SerretFrenetGuidance sf;
  ObstacleAvoidance avoid;
  StationKeeping sk;
  TargetTracker tracker;
  InterceptGuidance intercept;
  DockingGuidance dock;
  for (SystemTask* t : std::initializer_list<SystemTask*>{&heading, &speed, &allocation, &ilos, &sb, &sf, &avoid, &sk,
                                                          &tracker, &intercept, &dock}) {
    EXPECT_TRUE(t->configure({}).empty()) << t->name();
    for (const ParamSpec& p : t->schema().specs()) {
      EXPECT_FALSE(p.description.empty()) << t->name() << "/" << p.name;
      if (p.type == ParamType::Real || p.type == ParamType::Integer) {
        EXPECT_FALSE(p.unit.empty()) << t->name() << "/" << p.name;
        ASSERT_TRUE(p.min && p.max) << t->name() << "/" << p.name;
      }
    }
    // Out-of-range values are refused with the schema's code.
    const ParamSpec& first = t->schema().specs().front();
    if (first.type == ParamType::Real && first.max) {
      const auto d = t->configure({{first.name, *first.max * 2.0 + 1.0}});
      ASSERT_FALSE(d.empty()) << t->name();
      EXPECT_EQ(d[0].code, "param.range");
    }
  }
}

}  // namespace
}  // namespace gannet::tasks

namespace gannet::tasks {
namespace {

// Checkpoint and restore (a run with drivers resumed after a crash): a task restored from its
// snapshot continues exactly as the uninterrupted one; a fresh one (what a restart without the
// task's state gives) does not.

TEST(ObstacleAvoidance, ARestoredTaskKeepsItsPassSide) {
  ObstacleAvoidance a, b, fresh;
  for (ObstacleAvoidance* t : {&a, &b, &fresh}) {
    ASSERT_TRUE(t->configure({}).empty());
    t->start(math::Time{});
  }
  const GuidanceCommand c = testing::setpoint(math::kPi / 2, 1.0);
  // Centre 5 m to starboard of the course: a passes to port, and keeps that side.
  const Obstacle o{1, {-5.0, 60.0}, 70.0, {0.0, 0.0}};
  a.set_nav(moving_nav(0.0, 0.0, math::kPi / 2, 1.0));
  a.set_command(c);
  a.set_obstacles(&o, 1);
  a.update(math::Time{}, std::chrono::milliseconds(100));
  ASSERT_TRUE(a.active());
  const TaskSnapshot s = a.snapshot();
  EXPECT_EQ(s.version, 1u);
  ASSERT_EQ(b.restore(s), RestoreResult::Ok);
  EXPECT_EQ(b.snapshot(), s);
  // Noise now puts the centre 1 m to port: the side must stick.
  const Obstacle o2{1, {1.0, 60.0}, 70.0, {0.0, 0.0}};
  for (int k = 1; k <= 20; ++k) {
    const math::Time now = math::Time{} + k * std::chrono::milliseconds(100);
    for (ObstacleAvoidance* t : {&a, &b, &fresh}) {
      t->set_nav(moving_nav(0.0, 0.1 * k, math::kPi / 2, 1.0));
      t->set_command(c);
      t->set_obstacles(&o2, 1);
      t->update(now, std::chrono::milliseconds(100));
    }
    EXPECT_EQ(b.command().heading_rad, a.command().heading_rad) << k;
    EXPECT_EQ(b.command().speed_mps, a.command().speed_mps) << k;
    EXPECT_LT(b.command().heading_rad, math::kPi / 2);
    EXPECT_GT(fresh.command().heading_rad, math::kPi / 2);  // decided afresh: to starboard
  }
  EXPECT_EQ(b.snapshot(), a.snapshot());
  EXPECT_EQ(b.restore(TaskSnapshot{.version = 1, .values = {1.0}}), RestoreResult::WrongSize);
}

TEST(StationKeeping, ARestoredTaskKeepsItsPointAndItsReturnLatch) {
  StationKeeping a, b, fresh;
  for (StationKeeping* t : {&a, &b, &fresh}) {
    ASSERT_TRUE(t->configure({{"radius_m", 10.0}}).empty());
    t->start(math::Time{});
  }
  a.set_point({100.0, 50.0});
  fresh.set_point({100.0, 50.0});  // the point alone (the runtime knows where it holds)
  // Back within 3 m of the point: a stops returning and lets the boat drift inside the circle.
  a.set_nav(moving_nav(101.0, 50.0, 0.0, 0.0));
  a.update(math::Time{}, std::chrono::milliseconds(20));
  ASSERT_FALSE(a.returning());
  const TaskSnapshot s = a.snapshot();
  EXPECT_EQ(s.version, 1u);
  ASSERT_EQ(b.restore(s), RestoreResult::Ok);
  EXPECT_EQ(b.point_ned_m(), a.point_ned_m());
  for (int k = 1; k <= 80; ++k) {  // drifted 5 m to 9 m out: still inside the 10 m circle
    const math::Time now = math::Time{} + k * std::chrono::milliseconds(20);
    for (StationKeeping* t : {&a, &b, &fresh}) {
      t->set_nav(moving_nav(105.0 + 0.05 * k, 50.0, 0.0, 0.2));
      t->update(now, std::chrono::milliseconds(20));
    }
    EXPECT_EQ(b.returning(), a.returning()) << k;
    EXPECT_EQ(b.command().mode, a.command().mode) << k;
    EXPECT_EQ(b.command().heading_rad, a.command().heading_rad) << k;
    EXPECT_EQ(b.command().speed_mps, a.command().speed_mps) << k;
  }
  EXPECT_FALSE(a.returning());
  EXPECT_TRUE(fresh.returning());  // a task started afresh returns first: it steers back in
  EXPECT_EQ(fresh.command().mode, GuidanceCommand::Mode::Setpoint);
  EXPECT_EQ(a.command().mode, GuidanceCommand::Mode::Stop);
}

}  // namespace
}  // namespace gannet::tasks
