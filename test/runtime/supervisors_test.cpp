// Supervisors that fire (issue 13), in the closed loop (seeded, simulated clock): each is
// triggered, and the abort or hold path, the run log's alarm and the status are checked.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include <unistd.h>

#include "../support/mission_fixture.hpp"
#include "../support/temp_db.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/storage/database.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;
using test::load;
using test::Loaded;
using test::options_for;

/// Out along a line 3 km north and back, with the way home in on_abort (at the plan's
/// return speed, so that what the supervisor keeps energy for is what on_abort flies).
json out_and_back(double return_speed) {
  return {{"gannet_plan", 1},
          {"name", "out-and-back"},
          {"vehicle", "morvarid"},
          {"limits", {{"return_speed_mps", return_speed}}},
          {"steps",
           {{{"id", "out"}, {"do", "goto"}, {"to", {{"n", 3000}, {"e", 0}}}, {"speed_mps", 1.2}, {"timeout_s", 4000}},
            {{"id", "back"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 0}}}, {"speed_mps", 1.2}, {"timeout_s", 4000}}}},
          {"on_abort",
           {{{"id", "home"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 0}}}, {"speed_mps", return_speed}, {"timeout_s", 6000}}}}};
}

const LogEntry* find(const std::vector<LogEntry>& log, const std::string& kind, const std::string& name) {
  for (const auto& e : log)
    if (e.kind == kind && e.name == name) return &e;
  return nullptr;
}

