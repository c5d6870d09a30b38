// Closed-loop missions on the simulated vehicle (seeded, deterministic): what issue 6 must
// demonstrate. Each run simulates up to an hour of mission time in under a second.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "../support/mission_fixture.hpp"
#include "gannet/math/angles.hpp"
#include "alloc_counter.hpp"

namespace gannet::runtime {
namespace {

using test::kExamples;
using test::load;
using test::Loaded;
using test::options_for;
using test::read;

TEST(MissionRunner, EveryExampleCompletes) {
  for (const auto& e : std::filesystem::directory_iterator(kExamples)) {
    if (e.path().extension() != ".json") continue;
    const Loaded l = load(read(e.path()));
    ASSERT_TRUE(l.check.verified()) << e.path();
    MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
    const RunReport r = runner.run();
    EXPECT_EQ(r.outcome, "completed") << e.path();
    for (const auto& s : r.steps)
      if (s.id != "standoff") {
        EXPECT_EQ(s.state, StepState::Done) << e.path() << " step " << s.id;
      }
  }
}

// The top speed a plan may ask for is one the vehicle can steer at: every built-in vehicle,
// at its max_speed_mps() (the model's top speed at full thrust unless the file sets a lower
// max_operating_speed; none does), steps its heading by 30° and by 110° and holds it. The loop
// turns at its reference rate, which at speed is the hull's sustainable turn rate
// (HeadingController::max_turn_rate_at; Morvarid 0.0105 rad/s at 3.79 m/s, its hull being
// directionally unstable at speed). Bounds: within 1° of the new heading by the reference's
// turn time at top speed plus 40 s (the vehicle slows in the turn, which lets it turn faster),
// at most 0.5° past it and within 0.5° afterwards (measured ≤ 0.26°: the simulator's waves),
// and back above 90 % of top speed once settled (the turn itself costs up to 30 %: the
// allocation gives up surge for the yaw moment when both thrusters are at full ahead).
TEST(MissionRunner, EveryVehicleHoldsAHeadingAtItsTopSpeed) {
  for (const std::string& name : drivers::builtin_vehicle_names()) {
    const auto v = drivers::resolve_vehicle(name);
    ASSERT_TRUE(v.ok()) << name;
    const double top = std::floor(v.vehicle->max_speed_mps() * 100.0) / 100.0;
    tasks::HeadingController loop(v.vehicle->hull, v.vehicle->thrusters);
    ASSERT_TRUE(loop.configure({}).empty());
    for (const double kStepDeg : {30.0, 110.0}) {
    constexpr double kRampS = 90.0;
    const double turn_s = math::deg_to_rad(kStepDeg) / std::min(0.15, loop.max_turn_rate_at(top));
    const double settle_by_s = kRampS + turn_s + 40.0;
    const double end_s = settle_by_s + 60.0;
    const std::string plan = R"({"gannet_plan": 1, "name": "top-speed", "vehicle": ")" + name + R"(",
      "steps": [{"id": "a", "do": "hold_heading", "heading_deg": 0, "speed_mps": )" + std::to_string(top) +
                             R"(, "duration_s": )" + std::to_string(kRampS) + R"(},
                {"id": "b", "do": "hold_heading", "heading_deg": )" + std::to_string(kStepDeg) + R"(, "speed_mps": )" +
                             std::to_string(top) + R"(, "duration_s": )" + std::to_string(end_s - kRampS) + R"(}]})";
    const Loaded l = load(plan);
    ASSERT_TRUE(l.check.verified()) << name << ": " << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
    MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
    double before_deg = 0, overshoot_deg = 0, after_deg = 0, slowest = 1e9, settled_s = -1, at_step = 0, dip = 1e9;
    while (runner.cycle()) {
      const LoopSnapshot& s = runner.snapshot();
      const double heading_deg = math::rad_to_deg(s.true_heading_rad);
      if (s.t_s > 60.0 && s.t_s < kRampS) before_deg = std::max(before_deg, std::abs(heading_deg));
      if (s.t_s < kRampS) {
        at_step = s.speed_mps;
        continue;
      }
      const double off_deg = math::rad_to_deg(math::angle_difference(s.true_heading_rad, math::deg_to_rad(kStepDeg)));
      overshoot_deg = std::max(overshoot_deg, off_deg);
      if (std::abs(off_deg) > 1.0) settled_s = -1;
      else if (settled_s < 0) settled_s = s.t_s;
      if (s.t_s > settle_by_s) after_deg = std::max(after_deg, std::abs(off_deg));
      if (s.t_s > settle_by_s) slowest = std::min(slowest, s.speed_mps);
      dip = std::min(dip, s.speed_mps);
    }
    std::cout << "[ measured ] " << name << " at " << top << " m/s, step " << kStepDeg << " deg: before the step within " << before_deg
              << " deg, overshoot " << overshoot_deg << " deg, within 1 deg from " << settled_s - kRampS
              << " s after the step (reference turn " << turn_s << " s), then within " << after_deg
              << " deg, speed at the step " << at_step << " m/s, slowest in the turn " << dip << " m/s, after it " << slowest << " m/s\n";
    EXPECT_LT(before_deg, 1.0) << name << " at " << top << " m/s";
    EXPECT_GE(settled_s, 0.0) << name;
    EXPECT_LT(settled_s, settle_by_s) << name << " at " << top << " m/s";
    EXPECT_LT(overshoot_deg, 0.5) << name << " at " << top << " m/s";
    EXPECT_LT(after_deg, 0.5) << name << " at " << top << " m/s";
    EXPECT_GT(slowest, 0.9 * top) << name << " at " << top << " m/s";
    }
  }
}

TEST(MissionRunner, SurveyUnderCrossCurrentTracksItsLines) {
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  SimOptions o = options_for(l);
  o.current_ned_mps = math::current_velocity_ned(0.2, 0.0);  // across the east-west transects
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  ASSERT_EQ(r.outcome, "completed");
  // Issue 6: cross-track RMS <= 1.5 m on the survey's transects (true position, turns
  // excluded, the capture of the first line included). Measured 0.84 m (seed 1). Over every
  // path-following step it is 1.62 m: the return leg starts with a half turn from the last
  // transect and its capture dominates (2.58 m RMS, 19 m max); bound it too.
  EXPECT_LE(r.survey_cross_track_rms_m, 1.5);
  EXPECT_GE(r.survey_cross_track_rms_m, 0.0);
  EXPECT_LT(r.cross_track_rms_m, 1.75);
  for (const auto& s : r.steps) {
    if (s.id == "survey") {
      EXPECT_DOUBLE_EQ(s.cross_track_rms_m, r.survey_cross_track_rms_m);
    }
  }
  EXPECT_LT(r.nav_error_rms_m, 2.0);
  ASSERT_TRUE(r.min_obstacle_distance_m);
  EXPECT_GT(*r.min_obstacle_distance_m, 10.0);  // the plan routes round the wrecks
  EXPECT_EQ(r.geofence_breaches, 0);
}

TEST(MissionRunner, GeofenceBreachAbortsAndRunsOnAbort) {
  // A strong current sets the vehicle out of a tight geofence while it holds station.
  const std::string plan = R"({"gannet_plan": 1, "name": "breach", "vehicle": "morvarid",
    "limits": {"geofence": [{"n": -40, "e": -40}, {"n": -40, "e": 40}, {"n": 40, "e": 40}, {"n": 40, "e": -40}]},
    "steps": [{"id": "drift", "do": "wait", "duration_s": 600, "drift": true}],
    "on_abort": [{"id": "recover", "do": "station_keep", "at": {"n": 0, "e": 0}, "radius_m": 5, "duration_s": 30}]})";
  const Loaded l = load(plan);
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l);
  o.current_ned_mps = math::current_velocity_ned(0.5, 0.0);
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "aborted");
  EXPECT_GE(r.geofence_breaches, 1);
  bool breach_fired = false;
  for (const auto& e : runner.log()) breach_fired |= e.kind == "fired" && e.name == "supervisor.geofence.breach";
  EXPECT_TRUE(breach_fired);
  std::map<std::string, std::string> state;
  for (const auto& s : r.steps) state[s.id] = std::string(step_state_name(s.state));
  EXPECT_EQ(state["drift"], "aborted");
  EXPECT_EQ(state["recover"], "done");
}

