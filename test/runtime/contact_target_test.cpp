// Dock and intercept targets bound to contacts (issue 13), in the closed loop (seeded,
// simulated clock): the step follows the vessel as the contact picture reports it (AIS rates
// and noise), not as the plan predicts; it is not avoided while the step closes on it; a
// target that stops reporting fails the step with target.lost.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "../support/mission_fixture.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;
using test::load;
using test::Loaded;
using test::options_for;

/// DELFIM intercepts a slow vessel that turns: from 450 m north-east, on 45° at 0.5 m/s, turning
/// 1°/s to port (a 29 m circle: what a prediction from the plan's start, heading and speed
/// would miss). `target` binds the intercept's target; the vessel is in `contacts`.
json turning_vessel_plan(const json& target, const json& vessel_extra = json::object()) {
  json vessel = {{"name", "Drifter"},
                 {"start", {{"n", 320}, {"e", 320}}},
                 {"heading_deg", 45},
                 {"speed_mps", 0.5},
                 {"turn_rate_dps", -1.0},
                 {"length_m", 6}};
  vessel.update(vessel_extra);
  return {{"gannet_plan", 1},
          {"name", "intercept-contact"},
          {"vehicle", "delfim"},
          {"contacts", json::array({vessel})},
          {"targets", {{"drifter", target}}},
          {"steps", {{{"id", "catch"}, {"do", "intercept"}, {"target", "drifter"}, {"capture_radius_m", 8}, {"timeout_s", 900}}}},
          {"on_abort", {{{"id", "standoff"}, {"do", "station_keep"}, {"at", {{"n", 0}, {"e", 0}}}, {"duration_s", 30}}}}};
}

const LogEntry* find(const std::vector<LogEntry>& log, const std::string& kind, const std::string& name) {
  for (const auto& e : log)
    if (e.kind == kind && e.name == name) return &e;
  return nullptr;
}

RunReport fly(const json& plan, std::uint64_t seed, std::vector<LogEntry>* log = nullptr) {
  const Loaded l = load(plan.dump());
  EXPECT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  if (!l.check.verified()) return {};
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, seed));
  while (runner.cycle()) {
  }
  if (log != nullptr) *log = runner.log();
  return runner.report();
}

// Bound by name (as AIS carries it: "DRIFTER" matches "Drifter"), the intercept follows the
// turning vessel from its AIS reports (class A: every 3⅓ s while turning, 3 m of GNSS noise)
// and catches it; the miss distance is measured on the truth, against the vessel's centre.
// The intercepted vessel is not avoided: no COLREGs encounter with it.
TEST(ContactTarget, InterceptCatchesAVesselThatTurnsAsItIsReported) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    std::vector<LogEntry> log;
    const RunReport r = fly(turning_vessel_plan({{"contact", "DRIFTER"}}), seed, &log);
    EXPECT_EQ(r.outcome, "completed") << "seed " << seed;
    ASSERT_TRUE(r.miss_distance_m) << "seed " << seed;
    // Captured inside 8 m of the tracked position; the track is a few metres off the truth.
    EXPECT_LT(*r.miss_distance_m, 8.0 + 6.0) << "seed " << seed;
    EXPECT_TRUE(r.encounters.empty()) << "seed " << seed << ": " << r.encounters[0].situation;
    EXPECT_EQ(find(log, "note", "colregs.action"), nullptr) << "seed " << seed;
  }
}

// Bound by MMSI, the same; while the step runs, the status marks the vessel as the target
// (not a warning: it is not avoided).
TEST(ContactTarget, AnMmsiBindsTheTargetToTheVesselThatTransmitsIt) {
  const Loaded l = load(turning_vessel_plan({{"mmsi", 244123456}}, {{"mmsi", 244123456}}).dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, 2));
  int seen_as_target = 0, seen_as_warning = 0;
  while (runner.cycle()) {
    const LoopSnapshot& s = runner.snapshot();
    for (std::size_t i = 0; i < s.contact_count; ++i) {
      EXPECT_EQ(s.contacts[i].id, 244123456u);
      seen_as_target += s.contacts[i].target ? 1 : 0;
      seen_as_warning += s.contacts[i].warning ? 1 : 0;
    }
  }
  EXPECT_GT(seen_as_target, 100);
  EXPECT_EQ(seen_as_warning, 0);
  const RunReport r = runner.report();
  EXPECT_EQ(r.outcome, "completed");
  ASSERT_TRUE(r.miss_distance_m);
  EXPECT_LT(*r.miss_distance_m, 14.0);
}

// A vessel nobody reports: the step fails with the alarm target.lost once target_timeout_s
// has passed since it started, and the mission goes to on_abort.
TEST(ContactTarget, AVesselNeverReportedFailsTheStepWithTargetLost) {
  json plan = turning_vessel_plan({{"contact", "GHOST"}});
  plan["steps"][0]["target_timeout_s"] = 20;
  std::vector<LogEntry> log;
  const RunReport r = fly(plan, 1, &log);
  EXPECT_EQ(r.outcome, "aborted");
  const LogEntry* lost = find(log, "alarm", "target.lost");
  ASSERT_NE(lost, nullptr);
  EXPECT_EQ(lost->step, "catch");
  EXPECT_NEAR(lost->t_s - r.start_wait_s, 20.0, 0.25);  // the step's clock: from the start (after the gate's wait)
  EXPECT_NE(find(log, "fired", "standoff.start"), nullptr);
}

// A vessel reported over the API (push_contact, what POST /api/contacts feeds) that falls
// silent: target.lost target_timeout_s after its last report, not after the step's start.
TEST(ContactTarget, AVesselThatFallsSilentIsLostTargetTimeoutAfterItsLastReport) {
  json plan = turning_vessel_plan({{"contact", "RADAR 7"}});
  plan["contacts"] = json::array();
  plan["steps"][0]["timeout_s"] = 3600;
  const Loaded l = load(plan.dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, 1));
  constexpr double kSilentFrom_s = 60.0;
  double next_report_s = 0.0;
  while (runner.cycle()) {
    const double t = runner.snapshot().t_s;
    if (t < kSilentFrom_s && t >= next_report_s) {  // a shore radar track at 1 Hz, far out and still
      tasks::ContactReport c;
      c.id = 7;
      c.stamp = math::Time{} + std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(t));
      c.has_position = true;
      c.pos_ned_m = {1500.0, 1500.0};
      c.cog_rad = 0.0;
      c.sog_mps = 0.0;
      c.name = tasks::contact_name("RADAR 7");
      runner.push_contact(c);
      next_report_s = t + 1.0;
    }
  }
  const LogEntry* lost = find(runner.log(), "alarm", "target.lost");
  ASSERT_NE(lost, nullptr);
  EXPECT_NEAR(lost->t_s, kSilentFrom_s + 30.0, 1.5);  // the default target_timeout_s
  EXPECT_EQ(runner.report().outcome, "aborted");
}

}  // namespace
}  // namespace gannet::runtime