// A battery charged to 20 %: on the way out what is left stops covering the way home plus the
// reserve; battery.low aborts the mission, on_abort flies home, and the vehicle arrives with
// the reserve (the estimate was right), which a full battery never touches.
TEST(BatterySupervisor, LowBatteryAbortsHomeAndArrivesWithTheReserve) {
  const Loaded l = load(out_and_back(1.2).dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  ASSERT_GT(l.check.stats.energy_wh, 0);
  const math::BatterySpec& battery = l.vehicle.battery;
  ASSERT_TRUE(battery.present());
  constexpr double kWh = math::kJoulesPerWattHour;

  SimOptions o = options_for(l, 3);
  o.battery_charge = 0.20;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  double remaining_at_low = -1, estimated_need_wh = -1, t_low = -1;
  runner.run(
      [&](const LoopSnapshot& s) {
        if (t_low < 0 && find(runner.log(), "alarm", "battery.low")) {
          t_low = s.t_s;
          remaining_at_low = s.battery_remaining_wh;
          estimated_need_wh = s.battery_needed_wh;
        }
      },
      50);
  const RunReport r = runner.report();
  EXPECT_EQ(r.outcome, "aborted");
  const LogEntry* alarm = find(runner.log(), "alarm", "battery.low");
  ASSERT_NE(alarm, nullptr);
  const json detail = json::parse(alarm->detail);
  // The detail's figures are printed to 0.1 Wh: remaining below home + reserve may print equal.
  EXPECT_LE(detail["remaining_wh"].get<double>(), detail["home_wh"].get<double>() + detail["reserve_wh"].get<double>());
  EXPECT_NEAR(detail["reserve_wh"].get<double>(), battery.reserve_j() / kWh, 0.1);
  // The supervisor event went into the net (taken, not ignored), the way home was flown.
  bool taken = false;
  for (const auto& e : runner.log()) taken = taken || (e.kind == "event" && e.name == "battery.low");
  EXPECT_TRUE(taken);
  std::map<std::string, StepState> states;
  for (const auto& s : r.steps) states[s.id] = s.state;
  EXPECT_EQ(states["out"], StepState::Aborted);
  EXPECT_EQ(states["back"], StepState::Skipped);
  EXPECT_EQ(states["home"], StepState::Done);
  // It fired on the way out, well before the end of the leg (20 % of 8 kWh is 1.6 kWh; the
  // reserve is 1.2 kWh).
  ASSERT_GT(t_low, 0);
  EXPECT_LT(t_low, 2500.0);
  ASSERT_TRUE(r.energy_used_wh && r.battery_soc_end);
  const double end_wh = *r.battery_soc_end * battery.capacity_j / kWh;
  const double home_wh = detail["home_wh"].get<double>();
  const double spent_home_wh = detail["remaining_wh"].get<double>() - end_wh;
  std::printf("battery.low at t = %.0f s with %.0f Wh left (home %.0f Wh + reserve %.0f Wh); home spent %.0f Wh, "
              "arrived with %.0f Wh (reserve %.0f Wh)\n",
              t_low, detail["remaining_wh"].get<double>(), home_wh, detail["reserve_wh"].get<double>(), spent_home_wh,
              end_wh, battery.reserve_j() / kWh);
  // The estimate of the way home within 10 % of what it cost (the turn and the deceleration
  // are not in it), so the reserve arrives nearly untouched.
  EXPECT_NEAR(spent_home_wh, home_wh, 0.10 * home_wh);  // measured: 203 Wh for 200 Wh
  EXPECT_GT(end_wh, 0.95 * battery.reserve_j() / kWh);  // measured: 1197 of 1200 Wh
  EXPECT_GT(remaining_at_low, 0);
  EXPECT_GT(estimated_need_wh, 0);

  // Full: the same plan completes, nothing fires, and it used what the checker estimated.
  SimOptions full = options_for(l, 3);
  MissionRunner calm(*l.check.mission, l.vehicle, full);
  const RunReport f = calm.run();
  EXPECT_EQ(f.outcome, "completed");
  EXPECT_EQ(find(calm.log(), "alarm", "battery.low"), nullptr);
  ASSERT_TRUE(f.energy_used_wh);
  std::printf("full battery: drew %.0f Wh, the plan check estimated %.0f Wh\n", *f.energy_used_wh,
              l.check.stats.energy_wh);
  EXPECT_NEAR(*f.energy_used_wh, l.check.stats.energy_wh, 0.10 * l.check.stats.energy_wh);  // measured: 619 vs 614 Wh
}

/// A 2 km leg north at 1.2 m/s with the way home in on_abort.
json long_leg(const char* on_nav_degraded) {
  json plan = {{"gannet_plan", 1},
               {"name", "long-leg"},
               {"vehicle", "morvarid"},
               {"steps", {{{"id", "leg"}, {"do", "goto"}, {"to", {{"n", 2000}, {"e", 0}}}, {"speed_mps", 1.2}, {"timeout_s", 4000}}}},
               {"on_abort", {{{"id", "home"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 0}}}, {"speed_mps", 1.2}, {"timeout_s", 4000}}}}};
  if (on_nav_degraded != nullptr) plan["on_nav_degraded"] = on_nav_degraded;
  return plan;
}