// After a breach the geofence re-arms once the vehicle is back inside by a margin, and a
// second crossing is seen again (here during on_abort, where the net drops it).
TEST(MissionRunner, GeofenceReArmsOnceBackInsideByAMargin) {
  // A current sets the drifting vehicle out; on_abort brings it back, then lets it drift out again.
  const std::string plan = R"({"gannet_plan": 1, "name": "rearm", "vehicle": "morvarid",
    "limits": {"geofence": [{"n": -40, "e": -40}, {"n": -40, "e": 40}, {"n": 40, "e": 40}, {"n": 40, "e": -40}]},
    "steps": [{"id": "drift", "do": "wait", "duration_s": 600, "drift": true}],
    "on_abort": [{"id": "back", "do": "goto", "to": {"n": 0, "e": 0}, "speed_mps": 1.2},
                 {"id": "drift_again", "do": "wait", "duration_s": 600, "drift": true}]})";
  const Loaded l = load(plan);
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l);
  o.current_ned_mps = math::current_velocity_ned(0.5, 0.0);
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "aborted");
  std::vector<std::string> trail;  // the geofence's entries, in order
  for (const auto& e : runner.log())
    if (e.name == "geofence.breach" || e.name == "geofence.rearmed") trail.push_back(e.kind.str() + " " + e.name.str());
  // The second breach reaches the net, which drops it: the mission is already aborting.
  const std::vector<std::string> want{"event geofence.breach", "note geofence.rearmed", "event geofence.breach",
                                      "dropped geofence.breach"};
  EXPECT_EQ(trail, want);
  EXPECT_EQ(r.geofence_breaches, 2);
}

