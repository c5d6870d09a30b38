#include "gannet/drivers/nav_health.hpp"

#include <gtest/gtest.h>

#include <string>

#include "alloc_counter.hpp"

// NavHealthMonitor on counters written by hand, on a simulated clock: the staleness timeout
// follows the driver's own rhythm, the rates are judged over the sliding window with
// hysteresis, and the verdict names the figure.

namespace gannet::drivers {
namespace {

/// A 1 Hz GNSS: three sentences (GGA, RMC, HDT) and 240 bytes a second, `bad` of the three
/// failing their checksum, `garbage` bytes of noise between them.
struct Receiver {
  NavSensorCounters c;
  void second(double t_s, int bad = 0, std::uint64_t garbage = 0) {
    c.state = LinkState::Connected;
    c.sentences += 3;
    c.checksum_failures += static_cast<std::uint64_t>(bad);
    c.bytes += 240 + garbage;
    c.garbage_bytes += garbage;
    if (bad < 3) {
      c.fixes += 1, c.samples += 2;
      c.last_fix = c.last_sample = math::time_at(t_s);
    }
  }
};

std::string text(const NavHealth& h) { return h.message.data(); }

TEST(NavHealthMonitor, StaleAfterFiveOfItsOwnIntervals) {
  NavHealthMonitor m;
  Receiver r;
  for (int t = 0; t <= 20; ++t) r.second(t), m.update(math::time_at(t), r.c);
  EXPECT_NEAR(m.interval_s(), 1.0, 1e-9);
  EXPECT_EQ(m.health().level, tasks::HealthLevel::Ok);
  EXPECT_TRUE(m.health().position && m.health().position_ok);
  // Silent from 20 s: fine at 25 s (5 intervals), stale just after.
  m.update(math::time_at(25.0), r.c);
  EXPECT_EQ(m.health().reason, NavHealthReason::None);
  m.update(math::time_at(25.1), r.c);
  EXPECT_EQ(m.health().reason, NavHealthReason::Stale);
  EXPECT_FALSE(m.health().position_ok);
  EXPECT_EQ(text(m.health()), "no position fix for 5.1 s (stale after 5.0 s)");
  r.second(26.0);
  m.update(math::time_at(26.0), r.c);
  EXPECT_EQ(m.health().reason, NavHealthReason::None);
}

TEST(NavHealthMonitor, AFastSensorIsStaleAfterOneSecondAndAConfiguredTimeoutWins) {
  NavHealthMonitor m;
  NavSensorCounters c;
  c.state = LinkState::Connected;
  for (int k = 0; k <= 100; ++k) {  // a 10 Hz heading sensor, no fixes
    c.samples += 1, c.sentences += 1, c.bytes += 20;
    c.last_sample = math::time_at(0.1 * k);
    m.update(c.last_sample, c);
  }
  EXPECT_NEAR(m.interval_s(), 0.1, 1e-3);
  EXPECT_FALSE(m.health().position);
  m.update(math::time_at(11.05), c);
  EXPECT_EQ(m.health().reason, NavHealthReason::Stale);  // 1 s floor, not 0.5 s
  EXPECT_NEAR(m.health().stale_after_s, 1.0, 1e-9);
  EXPECT_TRUE(m.health().position_ok);  // not a position source
  m.set_params({.stale_s = 3.0});
  m.update(math::time_at(11.05), c);
  EXPECT_EQ(m.health().reason, NavHealthReason::None);
  m.update(math::time_at(13.1), c);
  EXPECT_EQ(m.health().reason, NavHealthReason::Stale);
}

TEST(NavHealthMonitor, ChecksumRateOverTheWindowWithHysteresis) {
  NavHealthMonitor m;  // 20 % over 10 s, clear under 10 %
  Receiver r;
  for (int t = 0; t <= 20; ++t) r.second(t), m.update(math::time_at(t), r.c);
  // One of three failing from 21 s: the window's fraction climbs towards 33 %.
  int t = 21;
  for (; m.health().reason == NavHealthReason::None && t < 40; ++t) r.second(t, 1), m.update(math::time_at(t), r.c);
  EXPECT_EQ(m.health().reason, NavHealthReason::ChecksumRate);
  EXPECT_LE(t, 29);
  EXPECT_GT(m.health().checksum_fraction, 0.2);
  EXPECT_FALSE(m.health().position_ok);
  EXPECT_NE(text(m.health()).find("% checksum failures over the last 10 s"), std::string::npos) << text(m.health());
  for (int k = 0; k < 12; ++k, ++t) r.second(t, 1), m.update(math::time_at(t), r.c);
  EXPECT_EQ(text(m.health()), "33 % checksum failures over the last 10 s");
  // Clean again: still degraded at 15 % (above half the limit), clear under 10 %.
  int cleared = -1;
  for (int k = 0; k < 15; ++k, ++t) {
    r.second(t), m.update(math::time_at(t), r.c);
    if (m.health().reason == NavHealthReason::None && cleared < 0) cleared = k;
    if (m.health().checksum_fraction > 0.1) {
      EXPECT_EQ(m.health().reason, NavHealthReason::ChecksumRate);
    }
  }
  EXPECT_GE(cleared, 6);
  EXPECT_LE(cleared, 10);
}

TEST(NavHealthMonitor, GarbageIsBytesThatFormNoSentence) {
  NavHealthMonitor m;
  Receiver r;
  for (int t = 0; t <= 10; ++t) r.second(t), m.update(math::time_at(t), r.c);
  for (int t = 11; t <= 30; ++t) r.second(t, 0, 600), m.update(math::time_at(t), r.c);  // 71 % noise
  EXPECT_EQ(m.health().reason, NavHealthReason::Garbage);
  EXPECT_EQ(text(m.health()), "71 % of the bytes form no sentence over the last 10 s");
  EXPECT_FALSE(m.health().position_ok);
}

TEST(NavHealthMonitor, ADriverThatNeverSpeaksHasNoData) {
  NavHealthMonitor m;
  NavSensorCounters c;
  c.state = LinkState::Connected;
  m.update(math::time_at(0.0), c);
  m.update(math::time_at(5.5), c);
  EXPECT_EQ(m.health().reason, NavHealthReason::NoData);
  EXPECT_TRUE(m.health().position_ok);  // it never gave a position: not a position source
}

TEST(NavHealthMonitor, UpdateDoesNotAllocate) {
  NavHealthMonitor m;
  Receiver r;
  r.second(0.0);
  m.update(math::time_at(0.0), r.c);
  test::AllocationCounter counter;
  for (int t = 1; t < 100; ++t) r.second(t, t % 2, 50), m.update(math::time_at(t), r.c);
  m.update(math::time_at(200.0), r.c);  // stale: the message is formatted
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace gannet::drivers