// GPS lost for 1000 s: the EKF's position σ grows on dead reckoning past the vehicle's limit
// (5 m); after nav_timeout_s (10 s) more the supervisor raises navigation.degraded and, by
// default, aborts (on_abort flies home on dead reckoning). A 5 s outage never fires.
// A run with real drivers is restored, not replayed: a battery.low raised before the crash
// stays latched (the monitor's latch and the runner's), so the restored run does not raise it
// again, and the energy drawn continues from the checkpoint's.
TEST(BatterySupervisor, ARestoredRunKeepsTheLowBatteryLatchAndItsEnergy) {
  const Loaded l = load(out_and_back(1.2).dump());
  ASSERT_TRUE(l.check.verified());
  SimOptions o = options_for(l, 3);
  o.battery_charge = 0.20;
  MissionRunner first(*l.check.mission, l.vehicle, o);
  double t_low = -1;
  while (first.cycle()) {
    if (t_low < 0 && find(first.log(), "alarm", "battery.low")) t_low = first.time_s();
    if (t_low >= 0 && first.time_s() > t_low + 30.0) break;
  }
  ASSERT_GE(t_low, 0) << "battery.low never fired";
  const RunnerState st = first.state(true);
  ASSERT_TRUE(st.battery_low);
  MissionRunner second(*l.check.mission, l.vehicle, o);
  second.restore(st);
  while (second.cycle()) {
  }
  while (first.cycle()) {
  }
  int lows = 0, misfits = 0;
  for (const auto& e : second.log()) {
    lows += e.kind == "alarm" && e.name == "battery.low";
    misfits += e.name == "restore.task_state";
  }
  EXPECT_EQ(lows, 0);  // the restored log starts after the checkpoint: not raised a second time
  int first_lows = 0;
  for (const auto& e : first.log()) first_lows += e.kind == "alarm" && e.name == "battery.low";
  EXPECT_EQ(first_lows, 1);
  EXPECT_TRUE(second.state().battery_low);
  EXPECT_EQ(misfits, 0);
  const RunReport a = first.report(), b = second.report();
  EXPECT_EQ(b.outcome, "aborted");
  ASSERT_TRUE(a.energy_used_wh && b.energy_used_wh);
  std::printf("energy used: uninterrupted %.2f Wh, restored %.2f Wh; track %.1f / %.1f m\n", *a.energy_used_wh,
              *b.energy_used_wh, a.track_length_m, b.track_length_m);
  EXPECT_NEAR(*b.energy_used_wh, *a.energy_used_wh, 0.01 * *a.energy_used_wh);
  EXPECT_NEAR(b.track_length_m, a.track_length_m, 0.005 * a.track_length_m);
}

// A latched supervisor stays latched across a restore (a run with drivers resumed after a
// crash): the vehicle is still outside the geofence, past its time limit, but neither is
// raised or logged again. The counter-case, restored without the runner's own state (as a
// checkpoint without task states would), raises both a second time.
int entries(const std::vector<LogEntry>& log, const std::string& name, double after_s = -1) {
  int n = 0;
  for (const auto& e : log) n += e.name == name && e.t_s >= after_s && (e.kind == "event" || e.kind == "dropped" || e.kind == "ignored");
  return n;
}

/// Runs `plan` on a current to `t_ckpt`, checkpoints, and restores the checkpoint into two new
/// runners, with and without the runner's own state; checks that `entry` (raised once before
/// the checkpoint, its condition still true after) is raised again only by the latter.
void latched_across_restore(const std::string& plan, const math::Vec2& current, double t_ckpt, const std::string& entry) {
  const Loaded l = load(plan);
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l);
  o.current_ned_mps = current;
  MissionRunner first(*l.check.mission, l.vehicle, o);
  while (first.time_s() < t_ckpt) ASSERT_TRUE(first.cycle());
  const double at = first.time_s();
  ASSERT_EQ(entries(first.log(), entry), 1) << entry;
  const RunnerState with_tasks = first.state(true), without = first.state(false);
  while (first.cycle()) {
  }
  MissionRunner second(*l.check.mission, l.vehicle, o);
  second.restore(with_tasks);
  while (second.cycle()) {
  }
  // The restored run's log continues after the checkpoint: the entry is not there again, as
  // it is not in the uninterrupted run's.
  EXPECT_EQ(entries(first.log(), entry, at), 0) << entry;
  EXPECT_EQ(entries(second.log(), entry, at), 0) << entry;
  EXPECT_EQ(second.report().outcome, first.report().outcome);
  EXPECT_EQ(second.report().geofence_breaches, first.report().geofence_breaches);
  for (const auto& e : second.log()) EXPECT_NE(e.name, "restore.task_state") << e.detail;

  MissionRunner forgetful(*l.check.mission, l.vehicle, o);
  forgetful.restore(without);
  while (forgetful.cycle()) {
  }
  EXPECT_GE(entries(forgetful.log(), entry, at), 1) << entry;  // raised again (posted, and dropped by the net)
  std::printf("%s raised once before the checkpoint at %.1f s: after it, restored %d, uninterrupted %d, "
              "restored without the runner's state %d\n", entry.c_str(), at, entries(second.log(), entry, at),
              entries(first.log(), entry, at), entries(forgetful.log(), entry, at));
}