TEST(MissionRunner, PausedRunHoldsPositionAndResumes) {
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  SimOptions o = options_for(l);
  o.scripted_events = {{600.0, "pause"}, {1200.0, "resume"}};
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  math::Vec2 at = math::Vec2::Zero();
  double max_drift = 0;
  std::string step_at_pause;
  double start_s = -1;  // scripted events count from the start, which waits for navigation
  while (runner.cycle()) {
    if (start_s < 0)
      for (const auto& e : runner.log())
        if (e.kind == "event" && e.name == "start") start_s = e.t_s;
    const double t = runner.time_s() - std::max(0.0, start_s);
    // Where the operator paused it, and how far it wanders during the 10 minutes of pause.
    if (t >= 600 && t < 600.03) at = runner.snapshot().true_pos, step_at_pause = runner.snapshot().step;
    if (t >= 600.1 && t < 1200) {
      max_drift = std::max(max_drift, (runner.snapshot().true_pos - at).norm());
      EXPECT_TRUE(runner.snapshot().paused) << t;
    }
  }
  const RunReport r = runner.report();
  EXPECT_EQ(r.outcome, "completed");
  EXPECT_LE(max_drift, 10.0);
  EXPECT_EQ(step_at_pause, "survey");
  // The pause froze the step's timers: the run took about 600 s longer than the unpaused one.
  MissionRunner plain(*l.check.mission, l.vehicle, options_for(l));
  const RunReport p = plain.run();
  EXPECT_NEAR(r.sim_time_s - p.sim_time_s, 600.0, 60.0);
}

