// The start gate (SimOptions::start_now, docs/runtime.md "A start that waits for navigation"):
// the mission's start event waits until the navigation solution's σ is below the thresholds,
// the vehicle keeping station meanwhile; a timeout starts it anyway with an alarm; start_now
// starts at the first cycle. Seeded, simulated clock.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "../support/mission_fixture.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/web/json_views.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;

/// A goto 200 m east of the start (facing north), with a scripted-event-friendly length.
test::Loaded short_goto(const std::string& vehicle = "morvarid") {
  const json plan = {{"gannet_plan", 1},
                     {"name", "east"},
                     {"vehicle", vehicle},
                     {"steps", {{{"id", "east"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 200}}}, {"speed_mps", 1.0}}}}};
  test::Loaded l = test::load(plan.dump());
  EXPECT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  return l;
}

const LogEntry* find(const std::vector<LogEntry>& log, std::string_view kind, std::string_view name) {
  for (const auto& e : log)
    if (e.kind == kind && e.name == name) return &e;
  return nullptr;
}

/// Runs cycles until the start has been posted (or `max_s`); returns the log time of the start.
double run_to_start(MissionRunner& r, double max_s = 300) {
  while (r.time_s() < max_s) {
    r.cycle();
    if (const LogEntry* e = find(r.log(), "event", "start")) return e->t_s;
  }
  return -1;
}

TEST(StartGate, TheStartWaitsUntilNavigationIsReadyAndTheLogSaysSo) {
  const test::Loaded l = short_goto();
  SimOptions o = test::options_for(l, 4);
  o.current_ned_mps = math::current_velocity_ned(0.2, 0.0);
  MissionRunner r(*l.check.mission, l.vehicle, o);
  bool flagged = false;
  double farthest_m = 0;
  const math::Vec2 start = r.snapshot().true_pos;
  while (find(r.log(), "event", "start") == nullptr && r.time_s() < 300) {
    r.cycle();
    if (find(r.log(), "event", "start") != nullptr) break;
    flagged = flagged || r.snapshot().waiting_for_navigation;
    EXPECT_EQ(r.steps()[0].state, StepState::Pending) << r.time_s();
    farthest_m = std::max(farthest_m, (r.snapshot().true_pos - start).norm());
  }
  const LogEntry* waiting = find(r.log(), "note", "nav.waiting");
  const LogEntry* ready = find(r.log(), "note", "nav.ready");
  const LogEntry* started = find(r.log(), "event", "start");
  for (const LogEntry* e : {waiting, ready, started}) ASSERT_NE(e, nullptr);
  EXPECT_TRUE(flagged);
  EXPECT_FALSE(r.snapshot().waiting_for_navigation);
  EXPECT_LT(waiting->seq, ready->seq);
  EXPECT_LT(ready->seq, started->seq);
  EXPECT_EQ(json::parse(waiting->detail.view()),
            (json{{"current_sigma_max_mps", o.start_current_sigma_mps}, {"position_sigma_max_m", o.start_position_sigma_m},
                  {"timeout_s", o.start_timeout_s}}));
  const json d = json::parse(ready->detail.view());
  EXPECT_LE(d.at("position_sigma_m").get<double>(), o.start_position_sigma_m);
  EXPECT_LE(d.at("current_sigma_mps").get<double>(), o.start_current_sigma_mps + 5e-4);  // rounded to 1 mm/s
  // The EKF's current starts at 0 ± 0.5 m/s: it takes more than a few fixes to learn it.
  EXPECT_GT(d.at("waited_s").get<double>(), 5.0);
  EXPECT_LT(d.at("waited_s").get<double>(), o.start_timeout_s);
  EXPECT_NEAR(d.at("waited_s").get<double>(), started->t_s, 1e-9);
  // The σ the loop started on are the logged ones, below the thresholds.
  EXPECT_LE(r.nav().pos_sigma_m.maxCoeff(), o.start_position_sigma_m);
  EXPECT_LE(r.nav().current_sigma_mps.maxCoeff(), o.start_current_sigma_mps);
  // Meanwhile it kept station in the 0.2 m/s current (the hold of a pause: a 5 m watch circle).
  EXPECT_LT(farthest_m, o.hold_radius_m);
  EXPECT_EQ(find(r.log(), "alarm", "nav.not_ready"), nullptr);
  const RunReport rep = r.run();
  EXPECT_EQ(rep.outcome, "completed");
  EXPECT_DOUBLE_EQ(rep.start_wait_s, started->t_s);
  EXPECT_NEAR(rep.steps[0].t_start, started->t_s, 1e-9);
}

