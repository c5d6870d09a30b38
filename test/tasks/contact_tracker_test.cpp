#include "gannet/tasks/contact_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/random.hpp"

namespace gannet::tasks {
namespace {

math::Time at(double s) { return math::Time{} + std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

ContactReport dynamic(std::uint32_t id, double t, math::Vec2 pos, double cog_deg, double sog) {
  ContactReport r;
  r.id = id;
  r.stamp = at(t);
  r.has_position = true;
  r.pos_ned_m = pos;
  r.cog_rad = math::deg_to_rad(cog_deg);
  r.sog_mps = sog;
  return r;
}

void started(ContactTracker& c, const ParamSet& p = {}) {
  EXPECT_TRUE(c.configure(p).empty());
  c.start(at(0));
}

math::NavState own_at(math::Vec2 pos, math::Vec2 vel) {
  math::NavState n;
  n.valid = true;
  n.pos_ned_m = pos;
  n.vel_ned_mps = vel;
  return n;
}

TEST(ContactTracker, ConvergesOnAVesselReportingNoisyPositionsEveryTenSeconds) {
  ContactTracker c;
  started(c);
  math::Rng rng(7);
  const math::Vec2 p0(500, -200), v(2.0, 1.0);  // 2.24 m/s towards 26.6°
  const double cog = math::rad_to_deg(std::atan2(v.y(), v.x()));
  for (double t = 0; t <= 600; t += 10) {
    const math::Vec2 truth = p0 + t * v;
    c.push(dynamic(42, t, truth + 10.0 * math::Vec2(rng.normal(), rng.normal()), cog + 2.8 * rng.normal(),
                   v.norm() + 0.2 * rng.normal()));
    c.update(at(t), std::chrono::seconds(10));
  }
  c.update(at(605), std::chrono::seconds(5));
  const ContactTrack* t = c.find(42);
  ASSERT_NE(t, nullptr);
  const math::Vec2 truth = p0 + 605.0 * v;
  // 10 m σ fixes every 10 s with a good velocity: a few metres after a minute of reports.
  EXPECT_LT((t->pos_ned_m - truth).norm(), 8.0);
  EXPECT_LT((t->vel_ned_mps - v).norm(), 0.1);
  EXPECT_EQ(t->reports, 61u);
}

TEST(ContactTracker, PositionOnlyReportsStillGiveTheVelocity) {
  ContactTracker c;
  started(c);
  for (double t = 0; t <= 300; t += 10) {
    ContactReport r = dynamic(5, t, {t * 1.5, 100}, 0, 0);
    r.cog_rad = r.sog_mps = std::nan("");
    c.push(r);
    c.update(at(t), std::chrono::seconds(10));
  }
  const ContactTrack* t = c.find(5);
  ASSERT_NE(t, nullptr);
  EXPECT_NEAR(t->vel_ned_mps.x(), 1.5, 0.05);
  EXPECT_NEAR(t->vel_ned_mps.y(), 0.0, 0.05);
}

TEST(ContactTracker, ComputesCpaAndTcpaOfAHeadOnContact) {
  ContactTracker c;
  started(c);
  c.set_own(own_at({0, 0}, {2, 0}));
  // 1000 m ahead, 50 m to starboard, coming south at 3 m/s: closing at 5 m/s.
  c.push(dynamic(9, 0, {1000, 50}, 180, 3));
  c.update(at(0), std::chrono::milliseconds(100));
  const ContactTrack* t = c.find(9);
  ASSERT_NE(t, nullptr);
  EXPECT_NEAR(t->tcpa_s, 200.0, 1e-6);
  EXPECT_NEAR(t->cpa_m, 50.0, 1e-6);
  EXPECT_NEAR(t->range_m, std::hypot(1000.0, 50.0), 1e-6);
}

TEST(ContactTracker, AContactPastItsClosestPointHasNegativeTcpaAndItsRangeAsCpa) {
  double cpa = 0, tcpa = 0;
  closest_point_of_approach({-100, 30}, {-2, 0}, cpa, tcpa);
  EXPECT_LT(tcpa, 0.0);
  EXPECT_NEAR(cpa, std::hypot(100.0, 30.0), 1e-9);
  closest_point_of_approach({100, 0}, {0, 0}, cpa, tcpa);  // no relative motion
  EXPECT_EQ(tcpa, 0.0);
  EXPECT_EQ(cpa, 100.0);
}

TEST(ContactTracker, DropsATrackWithoutReportsForTheStaleTimeout) {
  ContactTracker c;
  started(c, {{"stale_timeout_s", 30.0}});
  c.push(dynamic(1, 0, {0, 0}, 90, 1));
  c.update(at(0), std::chrono::seconds(1));
  c.update(at(29), std::chrono::seconds(1));
  ASSERT_NE(c.find(1), nullptr);
  EXPECT_NEAR(c.find(1)->pos_ned_m.y(), 29.0, 1e-9);  // predicted on
  c.update(at(31), std::chrono::seconds(1));
  EXPECT_EQ(c.find(1), nullptr);
  EXPECT_EQ(c.count(), 0u);
}

TEST(ContactTracker, StaticReportsNameTheTrackWithoutGivingItAState) {
  ContactTracker c;
  started(c);
  ContactReport s;
  s.id = 235000001;
  s.stamp = at(0);
  s.name = contact_name("FERRY ONE@@@@  ");
  s.length_m = 80;
  c.push(s);
  c.update(at(0), std::chrono::seconds(1));
  ASSERT_NE(c.find(235000001), nullptr);
  EXPECT_FALSE(c.find(235000001)->has_state);
  EXPECT_EQ(c.count(), 0u);
  c.push(dynamic(235000001, 1, {10, 10}, 0, 5));
  c.update(at(1), std::chrono::seconds(1));
  const ContactTrack* t = c.find(235000001);
  ASSERT_TRUE(t->has_state);
  EXPECT_EQ(std::string(t->name.data()), "FERRY ONE");
  EXPECT_EQ(t->length_m, 80.0);
  EXPECT_EQ(c.count(), 1u);
}

TEST(ContactTracker, IgnoresAReportOlderThanTheTracksLast) {
  ContactTracker c;
  started(c);
  c.push(dynamic(3, 10, {0, 0}, 0, 1));
  c.update(at(10), std::chrono::seconds(1));
  c.push(dynamic(3, 5, {500, 500}, 0, 1));
  c.update(at(11), std::chrono::seconds(1));
  EXPECT_EQ(c.rejected(), 1u);
  EXPECT_NEAR(c.find(3)->pos_ned_m.x(), 1.0, 1e-6);
}

TEST(ContactTracker, KeepsAtMostItsBoundReplacingTheLongestSilentTrack) {
  ContactTracker c;
  started(c, {{"stale_timeout_s", 1000.0}});
  for (std::uint32_t id = 1; id <= ContactTracker::kMaxContacts + 1; ++id) {
    c.push(dynamic(id, id, {double(id), 0}, 0, 1));
    c.update(at(id), std::chrono::seconds(1));
  }
  EXPECT_EQ(c.count(), ContactTracker::kMaxContacts);
  EXPECT_EQ(c.find(1), nullptr);  // the first, reported longest ago, made room
  EXPECT_NE(c.find(ContactTracker::kMaxContacts + 1), nullptr);
  EXPECT_EQ(c.dropped(), 1u);
}

TEST(ContactTracker, RejectsIdZero) {
  ContactTracker c;
  started(c);
  EXPECT_FALSE(c.push(dynamic(0, 0, {0, 0}, 0, 1)));
}

TEST(ContactTracker, PushAndUpdateDoNotAllocate) {
  ContactTracker c;
  started(c);
  c.set_own(own_at({0, 0}, {1, 0}));
  test::AllocationCounter counter;
  for (int k = 0; k < 200; ++k) {
    c.push(dynamic(static_cast<std::uint32_t>(1 + k % 40), k, {double(k), 0}, 10, 2));
    c.update(at(k), std::chrono::seconds(1));
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::tasks