// Issue 12, item 4: a cycle allocates nothing. Counted with operator new over every cycle of a
// run that has step changes (goto, wait, a repeated pair of gotos, hold_heading, then
// on_abort's goto), a step timeout that fails the step (on_fail continue), the same steps
// started again (the repeat), operator events (pause, resume, and an abort the net ignores
// while aborting, each logged with its sender), and a supervisor firing: the geofence breach
// that aborts the mission into on_abort. The behaviours are built when the runner is
// (MissionRunner's constructor), the log's entries are fixed-size and reserved, the geofence
// is the plan's. Nothing is excepted: not the first cycle either. Then the same over the
// harbour survey with a pause, a resume and an abort.
TEST(MissionRunner, NoCycleAllocates) {
  const Loaded l = load(R"({"gannet_plan": 1, "name": "no_allocation", "vehicle": "morvarid",
    "limits": {"geofence": [{"n": -150, "e": -150}, {"n": -150, "e": 400}, {"n": 150, "e": 400}, {"n": 150, "e": -150}]},
    "steps": [{"id": "out", "do": "goto", "to": {"n": 0, "e": 100}, "speed_mps": 1.5},
              {"id": "keep_station_at_the_entrance", "do": "wait", "duration_s": 60, "timeout_s": 20, "on_fail": "continue"},
              {"id": "laps", "repeat": 2, "steps": [
                {"id": "lap_north", "do": "goto", "to": {"n": 60, "e": 150}, "speed_mps": 1.5},
                {"id": "lap_south", "do": "follow_path", "path": [{"n": 60, "e": 200}, {"n": 0, "e": 200}], "speed_mps": 1.5}]},
              {"id": "leave_the_fence", "do": "hold_heading", "heading_deg": 0, "speed_mps": 1.5, "duration_s": 900}],
    "on_abort": [{"id": "home", "do": "goto", "to": {"n": 0, "e": 0}, "speed_mps": 1.5}]})");
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  SimOptions o = options_for(l);
  o.started_by = "operator.console.with_a_long_name";
  o.scripted_events = {{100.0, "pause"}, {130.0, "resume"}, {600.0, "abort"}};
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  std::uint64_t cycles = 0, allocations = 0;
  bool more = true;
  while (more) {
    const gannet::test::AllocationCounter counter;
    more = runner.cycle();
    const std::uint64_t n = counter.count();
    ++cycles, allocations += n;
    EXPECT_EQ(n, 0u) << "cycle " << cycles << " at t = " << runner.time_s() << " s allocated";
  }
  const RunReport r = runner.report();
  EXPECT_EQ(r.outcome, "aborted");
  EXPECT_GE(r.geofence_breaches, 1);
  std::map<std::string, std::string> state;
  for (const auto& s : r.steps) state[s.id] = std::string(step_state_name(s.state));
  EXPECT_EQ(state["keep_station_at_the_entrance"], "failed");
  EXPECT_EQ(state["leave_the_fence"], "aborted");
  EXPECT_EQ(state["home"], "done");
  // What the run went through, from its log.
  std::map<std::string, int> seen;
  int lap_starts = 0;
  for (const auto& e : runner.log()) {
    const std::string kind(std::string_view(e.kind)), name(std::string_view(e.name));
    ++seen[kind + " " + name];
    lap_starts += kind == "fired" && std::string_view(e.step) == "lap_north" && name.ends_with("start");
    if (kind == "event" && (name == "pause" || name == "resume" || name == "abort")) {
      EXPECT_EQ(std::string_view(e.detail), R"({"from":"script"})");
    }
    if (kind == "event" && name == "start") {
      EXPECT_EQ(std::string_view(e.detail), R"({"from":"operator.console.with_a_long_name"})");
    }
  }
  EXPECT_EQ(seen["event pause"], 1);
  EXPECT_EQ(seen["event resume"], 1);
  EXPECT_EQ(seen["event geofence.breach"], 1);
  EXPECT_EQ(seen["fired supervisor.geofence.breach"], 1);
  EXPECT_EQ(seen["event keep_station_at_the_entrance.timeout"], 1);
  EXPECT_EQ(seen["event abort"], 1);  // while on_abort runs: the net drops it
  EXPECT_EQ(lap_starts, 2) << "the repeat starts its body's steps twice";
  std::cout << "[ measured ] " << cycles << " cycles (" << runner.log().size()
            << " log entries: step changes, a timeout, a repeat, pause/resume/abort, a geofence breach): allocated "
            << allocations << "\n";
  // And the issue's harbour survey with a pause, a resume and an abort (obstacles, a survey
  // grid, a step change): every cycle, the logging ones included.
  const Loaded survey = load(read(kExamples / "harbour_survey.json"));
  SimOptions so = options_for(survey);
  so.scripted_events = {{600.0, "pause"}, {700.0, "resume"}, {3500.0, "abort"}};
  MissionRunner harbour(*survey.check.mission, survey.vehicle, so);
  std::uint64_t survey_cycles = 0, survey_allocations = 0;
  for (bool go = true; go;) {
    const gannet::test::AllocationCounter counter;
    go = harbour.cycle();
    const std::uint64_t n = counter.count();
    ++survey_cycles, survey_allocations += n;
    ASSERT_EQ(n, 0u) << "harbour survey cycle " << survey_cycles << " at t = " << harbour.time_s() << " s allocated";
  }
  EXPECT_EQ(harbour.report().outcome, "aborted");
  std::cout << "[ measured ] " << survey_cycles << " cycles of the harbour survey (pause, resume, abort; "
            << harbour.log().size() << " log entries): allocated " << survey_allocations << "\n";
}