TEST(StartGate, TheTimeoutStartsTheMissionWithAnAlarm) {
  const test::Loaded l = short_goto();
  SimOptions o = test::options_for(l, 2);
  o.start_current_sigma_mps = 0.001;  // not reached in 5 s
  o.start_timeout_s = 5.0;
  MissionRunner r(*l.check.mission, l.vehicle, o);
  const double t = run_to_start(r);
  ASSERT_GE(t, 0);
  EXPECT_NEAR(t, 5.0, 0.03);
  EXPECT_EQ(find(r.log(), "note", "nav.ready"), nullptr);
  const LogEntry* alarm = find(r.log(), "alarm", "nav.not_ready");
  ASSERT_NE(alarm, nullptr);
  const json d = json::parse(alarm->detail.view());
  EXPECT_GT(d.at("current_sigma_mps").get<double>(), 0.001);
  EXPECT_TRUE(d.at("position_sigma_m").is_number());
  EXPECT_TRUE(d.at("valid").get<bool>());
  EXPECT_TRUE(d.at("position_source_ok").get<bool>());
  EXPECT_NEAR(d.at("waited_s").get<double>(), 5.0, 0.03);
  EXPECT_FALSE(d.at("reason").get<std::string>().empty());
  const RunReport rep = r.run();
  EXPECT_EQ(rep.outcome, "completed");
  EXPECT_NEAR(rep.start_wait_s, 5.0, 0.03);
}

TEST(StartGate, StartNowStartsAtTheFirstCycle) {
  const test::Loaded l = short_goto();
  SimOptions o = test::options_for(l, 2);
  o.start_now = true;
  MissionRunner r(*l.check.mission, l.vehicle, o);
  r.cycle();
  const LogEntry* started = find(r.log(), "event", "start");
  ASSERT_NE(started, nullptr);
  EXPECT_EQ(started->t_s, 0.0);
  EXPECT_FALSE(r.snapshot().waiting_for_navigation);
  for (const auto& e : r.log()) EXPECT_FALSE(e.name.view().starts_with("nav.")) << e.name;
  const RunReport rep = r.run();
  EXPECT_EQ(rep.outcome, "completed");
  EXPECT_EQ(rep.start_wait_s, 0.0);
  EXPECT_EQ(rep.steps[0].t_start, 0.0);
}

TEST(StartGate, OptionsOutOfRangeAreRefused) {
  const test::Loaded l = short_goto();
  for (auto set : {+[](SimOptions& o) { o.start_position_sigma_m = 0; }, +[](SimOptions& o) { o.start_current_sigma_mps = 2; },
                   +[](SimOptions& o) { o.start_timeout_s = -1; }, +[](SimOptions& o) { o.start_position_sigma_m = NAN; }}) {
    SimOptions o = test::options_for(l, 1);
    set(o);
    EXPECT_THROW(MissionRunner(*l.check.mission, l.vehicle, o), std::invalid_argument);
  }
}

// Scripted events, step timers and the ETA count from the start, not from the first cycle.
TEST(StartGate, ThePlansTimelineCountsFromTheStart) {
  const test::Loaded l = short_goto();
  SimOptions o = test::options_for(l, 3);
  o.scripted_events = {{4.0, "pause"}};
  MissionRunner r(*l.check.mission, l.vehicle, o);
  const double t0 = run_to_start(r);
  ASSERT_GT(t0, 1.0);
  EXPECT_NEAR(r.snapshot().eta_s, l.check.stats.duration_s, 0.05);  // none of the plan's time spent yet
  while (find(r.log(), "event", "pause") == nullptr && r.time_s() < t0 + 10) r.cycle();
  const LogEntry* pause = find(r.log(), "event", "pause");
  ASSERT_NE(pause, nullptr);
  EXPECT_NEAR(pause->t_s - t0, 4.0, 0.03);
}