TEST(Supervisors, ALatchedGeofenceBreachStaysLatchedAfterARestore) {
  // Drifting out of a tight fence on a current, and on out during on_abort.
  latched_across_restore(R"({"gannet_plan": 1, "name": "fence", "vehicle": "morvarid",
    "limits": {"geofence": [{"n": -40, "e": -40}, {"n": -40, "e": 40}, {"n": 40, "e": 40}, {"n": 40, "e": -40}]},
    "steps": [{"id": "drift", "do": "wait", "duration_s": 600, "drift": true}],
    "on_abort": [{"id": "drift_on", "do": "wait", "duration_s": 100, "drift": true}]})",
                         math::current_velocity_ned(0.5, 0.0), 120.0, "geofence.breach");
}

TEST(Supervisors, AnExceededTimeLimitStaysLatchedAfterARestore) {
  // A goto planned at 200 s against a current that leaves it 0.3 m/s: past 250 s at 250 s.
  latched_across_restore(R"({"gannet_plan": 1, "name": "late", "vehicle": "morvarid",
    "limits": {"max_duration_s": 250},
    "steps": [{"id": "north", "do": "goto", "to": {"n": 200, "e": 0}, "speed_mps": 1.0, "timeout_s": 3000}],
    "on_abort": [{"id": "wait", "do": "wait", "duration_s": 60}]})",
                         math::current_velocity_ned(0.7, math::kPi), 270.0, "mission.time_exceeded");
}

TEST(NavigationSupervisor, AGpsOutageAbortsOnDeadReckoningAndAShortOneDoesNot) {
  const Loaded l = load(long_leg(nullptr).dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l, 5);
  o.gps_outages = {{300.0, 1300.0}};
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  const LogEntry* alarm = find(runner.log(), "alarm", "navigation.degraded");
  ASSERT_NE(alarm, nullptr);
  std::printf("GPS lost at 300 s: navigation.degraded at t = %.1f s, %s\n", alarm->t_s, alarm->detail.c_str());
  EXPECT_GT(alarm->t_s, 310.0);  // σ must grow past the limit first, then the timeout runs
  EXPECT_LT(alarm->t_s, 1300.0);
  const json detail = json::parse(alarm->detail);
  EXPECT_EQ(detail["policy"], "abort");
  EXPECT_GT(detail["position_sigma_m"].get<double>(), l.vehicle.max_position_sigma_m);
  bool taken = false;
  for (const auto& e : runner.log()) taken = taken || (e.kind == "event" && e.name == "navigation.degraded");
  EXPECT_TRUE(taken);
  EXPECT_EQ(r.outcome, "aborted");

  SimOptions brief = options_for(l, 5);
  brief.gps_outages = {{300.0, 305.0}};
  MissionRunner calm(*l.check.mission, l.vehicle, brief);
  EXPECT_EQ(calm.run().outcome, "completed");
  EXPECT_EQ(find(calm.log(), "alarm", "navigation.degraded"), nullptr);
}