// A retried step starts its behaviour again (built once, when the mission was loaded): from
// where the vehicle is then, with the step's clock from zero; nothing allocates doing it.
TEST(MissionRunner, RetryStartsTheSameBehaviourAgainFromWhereTheVehicleIs) {
  const Loaded l = load(R"({"gannet_plan": 1, "name": "retry", "vehicle": "morvarid",
    "steps": [{"id": "far", "do": "goto", "to": {"n": 0, "e": 300}, "speed_mps": 1.5, "timeout_s": 120, "on_fail": "retry:1"}]})");
  ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
  std::uint64_t allocations = 0;
  for (bool more = true; more;) {
    const gannet::test::AllocationCounter counter;
    more = runner.cycle();
    allocations += counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  const RunReport r = runner.report();
  EXPECT_EQ(r.outcome, "completed");
  int starts = 0, timeouts = 0;
  for (const auto& e : runner.log()) {
    starts += e.kind == "fired" && e.name == "far.start";
    timeouts += e.kind == "event" && e.name == "far.timeout";
  }
  EXPECT_EQ(starts, 2);
  EXPECT_EQ(timeouts, 1);
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_EQ(r.steps[0].state, StepState::Done);
  EXPECT_GT(r.steps[0].t_end, 150.0);  // the retry flew on from where the first attempt left it
  EXPECT_LT(r.steps[0].t_end, 120.0 + 120.0);
}

TEST(MissionRunner, TracksStayBoundedAndCoverALongRun) {
  // A hold of 6 hours samples more points than the tracks keep: they thin to every other
  // point (twice the period) and still span the run.
  const Loaded l = load(R"({"gannet_plan": 1, "name": "long", "vehicle": "morvarid",
    "steps": [{"id": "hold", "do": "station_keep", "at": {"n": 0, "e": 0}, "radius_m": 5, "duration_s": 21600}]})");
  ASSERT_TRUE(l.check.verified());
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "completed");
  const auto& trace = runner.trace();
  ASSERT_LE(trace.size(), MissionRunner::kTrackCapacity);
  EXPECT_EQ(runner.true_track().size(), trace.size());
  EXPECT_GT(trace.size(), MissionRunner::kTrackCapacity / 2);
  EXPECT_LT(trace.front().t_s, 1.0);
  EXPECT_GT(trace.back().t_s, 21600.0 - 3.0);
  for (std::size_t i = 1; i < trace.size(); ++i) ASSERT_NEAR(trace[i].t_s - trace[i - 1].t_s, 2.0, 0.05) << i;  // 20 ms cycles
}

