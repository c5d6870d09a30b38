#include "gannet/tasks/colregs_avoidance.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::tasks {
namespace {

using math::deg_to_rad;
using math::Vec2;

math::Time at(double s) { return math::Time{} + std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

Vec2 course(double deg, double speed) { return speed * Vec2(std::cos(deg_to_rad(deg)), std::sin(deg_to_rad(deg))); }

// Own ship heading east (90°) at 1.2 m/s throughout.
Encounter classify(Vec2 d, Vec2 v) { return classify_encounter(d, v, deg_to_rad(90), 1.2, deg_to_rad(20)); }

TEST(ClassifyEncounter, TheFiveSituationsOfRules13To17) {
  EXPECT_EQ(classify({5, 800}, course(270, 2)), Encounter::HeadOn);              // ahead, reciprocal
  EXPECT_EQ(classify({-400, 300}, course(0, 2)), Encounter::CrossingGiveWay);    // on our starboard side, crossing
  EXPECT_EQ(classify({400, 300}, course(180, 2)), Encounter::CrossingStandOn);   // on our port side, crossing
  EXPECT_EQ(classify({0, 150}, course(90, 0.5)), Encounter::Overtaking);          // ahead, same course, slower
  EXPECT_EQ(classify({0, -150}, course(90, 2.5)), Encounter::Overtaken);          // astern, same course, faster
  EXPECT_EQ(classify({30, 300}, course(0, 0.1)), Encounter::Overtaking);          // all but stopped: keep clear
}

TEST(ClassifyEncounter, ACourseNotReciprocalWithinTheSectorIsACrossing) {
  EXPECT_EQ(classify({-20, 800}, course(300, 2)), Encounter::CrossingGiveWay);  // 30° off reciprocal, to starboard
  EXPECT_EQ(encounter_name(Encounter::CrossingStandOn), "crossing_stand_on");
}

struct Rig {
  ContactTracker tracker;
  ColregsAvoidance colregs;
  math::NavState nav;
  GuidanceCommand law;
  Rig() {
    EXPECT_TRUE(tracker.configure({}).empty());
    tracker.start(at(0));
    EXPECT_TRUE(colregs.configure({{"clearance_m", 10.0}, {"hull_radius_m", 2.0}}).empty());
    colregs.start(at(0));
    nav.valid = true;
    nav.heading_rad = deg_to_rad(90);
    nav.vel_ned_mps = course(90, 1.2);
    law.mode = GuidanceCommand::Mode::Setpoint;
    law.heading_rad = deg_to_rad(90);
    law.speed_mps = 1.2;
  }
  void report(double t, Vec2 pos, Vec2 vel, double length = 20) {
    ContactReport r;
    r.id = 7;
    r.stamp = at(t);
    r.has_position = true;
    r.pos_ned_m = pos;
    r.cog_rad = std::atan2(vel.y(), vel.x());
    r.sog_mps = vel.norm();
    r.length_m = length;
    tracker.push(r);
  }
  const GuidanceCommand& step(double t) {
    tracker.set_own(nav);
    tracker.update(at(t), std::chrono::milliseconds(100));
    colregs.set_nav(nav);
    colregs.set_contacts(&tracker);
    colregs.set_command(law);
    colregs.update(at(t), std::chrono::milliseconds(100));
    return colregs.command();
  }
};

TEST(ColregsAvoidance, HeadOnAltersToStarboardAtOnceByAtLeastTheMinimum) {
  Rig r;
  r.report(0, {0, 800}, course(270, 2));
  const GuidanceCommand& c = r.step(0);
  ASSERT_TRUE(r.colregs.active());
  const double delta = math::rad_to_deg(math::angle_difference(c.heading_rad, r.law.heading_rad));
  EXPECT_GE(delta, 20.0 - 1e-9);
  EXPECT_LE(delta, 90.0);
  EXPECT_EQ(c.speed_mps, r.law.speed_mps);
  const EncounterRecord& e = r.colregs.encounters()[0];
  EXPECT_EQ(e.situation, Encounter::HeadOn);
  EXPECT_TRUE(e.acted);
  EXPECT_NEAR(math::rad_to_deg(e.first_action_rad), delta, 1e-9);
}

TEST(ColregsAvoidance, StandOnKeepsTheLawsCommandUntilTheTcpaThreshold) {
  Rig r;
  // From port, crossing: CPA 0 at t = 250 s (we reach e = 300 then, it reaches n = 0).
  r.report(0, {500, 300}, course(180, 2));
  EXPECT_EQ(r.step(0).heading_rad, r.law.heading_rad);
  EXPECT_FALSE(r.colregs.active());
  EXPECT_EQ(r.colregs.encounters()[0].situation, Encounter::CrossingStandOn);
  // Still 61 s before the CPA: it keeps on.
  r.nav.pos_ned_m = {0, 1.2 * 189};
  r.report(189, Vec2(500, 300) + 189 * course(180, 2), course(180, 2));
  EXPECT_EQ(r.step(189).heading_rad, r.law.heading_rad);
  EXPECT_FALSE(r.colregs.active());
  // 58 s before it, the give-way vessel has not acted: the stand-on vessel acts, to starboard.
  r.nav.pos_ned_m = {0, 1.2 * 192};
  r.report(192, Vec2(500, 300) + 192 * course(180, 2), course(180, 2));
  const GuidanceCommand& c = r.step(192);
  ASSERT_TRUE(r.colregs.active());
  EXPECT_GT(math::angle_difference(c.heading_rad, r.law.heading_rad), 0.0);
}

TEST(ColregsAvoidance, APassingContactIsNotAnEncounter) {
  Rig r;
  r.report(0, {-200, 800}, course(270, 2));  // reciprocal, 200 m to starboard: CPA 200 m
  EXPECT_EQ(r.step(0).heading_rad, r.law.heading_rad);
  EXPECT_FALSE(r.colregs.active());
  EXPECT_EQ(r.colregs.encounters()[0].id, 0u);
}

TEST(ColregsAvoidance, UpdateDoesNotAllocate) {
  Rig r;
  test::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    r.report(k, Vec2(0, 800) + k * course(270, 2), course(270, 2));
    r.step(k);
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::tasks

namespace gannet::tasks {
namespace {

/// Snapshots equal value for value, NaN (an unknown length, an empty slot's CPA) equal to NaN.
::testing::AssertionResult same(const TaskSnapshot& x, const TaskSnapshot& y) {
  if (x.version != y.version || x.values.size() != y.values.size()) return ::testing::AssertionFailure() << "version or size";
  for (std::size_t i = 0; i < x.values.size(); ++i)
    if (!(x.values[i] == y.values[i] || (std::isnan(x.values[i]) && std::isnan(y.values[i]))))
      return ::testing::AssertionFailure() << "value " << i << ": " << x.values[i] << " vs " << y.values[i];
  return ::testing::AssertionSuccess();
}

// Checkpoint and restore of the tracker and the COLREGs filter together (a run with drivers
// resumed mid-encounter): restored at 60 s of a head-on encounter, the own ship steers exactly
// as the uninterrupted one to the end, and the encounter keeps its entry and first action; a
// fresh pair starts the encounter again at the restore.
TEST(ColregsAvoidance, ARestoredEncounterContinuesExactlyAsTheUninterruptedOne) {
  Rig a, b, fresh;
  const Vec2 c0{0, 800};
  const Vec2 cv = course(270, 2);
  auto fly = [&](Rig& r, int t) {
    r.report(t, c0 + t * cv, cv);
    const GuidanceCommand& c = r.step(t);
    r.nav.heading_rad = c.heading_rad;  // a kinematic own ship: turns at once, 1.2 m/s
    r.nav.vel_ned_mps = 1.2 * Vec2(std::cos(c.heading_rad), std::sin(c.heading_rad));
    r.nav.pos_ned_m += r.nav.vel_ned_mps;
  };
  int t = 0;
  for (; t < 60; ++t) fly(a, t);
  ASSERT_TRUE(a.colregs.active());
  const TaskSnapshot tracker = a.tracker.snapshot(), colregs = a.colregs.snapshot();
  EXPECT_EQ(tracker.version, 1u);
  EXPECT_EQ(colregs.version, 1u);
  for (Rig* r : {&b, &fresh}) {
    r->tracker.start(at(t)), r->colregs.start(at(t));
    r->nav = a.nav;
  }
  ASSERT_EQ(b.tracker.restore(tracker), RestoreResult::Ok);
  ASSERT_EQ(b.colregs.restore(colregs), RestoreResult::Ok);
  EXPECT_TRUE(same(b.tracker.snapshot(), tracker));
  EXPECT_TRUE(same(b.colregs.snapshot(), colregs));
  for (; t < 400; ++t) {
    fly(a, t), fly(b, t), fly(fresh, t);
    ASSERT_EQ(b.colregs.command().heading_rad, a.colregs.command().heading_rad) << t;
    ASSERT_EQ(b.nav.pos_ned_m, a.nav.pos_ned_m) << t;
  }
  EXPECT_TRUE(same(b.tracker.snapshot(), a.tracker.snapshot()));
  EXPECT_TRUE(same(b.colregs.snapshot(), a.colregs.snapshot()));
  EXPECT_FALSE(same(fresh.tracker.snapshot(), a.tracker.snapshot()));
  const EncounterRecord& ea = a.colregs.encounters()[0];
  const EncounterRecord& eb = b.colregs.encounters()[0];
  EXPECT_EQ(eb.entry_time, ea.entry_time);
  EXPECT_EQ(eb.action_time, ea.action_time);
  EXPECT_EQ(eb.first_action_rad, ea.first_action_rad);
  EXPECT_EQ(ea.entry_time, at(0));
  EXPECT_EQ(fresh.colregs.encounters()[0].entry_time, at(60));  // what a restart would report
  EXPECT_EQ(b.colregs.restore(TaskSnapshot{.version = 1, .values = {1.0}}), RestoreResult::WrongSize);
}

}  // namespace
}  // namespace gannet::tasks
