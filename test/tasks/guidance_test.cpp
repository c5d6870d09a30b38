#include "gannet/tasks/path.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/tasks/los_guidance.hpp"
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

}  // namespace
}  // namespace gannet::tasks