TEST(MissionRunner, SameSeedGivesTheSameEventLog) {
  const Loaded l = load(read(kExamples / "parallel_signals.json"));
  auto run = [&](std::uint64_t seed) {
    MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, seed));
    runner.run();
    std::vector<std::tuple<std::string, std::string, double>> log;
    for (const auto& e : runner.log()) log.emplace_back(e.kind, e.name, e.t_s);
    return log;
  };
  const auto a = run(7), b = run(7), c = run(8);
  EXPECT_EQ(a, b);
  EXPECT_GT(a.size(), 20u);
  EXPECT_NE(a, c);  // and the seed matters (sensor noise changes arrival times)
}

TEST(MissionRunner, OperatorAbortPreemptsTheRunningStep) {
  const Loaded l = load(read(kExamples / "dock_mothership.json"));
  SimOptions o = options_for(l);
  o.scripted_events = {{30.0, "abort"}, {31.0, "abort"}};  // idempotent
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "aborted");
  std::map<std::string, std::string> state;
  for (const auto& s : r.steps) state[s.id] = std::string(step_state_name(s.state));
  EXPECT_EQ(state["approach"], "aborted");
  EXPECT_EQ(state["dock"], "skipped");
  EXPECT_EQ(state["standoff"], "done");
}

// With real drivers a resumed run is restored, not replayed: the tracker starts again from the
// recorded API contacts' last reports (those not yet stale), so the picture is not blank.
TEST(MissionRunner, RestoreTracksTheRecordedContactsThatAreNotYetStale) {
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  MissionRunner first(*l.check.mission, l.vehicle, options_for(l));
  const auto report = [](std::uint32_t id, double t_s) {
    tasks::ContactReport r;
    r.id = id;
    r.stamp = math::Time{} + std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(t_s));
    r.has_position = true;
    r.pos_ned_m = {-2000.0, -2000.0};
    r.cog_rad = 0.0;
    r.sog_mps = 0.5;
    return r;
  };
  while (first.time_s() < 300.0) {
    if (first.cycles() == 500) first.push_contact(report(111, first.time_s()));   // t = 10 s: stale by 300 s
    if (first.cycles() == 12000) first.push_contact(report(222, first.time_s()));  // t = 240 s
    ASSERT_TRUE(first.cycle());
  }
  ASSERT_NE(first.contacts().find(222), nullptr);
  const RunnerState st = first.state();
  ASSERT_EQ(st.contacts.size(), 2u);
  MissionRunner second(*l.check.mission, l.vehicle, options_for(l));
  second.restore(st);
  EXPECT_EQ(second.recorded_contacts().size(), 2u);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(second.cycle());
  EXPECT_NE(second.contacts().find(222), nullptr);
  EXPECT_EQ(second.contacts().find(111), nullptr);
}

// A restore without replay (real drivers) continues the tasks' own states: right after the
// restore every task's snapshot is the checkpointed one, value for value, and the estimate
// continues from the checkpointed one instead of a raw fix.
const tasks::TaskSnapshot* task_state(const RunnerState& st, const std::string& name) {
  for (const auto& [n, t] : st.tasks)
    if (n == name) return &t;
  return nullptr;
}