// on_nav_degraded "hold": the mission pauses and the vehicle keeps station on dead reckoning;
// when fixes return and the position is good again it recovers, resumes and completes.
TEST(NavigationSupervisor, HoldKeepsStationOnDeadReckoningUntilTheFixReturns) {
  const Loaded l = load(long_leg("hold").dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l, 5);
  o.gps_outages = {{300.0, 1300.0}};
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  double t_alarm = -1, paused_from_n = 0, held_max_m = 0;
  bool paused_seen = false;
  math::Vec2 at_pause = math::Vec2::Zero();
  runner.run(
      [&](const LoopSnapshot& s) {
        if (t_alarm < 0 && find(runner.log(), "alarm", "navigation.degraded")) t_alarm = s.t_s;
        if (s.paused && s.t_s < 1300.0) {
          if (!paused_seen) at_pause = s.true_pos, paused_from_n = s.true_pos.x();
          paused_seen = true;
          // Measured once the vehicle has braked (the station is where it comes to rest).
          if (s.t_s > t_alarm + 60.0) held_max_m = std::max(held_max_m, (s.true_pos - at_pause).norm());
        }
      },
      50);
  const RunReport r = runner.report();
  ASSERT_GT(t_alarm, 0);
  EXPECT_TRUE(paused_seen);
  const LogEntry* recovered = find(runner.log(), "note", "navigation.recovered");
  ASSERT_NE(recovered, nullptr);
  EXPECT_GE(recovered->t_s, 1300.0);
  EXPECT_EQ(r.outcome, "completed");
  std::printf("hold: degraded at %.1f s, paused at n = %.0f m, held within %.1f m of it on dead reckoning, recovered at "
              "%.1f s\n",
              t_alarm, paused_from_n, held_max_m, recovered->t_s);
  EXPECT_LT(held_max_m, 20.0);  // measured 8.7 m
}

// The port thruster loses 60 % of its force at 300 s on the way out: the actuator monitor
// (nav.fading_kf, the fading filter of REFERENCE.md §4) raises the alarm naming itself, the
// supervisor event actuators.fault preempts the mission to on_abort, which flies home on the
// thruster that is left; the run ends aborted and the task's health says why. Healthy, the
// same leg never raises it.
TEST(ActuatorSupervisor, AThrusterLosingSixtyPercentAbortsHome) {
  const Loaded l = load(long_leg(nullptr).dump());
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l, 4);
  o.thruster_faults = {{.t_s = 300.0, .port = 0.4, .stbd = 1.0}};
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  const LogEntry* alarm = find(runner.log(), "alarm", "fkf.actuator_fault");
  ASSERT_NE(alarm, nullptr);
  std::printf("port thruster at 40 %% from 300 s: actuators.fault at t = %.2f s, %s\n", alarm->t_s, alarm->detail.c_str());
  // The fault's 300 s count from the start, which waited for navigation (r.start_wait_s); the
  // log's times from the first cycle.
  EXPECT_GT(alarm->t_s - r.start_wait_s, 300.0);
  EXPECT_LT(alarm->t_s - r.start_wait_s, 312.0);  // measured 306.1 s (305.5 s after the gate)
  const json detail = json::parse(alarm->detail);
  EXPECT_EQ(detail["task"], "nav.fading_kf");
  EXPECT_EQ(detail["event"], "actuators.fault");
  // The supervisor event was taken by the net right after the alarm, and preempted the leg.
  const LogEntry* event = find(runner.log(), "event", "actuators.fault");
  ASSERT_NE(event, nullptr);
  EXPECT_GT(event->seq, alarm->seq);
  EXPECT_NEAR(event->t_s, alarm->t_s, 0.1);
  std::map<std::string, StepState> states;
  for (const auto& s : r.steps) states[s.id] = s.state;
  EXPECT_EQ(states["leg"], StepState::Aborted);
  EXPECT_EQ(states["home"], StepState::Done);
  EXPECT_EQ(r.outcome, "aborted");
  bool faulted = false;
  for (const auto& t : runner.task_health())
    if (t.name == "nav.fading_kf") faulted = t.state == "faulted" && t.reason == "fkf.actuator_fault" && t.faults == 1;
  EXPECT_TRUE(faulted);

  MissionRunner calm(*l.check.mission, l.vehicle, options_for(l, 4));
  EXPECT_EQ(calm.run().outcome, "completed");
  EXPECT_EQ(find(calm.log(), "alarm", "fkf.actuator_fault"), nullptr);
}