// A checkpoint taken while the start waits restores to waiting (RunnerState::start_pending),
// with the wait counted on; one taken after it keeps the start's time.
TEST(StartGate, ACheckpointWhileWaitingRestoresToWaiting) {
  const test::Loaded l = short_goto();
  SimOptions o = test::options_for(l, 5);
  MissionRunner a(*l.check.mission, l.vehicle, o);
  for (int i = 0; i < 100; ++i) a.cycle();  // 2 s: a few fixes, the current far from known
  ASSERT_TRUE(a.snapshot().waiting_for_navigation);
  const RunnerState st = a.state(true);
  EXPECT_TRUE(st.start_pending);
  MissionRunner b(*l.check.mission, l.vehicle, o);
  b.restore(st);
  const double t = run_to_start(b);
  ASSERT_GT(t, 2.0);
  const LogEntry* ready = find(b.log(), "note", "nav.ready");
  ASSERT_NE(ready, nullptr);
  EXPECT_NEAR(json::parse(ready->detail.view()).at("waited_s").get<double>(), t, 1e-9);
  const RunnerState after = b.state();
  EXPECT_FALSE(after.start_pending);
  EXPECT_DOUBLE_EQ(after.start_wait_s, t);
  MissionRunner c(*l.check.mission, l.vehicle, o);
  c.restore(after);
  c.cycle();
  EXPECT_EQ(find(c.log(), "event", "start"), nullptr);  // in the restored marking
  EXPECT_FALSE(c.snapshot().waiting_for_navigation);
  EXPECT_DOUBLE_EQ(c.report().start_wait_s, t);
}

// An operator's command (or a supervisor's event) while the start waits starts the mission
// first, so that it applies to it: an abort aborts, a pause holds.
TEST(StartGate, ACommandWhileWaitingStartsTheMissionSoThatItApplies) {
  const test::Loaded l = short_goto();
  for (const char* command : {"abort", "pause"}) {
    MissionRunner r(*l.check.mission, l.vehicle, test::options_for(l, 6));
    for (int i = 0; i < 100; ++i) r.cycle();  // 2 s: still waiting
    ASSERT_TRUE(r.snapshot().waiting_for_navigation) << command;
    r.post(command, "shore");
    r.cycle();
    EXPECT_FALSE(r.snapshot().waiting_for_navigation) << command;
    const LogEntry* interrupted = find(r.log(), "note", "nav.wait_interrupted");
    const LogEntry* started = find(r.log(), "event", "start");
    const LogEntry* applied = find(r.log(), "event", command);
    for (const LogEntry* e : {interrupted, started, applied}) ASSERT_NE(e, nullptr) << command;
    EXPECT_LT(interrupted->seq, started->seq);
    EXPECT_LT(started->seq, applied->seq);
    EXPECT_EQ(json::parse(interrupted->detail.view()).at("by"), command);
    EXPECT_EQ(find(r.log(), "note", "nav.ready"), nullptr);
    if (std::string_view(command) == "pause") {
      r.cycle();
      EXPECT_TRUE(r.snapshot().paused);
    } else {
      EXPECT_EQ(r.run().outcome, "aborted");
    }
  }
}

TEST(StartGate, TheStatusCarriesTheFlag) {
  VehicleStatus s;
  s.loop.waiting_for_navigation = true;
  EXPECT_EQ(web::status_json(s).at("waiting_for_navigation"), true);
  s.loop.waiting_for_navigation = false;
  EXPECT_EQ(web::status_json(s).at("waiting_for_navigation"), false);
}

}  // namespace
}  // namespace gannet::runtime