TEST(MissionRunner, RestoreContinuesEveryTaskFromItsCheckpointedState) {
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  MissionRunner first(*l.check.mission, l.vehicle, options_for(l));
  while (first.time_s() < 600.0) ASSERT_TRUE(first.cycle());
  const RunnerState st = first.state(true);
  for (const char* name : {"nav.ekf", "nav.complementary", "control.heading", "control.speed", "nav.fading_kf", "supervisor.battery",
                           "guidance.avoid", "track.contacts", "guidance.colregs", kRunnerStateName})
    EXPECT_NE(task_state(st, name), nullptr) << name;
  bool step_task = false;  // the running survey step's path follower
  for (const auto& [n, t] : st.tasks) step_task = step_task || (n.find('/') != std::string::npos && t.version != 0);
  EXPECT_TRUE(step_task);

  MissionRunner second(*l.check.mission, l.vehicle, options_for(l));
  second.restore(st);
  const RunnerState restored = second.state(true);
  ASSERT_EQ(restored.tasks.size(), st.tasks.size());
  for (std::size_t i = 0; i < st.tasks.size(); ++i) {
    EXPECT_EQ(restored.tasks[i].first, st.tasks[i].first);
    EXPECT_EQ(restored.tasks[i].second, st.tasks[i].second) << st.tasks[i].first;
  }
  for (const auto& e : second.log()) EXPECT_NE(e.name, "restore.task_state") << e.detail;

  // One control period later both estimates have moved 0.02 s from the same state: the jump a
  // restore makes is what the measurements of one period change, centimetres (a restart from
  // the first fix is off by the GPS noise, metres).
  const math::Vec2 before = first.snapshot().est_pos;
  ASSERT_TRUE(first.cycle());
  ASSERT_TRUE(second.cycle());
  EXPECT_LT((second.snapshot().est_pos - first.snapshot().est_pos).norm(), 0.05);
  EXPECT_LT((second.snapshot().est_pos - before).norm(), 0.1);
  // The step's behaviour is re-created on that cycle with its tasks' states.
  for (const auto& e : second.log()) EXPECT_NE(e.name, "restore.task_state") << e.detail;

  // The report's totals cover the whole run: the track length within 0.5 % of an
  // uninterrupted run's (the restored run's plant restarts from the checkpoint's true state
  // with fresh sensor noise, so the track differs by the control's response to the noise).
  while (first.cycle()) {
  }
  while (second.cycle()) {
  }
  const RunReport a = first.report(), b = second.report();
  EXPECT_EQ(b.outcome, "completed");
  EXPECT_NEAR(b.track_length_m, a.track_length_m, 0.005 * a.track_length_m);
  EXPECT_NEAR(b.cross_track_rms_m, a.cross_track_rms_m, 0.1 * a.cross_track_rms_m + 0.05);
  std::printf("track length: uninterrupted %.2f m, restored at 600 s %.2f m; cross-track rms %.3f / %.3f m\n",
              a.track_length_m, b.track_length_m, a.cross_track_rms_m, b.cross_track_rms_m);
}

TEST(MissionRunner, RestoreWithoutTaskStatesRestartsTheFiltersFromTheSensors) {
  // The counterfactual of the test above (what a checkpoint without task states gives): the
  // estimate starts again from the first fix, so the 5 cm continuity bound would fail.
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  MissionRunner first(*l.check.mission, l.vehicle, options_for(l));
  while (first.time_s() < 600.0) ASSERT_TRUE(first.cycle());
  RunnerState st = first.state(true);
  st.tasks.clear();
  MissionRunner second(*l.check.mission, l.vehicle, options_for(l));
  second.restore(st);
  const math::Vec2 before = first.snapshot().est_pos;
  double worst = 0;
  bool valid = false;
  for (int i = 0; i < 200; ++i) {  // 4 s: the first fix comes within it
    ASSERT_TRUE(second.cycle());
    ASSERT_TRUE(first.cycle());
    if (second.nav().valid) {
      valid = true;
      worst = std::max(worst, (second.snapshot().est_pos - first.snapshot().est_pos).norm());
    }
  }
  EXPECT_TRUE(valid);
  EXPECT_GT(worst, 0.05) << "from " << before.transpose();
  std::printf("restarted filter: estimate %.2f m from the uninterrupted one within 4 s\n", worst);
}