// The same through the onboard service: the alarm is in GET /api/status's alarms and the
// monitor's health in its tasks; the run is aborted.
TEST(ActuatorSupervisor, TheAlarmShowsInTheStatus) {
  const test::TempDb file("actuator_status");
  const std::filesystem::path& db = file.path;
  {
    const Loaded l = load(long_leg(nullptr).dump());
    VehicleOptions vo;
    vo.vehicle = l.vehicle;
    vo.db_path = db.string();
    vo.sim.seed = 4;
    vo.sim.thruster_faults = {{.t_s = 300.0, .port = 0.4, .stbd = 1.0}};
    vo.speedup = 0;
    Vehicle v(vo);
    const auto up = v.upload_plan(long_leg(nullptr).dump(), "leg.json");
    ASSERT_TRUE(up.accepted());
    ASSERT_TRUE(v.start(up.plan_id).ok());
    const auto rep = v.wait(120);
    ASSERT_TRUE(rep.has_value());
    EXPECT_EQ(rep->outcome, "aborted");
    const VehicleStatus st = v.status();
    EXPECT_EQ(st.state, "aborted");
    bool alarmed = false;
    for (const auto& a : st.alarms)
      alarmed |= a.name == "fkf.actuator_fault" && a.message.find("nav.fading_kf") != std::string::npos;
    EXPECT_TRUE(alarmed);
    bool listed = false;
    for (const auto& t : st.tasks) listed |= t.name == "nav.fading_kf" && t.state == "faulted";
    EXPECT_TRUE(listed);
  }
}

// Stopped after the alarm and started again (the run resumes from its checkpoint by replay):
// the fault comes from the run's own record, not from the options of the process that resumes
// it (which has none), the replay comes out identical, and the log has the alarm once.
TEST(ActuatorSupervisor, AResumedRunReplaysTheFaultAndRaisesItOnce) {
  const test::TempDb file("actuator_resume");
  const std::filesystem::path& db = file.path;
  const Loaded l = load(long_leg(nullptr).dump());
  VehicleOptions vo;
  vo.vehicle = l.vehicle;
  vo.db_path = db.string();
  vo.sim.seed = 4;
  vo.speedup = 200;  // paced, so that it can be stopped on the way home
  std::int64_t run = 0;
  {
    VehicleOptions faulty = vo;
    faulty.sim.thruster_faults = {{.t_s = 300.0, .port = 0.4, .stbd = 1.0}};
    Vehicle v(faulty);
    const auto up = v.upload_plan(long_leg(nullptr).dump(), "leg.json");
    ASSERT_TRUE(up.accepted());
    ASSERT_TRUE(v.start(up.plan_id).ok());
    bool alarmed = false;
    while (!alarmed && !v.wait(0.01))
      for (const auto& a : v.status().alarms) alarmed |= a.name == "fkf.actuator_fault";
    ASSERT_TRUE(alarmed);
    ASSERT_EQ(v.status().state, "running");  // flying home under on_abort
    run = *v.status().run;
    v.stop();
  }
  {
    vo.speedup = 0;
    Vehicle v(vo);  // resumes the unfinished run
    const auto rep = v.wait(120);
    ASSERT_TRUE(rep.has_value());
    EXPECT_EQ(rep->outcome, "aborted");
  }
  auto d = storage::Database::open(db.string());
  int alarms = 0, resumed = 0;
  std::uint64_t after = 0;
  for (auto page = d.events_after(run, after, 1000); !page.empty(); page = d.events_after(run, after, 1000)) {
    after = page.back().seq;
    for (const auto& e : page) {
      alarms += e.kind == "alarm" && e.name == "fkf.actuator_fault";
      resumed += e.kind == "resumed";
    }
  }
  EXPECT_EQ(resumed, 1);
  EXPECT_EQ(alarms, 1);
}

}  // namespace
}  // namespace gannet::runtime