TEST(MissionRunner, ATaskStateThatDoesNotFitIsAnAlarmAndThatTaskStartsAfresh) {
  const Loaded l = load(read(kExamples / "harbour_survey.json"));
  MissionRunner first(*l.check.mission, l.vehicle, options_for(l));
  while (first.time_s() < 300.0) ASSERT_TRUE(first.cycle());
  RunnerState st = first.state(true);
  for (auto& [name, t] : st.tasks) {
    if (name == "nav.ekf") t.values.pop_back();         // one value short
    if (name == "control.speed") t.version = 99;        // another layout
    if (name == "nav.complementary") t.values[2] = std::nan("");   // a NaN time
  }
  MissionRunner second(*l.check.mission, l.vehicle, options_for(l));
  ASSERT_NO_THROW(second.restore(st));
  std::map<std::string, std::string> reasons;
  for (const auto& e : second.log())
    if (e.kind == "alarm" && e.name == "restore.task_state") {
      const auto d = nlohmann::json::parse(e.detail.view());
      reasons[d.at("task").get<std::string>()] = d.at("reason").get<std::string>();
    }
  EXPECT_EQ(reasons["nav.ekf"], "task.state_size");
  EXPECT_EQ(reasons["control.speed"], "task.state_version");
  EXPECT_EQ(reasons["nav.complementary"], "task.state_value");
  EXPECT_EQ(reasons.count("control.heading"), 0u);
  const RunnerState after = second.state(true);
  EXPECT_EQ(*task_state(after, "control.heading"), *task_state(st, "control.heading"));  // the rest restored
  EXPECT_NE(*task_state(after, "nav.ekf"), *task_state(st, "nav.ekf"));  // fresh: not initialised
  // The log's seqs stay contiguous and the run goes on (the EKF from the sensors).
  for (std::size_t i = 1; i < second.log().size(); ++i) EXPECT_EQ(second.log()[i].seq, second.log()[i - 1].seq + 1);
  for (int i = 0; i < 500; ++i) ASSERT_TRUE(second.cycle());
  EXPECT_TRUE(second.nav().valid);
}

TEST(MissionRunner, ARestoredDockStepContinuesAtItsStage) {
  // The dock law's stage (and the platform it closes on) is restored with the step: the step
  // goes on from the stage it was in, does not fail for the target's silence since the step
  // began, and docks.
  const Loaded l = load(read(kExamples / "dock_mothership.json"));
  MissionRunner first(*l.check.mission, l.vehicle, options_for(l));
  double t_stage2 = -1;
  while (first.cycle()) {
    if (t_stage2 < 0 && first.snapshot().dock_stage >= 2) t_stage2 = first.time_s();
    if (t_stage2 >= 0 && first.time_s() > t_stage2 + 5.0) break;
  }
  ASSERT_GE(t_stage2, 0) << "the dock never reached its second stage";
  const int stage = first.snapshot().dock_stage;
  const RunnerState st = first.state(true);
  ASSERT_NE(task_state(st, "dock/guidance.dock"), nullptr);
  ASSERT_NE(task_state(st, "dock/track.target"), nullptr);  // the target's filter, too
  MissionRunner second(*l.check.mission, l.vehicle, options_for(l));
  second.restore(st);
  ASSERT_TRUE(second.cycle());  // the step's behaviour is re-created and guides on it
  EXPECT_EQ(second.snapshot().dock_stage, stage);
  while (second.cycle()) {
  }
  const RunReport r = second.report();
  for (const auto& e : second.log()) EXPECT_NE(e.name, "restore.task_state") << e.detail;
  int dock_failures = 0;
  for (const auto& e : second.log()) dock_failures += e.kind == "fired" && e.step == "dock" && e.name.find("fail") != std::string::npos;
  EXPECT_EQ(dock_failures, 0);
  EXPECT_EQ(r.outcome, "completed");
  ASSERT_TRUE(r.docked.has_value());
  EXPECT_TRUE(*r.docked);
}

}  // namespace
}  // namespace gannet::runtime
