// The primitives' behaviours in the closed loop (seeded, deterministic): dock and intercept
// built from tasks/ (DockingGuidance, InterceptGuidance, TargetTracker), the docking envelope
// sweep of the primitives issue, intercept's law ordering, and station keeping after the end.
// The full docking sweep: GANNET_DOCK_ENCOUNTERS=100 build/tests/primitives_loop_test
//   --gtest_also_run_disabled_tests --gtest_filter='DockInTheLoop.DISABLED_*'; to study one encounter, DBG=K
//   (DBG_EVERY=N cycles) prints its truth, DOCK_TASKS='{"guidance.dock": {...}}' overrides the
//   dock step's task parameters, GANNET_DOCK_ONLY=3,17 runs only those encounters,
//   GANNET_DOCK_ALL=1 prints every encounter's stage trace (failures always print theirs) and
//   GANNET_DOCK_NAV=ekf flies the current-estimating EKF whatever the vehicle file selects.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/math/random.hpp"
#include "gannet/missions/checker.hpp"
#include "../support/mission_fixture.hpp"
#include "gannet/runtime/simulated_target.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;

using test::kExamples;
using test::load;
using test::Loaded;
using test::options_for;
using test::read;

int encounters() {
  const char* n = std::getenv("GANNET_DOCK_ENCOUNTERS");
  return n != nullptr && std::atoi(n) > 0 ? std::atoi(n) : 12;
}

/// One encounter of the issue's envelope: a mothership straight or turning at up to 2°/s, at
/// 0–1.5 m/s and at most half the vehicle's top speed, 100–600 m away on any bearing, with up
/// to 0.3 m/s of current in any direction.
struct Encounter {
  double range_m, bearing_rad, heading_rad, speed_mps, turn_dps, current_mps, current_dir_rad;
  std::string side;
};

Encounter draw(std::uint64_t seed, double vehicle_max_mps) {
  math::Rng rng(seed, 0xd0c4u);
  Encounter e;
  e.range_m = rng.uniform(100.0, 600.0);
  e.bearing_rad = rng.uniform(-math::kPi, math::kPi);
  e.heading_rad = rng.uniform(0.0, math::kTwoPi);
  e.speed_mps = rng.uniform(0.0, std::min(1.5, 0.5 * vehicle_max_mps));
  e.turn_dps = rng.bernoulli(0.5) ? 0.0 : rng.uniform(-2.0, 2.0);
  e.current_mps = rng.uniform(0.0, 0.3);
  e.current_dir_rad = rng.uniform(0.0, math::kTwoPi);
  e.side = rng.bernoulli(0.5) ? "port" : "starboard";
  return e;
}

/// The encounter as a plan. With `as_contact` the mothership is a scripted vessel of the contact
/// picture (reported as AIS would, class A intervals) and the target is bound to it by name;
/// else the target is scripted and sensed by range and bearing (REFERENCE.md §3).
std::string dock_plan(const std::string& vehicle, const Encounter& e, bool as_contact = false) {
  json ship = {{"start", {{"n", e.range_m * std::cos(e.bearing_rad)}, {"e", e.range_m * std::sin(e.bearing_rad)}}},
               {"heading_deg", math::rad_to_deg(e.heading_rad)},
               {"speed_mps", e.speed_mps},
               {"turn_rate_dps", e.turn_dps}};
  json plan = {{"gannet_plan", 1},
               {"name", "dock-encounter"},
               {"vehicle", vehicle},
               {"steps", {{{"id", "dock"}, {"do", "dock"}, {"target", "mothership"}, {"side", e.side}, {"timeout_s", 1800}}}}};
  if (const char* t = std::getenv("DOCK_TASKS")) plan["steps"][0]["tasks"] = json::parse(t);  // experiments
  if (as_contact) {
    ship["name"] = "MOTHERSHIP";
    ship["length_m"] = 30;
    plan["contacts"] = json::array({ship});
    plan["targets"] = {{"mothership", {{"contact", "MOTHERSHIP"}}}};
  } else {
    plan["targets"] = {{"mothership", ship}};
  }
  return plan.dump();
}

/// One encounter's dock step seen from the truth: seconds in each stage, stage changes, the
/// closest approach to the platform and the relative speed there, the largest navigation error.
struct StageTrace {
  double in_stage_s[5] = {};
  int changes = 0, retries = 0, last_stage = 0;
  double last_t_s = 0, closest_m = 1e18, closest_rel_mps = 0, nav_err_max_m = 0, speed_max_mps = 0, final_d_m = 0, final_rel_mps = 0;
  void add(const LoopSnapshot& s, const math::Vec2& ship_pos, const math::Vec2& ship_vel) {
    // The snapshot carries the stage only on the cycles the behaviour runs (its own period).
    const int st = s.dock_stage == 0 ? last_stage : std::clamp(s.dock_stage, 1, 4);
    in_stage_s[st] += s.t_s - last_t_s;
    last_t_s = s.t_s;
    if (st != last_stage && last_stage != 0 && st != 0) {
      ++changes;
      if (st == 1) ++retries;
    }
    if (st != 0) last_stage = st;
    const double d = (ship_pos - s.true_pos).norm();
    // The relative velocity from the own true speed along the true heading is only a proxy
    // (crab angle); the report's contact speed is the exact one.
    const double rel = (ship_vel - s.speed_mps * math::Vec2(std::cos(s.true_heading_rad), std::sin(s.true_heading_rad))).norm();
    if (d < closest_m) closest_m = d, closest_rel_mps = rel;
    final_d_m = d, final_rel_mps = rel;
    nav_err_max_m = std::max(nav_err_max_m, (s.est_pos - s.true_pos).norm());
    speed_max_mps = std::max(speed_max_mps, s.speed_mps);
  }
  std::string summary() const {
    char b[400];
    std::snprintf(b, sizeof b,
                  "last stage %d; s1 %.0f s2 %.0f s3 %.0f s4 %.0f s; %d stage changes, %d retries; closest %.2f m (rel ~%.2f m/s); "
                  "end %.1f m (rel ~%.2f); nav err max %.2f m; speed max %.2f m/s",
                  last_stage, in_stage_s[1], in_stage_s[2], in_stage_s[3], in_stage_s[4], changes, retries, closest_m, closest_rel_mps,
                  final_d_m, final_rel_mps, nav_err_max_m, speed_max_mps);
    return b;
  }
};

struct SweepResult {
  int docked = 0, runs = 0;
  double worst_rel_speed = 0, worst_time_s = 0;
};

/// The issue's rate, at least 99 in 100: at most one failure per whole hundred encounters (so
/// none in a sweep of fewer than 100).
int required(int runs) { return runs - runs / 100; }

SweepResult sweep(const std::string& vehicle, int n, bool as_contact = false) {
  SweepResult out;
  const auto v = drivers::resolve_vehicle(vehicle);
  const char* only = std::getenv("GANNET_DOCK_ONLY");  // "3,17": just these encounters (study)
  for (int k = 0; k < n; ++k) {
    if (only != nullptr && ("," + std::string(only) + ",").find("," + std::to_string(k + 1) + ",") == std::string::npos) continue;
    const Encounter e = draw(static_cast<std::uint64_t>(k) + 1, v.vehicle->max_speed_mps());
    Loaded l = load(dock_plan(vehicle, e, as_contact));
    if (const char* nav = std::getenv("GANNET_DOCK_NAV"); nav && std::string(nav) == "ekf")  // experiments
      l.vehicle.navigation = drivers::NavigationKind::CurrentEkf;
    EXPECT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
    if (!l.check.verified()) continue;
    SimOptions o = options_for(l, static_cast<std::uint64_t>(k) + 1);
    o.current_ned_mps = math::current_velocity_ned(e.current_mps, e.current_dir_rad);
    MissionRunner runner(*l.check.mission, l.vehicle, o);
    const char* dbg = std::getenv("DBG");
    // What a failure is classified by (docs/validation.md): the time in each stage, the stage
    // changes, the closest true approach to the platform and the true relative speed there.
    const SimulatedTarget ship(l.check.plan->targets.begin()->second, 1);
    StageTrace trace;
    while (runner.cycle()) {
      const auto& s = runner.snapshot();
      math::Vec2 tp, tv;
      ship.truth(s.t_s, tp, tv);
      trace.add(s, tp, tv);  // for a contact only the stages mean anything
      if (dbg && !as_contact && std::atoi(dbg) == k + 1 && runner.cycles() % (std::getenv("DBG_EVERY") ? std::strtoull(std::getenv("DBG_EVERY"), nullptr, 10) : 500u) == 0) {
        std::printf("t %.0f stage %d own %.1f %.1f hdg %.0f spd %.2f thr %.0f %.0f | ship %.1f %.1f v %.2f %.2f | d %.1f navErr %.2f est hdg %.0f cmd %.0f\n", s.t_s, s.dock_stage,
                    s.true_pos.x(), s.true_pos.y(), math::rad_to_deg(s.true_heading_rad), s.speed_mps, s.cmd_port_n, s.cmd_stbd_n, tp.x(), tp.y(), tv.x(), tv.y(),
                    (tp - s.true_pos).norm(), (s.est_pos - s.true_pos).norm(), math::rad_to_deg(s.est_heading_rad), math::rad_to_deg(s.heading_cmd_rad));
      }
    }
    const RunReport r = runner.report();
    ++out.runs;
    const bool ok = r.outcome == "completed" && r.docked.value_or(false) && r.dock_rel_speed_mps &&
                    *r.dock_rel_speed_mps <= 0.2;
    if (ok) {
      ++out.docked;
      out.worst_rel_speed = std::max(out.worst_rel_speed, *r.dock_rel_speed_mps);
      out.worst_time_s = std::max(out.worst_time_s, r.sim_time_s);
    }
    if (!ok || std::getenv("GANNET_DOCK_ALL")) {
      std::printf("%s encounter %d: %s %s after %.0f s (range %.0f m bearing %.0f deg, ship %.2f m/s heading %.0f deg turning %.2f deg/s, "
                  "current %.2f m/s, %s)%s\n    %s\n",
                  vehicle.c_str(), k + 1, ok ? "DOCKED" : "FAILED", r.outcome.c_str(), r.sim_time_s, e.range_m, math::rad_to_deg(e.bearing_rad),
                  e.speed_mps, math::rad_to_deg(e.heading_rad), e.turn_dps, e.current_mps, e.side.c_str(),
                  r.dock_rel_speed_mps ? (" contact speed " + std::to_string(*r.dock_rel_speed_mps)).c_str() : "",
                  trace.summary().c_str());
    }
  }
  std::printf("%s%s: docked %d of %d encounters; worst contact speed %.3f m/s; slowest %.0f s\n", vehicle.c_str(),
              as_contact ? " (mothership as an AIS contact)" : "", out.docked, out.runs, out.worst_rel_speed, out.worst_time_s);
  return out;
}

// The issue's target: at least 99 of 100 encounters dock within the step's timeout with
// relative speed at contact <= 0.2 m/s, asserted as at most one failure per whole hundred
// (required(): none in the default 12). Measured over seeds 1-100 (docs/validation.md, "Docking
// envelope, cause by cause"): Morvarid 100, DELFIM 100, Otter 100, met; seeds 1-300: 300 of 300
// on each. The mothership as an AIS contact: Morvarid 75, DELFIM 78 of 100, NOT met. The 100-encounter sweeps stay disabled
// (about 5 s each; the scenario label runs the 12-encounter sample below); run them:
//   GANNET_DOCK_ENCOUNTERS=100 build/tests/primitives_loop_test --gtest_also_run_disabled_tests
//     --gtest_filter='DockInTheLoop.DISABLED_*'
TEST(DockInTheLoop, DISABLED_MorvaridDocksAcrossTheEnvelope) {
  const int n = encounters();
  const SweepResult r = sweep("morvarid", n);
  EXPECT_GE(r.docked, required(r.runs));
}

TEST(DockInTheLoop, DISABLED_MorvaridDocksWithAnAisMothershipAcrossTheEnvelope) {
  const SweepResult r = sweep("morvarid", encounters(), true);
  EXPECT_GE(r.docked, required(r.runs));
}

TEST(DockInTheLoop, DISABLED_DelfimDocksWithAnAisMothershipAcrossTheEnvelope) {
  const SweepResult r = sweep("delfim", encounters(), true);
  EXPECT_GE(r.docked, required(r.runs));
}

TEST(DockInTheLoop, DISABLED_DelfimDocksAcrossTheEnvelope) {
  const int n = encounters();
  const SweepResult r = sweep("delfim", n);
  EXPECT_GE(r.docked, required(r.runs));
}

TEST(DockInTheLoop, DISABLED_OtterDocksAcrossTheEnvelope) {
  const SweepResult r = sweep("otter", encounters());
  EXPECT_GE(r.docked, required(r.runs));
}

// A sample of the envelope in CI: the first 12 encounters, every one docks on both vehicles.
TEST(DockInTheLoop, MorvaridAndDelfimDockInASampleOfTheEnvelope) {
  constexpr int kSample = 12;
  for (const char* vehicle : {"morvarid", "delfim"}) {
    const SweepResult r = sweep(vehicle, kSample);
    EXPECT_EQ(r.docked, r.runs) << vehicle;
    EXPECT_LE(r.worst_rel_speed, 0.2) << vehicle;
  }
}

TEST(DockInTheLoop, ExamplePlanDocksOnTheTrackedTarget) {
  const Loaded l = load(read(kExamples / "dock_mothership.json"));
  ASSERT_TRUE(l.check.verified());
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "completed");
  ASSERT_TRUE(r.docked);
  EXPECT_TRUE(*r.docked);
  ASSERT_TRUE(r.dock_rel_speed_mps);
  EXPECT_LE(*r.dock_rel_speed_mps, 0.2);  // the issue's contact speed, measured on the truth
}

// REFERENCE.md §3: PN is the best interceptor (smallest miss), pursuit the worst. All three
// laws fly the example plan closed-loop; the miss distance is the true closest approach.
TEST(InterceptInTheLoop, ProportionalNavigationMissesLessThanPursuit) {
  std::map<std::string, double> miss;
  for (const char* law : {"pn", "pursuit", "lqr"}) {
    json plan = json::parse(read(kExamples / "intercept.json"));
    plan["steps"][0]["guidance"] = law;
    const Loaded l = load(plan.dump());
    ASSERT_TRUE(l.check.verified()) << law;
    MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
    const char* dbg = std::getenv("DBGI");
    while (runner.cycle())
      if (dbg && std::string(dbg) == law && runner.cycles() % 250 == 0) {
        const auto& s = runner.snapshot();
        SimulatedTarget st(l.check.plan->targets.begin()->second, 1);
        math::Vec2 tp, tv;
        st.truth(s.t_s, tp, tv);
        std::printf("t %.0f %s own %.1f %.1f hdg %.0f spd %.2f | d %.1f\n", s.t_s, s.step.c_str(), s.true_pos.x(), s.true_pos.y(),
                    math::rad_to_deg(s.true_heading_rad), s.speed_mps, (tp - s.true_pos).norm());
      }
    const RunReport r = runner.report();
    EXPECT_EQ(r.outcome, "completed") << law;
    ASSERT_TRUE(r.miss_distance_m) << law;
    miss[law] = *r.miss_distance_m;
    std::printf("intercept %s: miss %.2f m after %.0f s\n", law, *r.miss_distance_m, r.sim_time_s);
  }
  // The truth is sampled every control period (20 ms at ~2 m/s closing: 4 cm apart): equal
  // within that is a tie, which the ordering allows.
  EXPECT_LE(miss["pn"], miss["pursuit"] + 0.05);
  EXPECT_LT(miss["pn"], 5.0);  // inside a boat length of the drifter
}

/// The intercept example flown by `law` on `vehicle` against a vessel at `speed_mps` heading
/// `heading_deg`, in a 0.3 m/s current towards 120°, standing by at the origin afterwards;
/// `timeout_s` replaces the intercept step's (0: the example's).
RunReport intercept_in_a_current(const char* law, const char* vehicle, double speed_mps, double heading_deg,
                                 double timeout_s = 0) {
  json plan = json::parse(read(kExamples / "intercept.json"));
  plan["vehicle"] = vehicle;
  plan["steps"][0]["guidance"] = law;
  if (timeout_s > 0) plan["steps"][0]["timeout_s"] = timeout_s;
  plan["targets"]["drifter"]["speed_mps"] = speed_mps;
  plan["targets"]["drifter"]["heading_deg"] = heading_deg;
  plan["steps"][1]["at"] = {{"n", 0}, {"e", 0}};
  const Loaded l = load(plan.dump());
  EXPECT_TRUE(l.check.verified()) << law << " " << vehicle;
  SimOptions o = options_for(l);
  o.current_ned_mps = math::current_velocity_ned(0.3, math::deg_to_rad(120));
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  return runner.run();
}

// Every law catches a drifter and a 1 m/s vessel on every vehicle, in a 0.3 m/s current. The
// laws are kinematic (their vehicle's input is a turn rate): they steer a reference course
// the hull follows (target_behaviours.cpp, CourseReference). Before, closing pursuit's 3 /s
// and the LQR's loop through Morvarid's heading lag chattered its heading ±25–100° at full
// moment: both timed out on both targets (miss 20–470 m). Measured now: every run completed,
// miss at most 3.9 m (DELFIM, pursuit, the 1 m/s vessel). A 1.5 m/s vessel: below.
TEST(InterceptInTheLoop, EveryLawCatchesOnEveryVehicleInACurrent) {
  for (const char* law : {"pn", "pursuit", "lqr"})
    for (const auto& [speed, heading] : {std::pair{0.3, 45.0}, std::pair{1.0, 200.0}})
      for (const char* vehicle : {"morvarid", "delfim", "otter"}) {
        const RunReport r = intercept_in_a_current(law, vehicle, speed, heading);
        const std::string what = std::string(law) + ", " + vehicle + ", target " + std::to_string(speed) + " m/s";
        EXPECT_EQ(r.outcome, "completed") << what;
        ASSERT_TRUE(r.miss_distance_m) << what;
        EXPECT_LE(*r.miss_distance_m, 5.0) << what;
      }
}

// A 1.5 m/s vessel heading 300°, into the 0.3 m/s current towards 120°: catchable by all three
// (intercepting at 80 % of the top speed, 3.0 / 2.1 / 2.5 m/s through the water). With the
// thesis's LQR weights (Q 500) the LQR lost her on Morvarid and DELFIM, 406 and 304 m behind at
// the 900 s timeout: its turn demand, saturated at these ranges, chattered on the bearing noise,
// walked the reference course to its 0.8 rad limit, and the turn limit held DELFIM to 0.95 m/s
// over the ground. With q = ω⁴ (ω the heading loop's reference bandwidth, primitive.cpp) it
// catches her on all three: Morvarid in 233 s, the Otter 376 s, DELFIM 870 s (closing at
// 0.26 m/s in her wake: the step's timeout is 1,200 s here, against the example's 900 s).
TEST(InterceptInTheLoop, LqrCatchesAFastVesselOnEveryVehicleInACurrent) {
  for (const char* vehicle : {"morvarid", "delfim", "otter"}) {
    const RunReport r = intercept_in_a_current("lqr", vehicle, 1.5, 300.0, 1200.0);
    EXPECT_EQ(r.outcome, "completed") << vehicle;
    ASSERT_TRUE(r.miss_distance_m) << vehicle;
    EXPECT_LE(*r.miss_distance_m, 5.0) << vehicle;
    std::printf("lqr, 1.5 m/s vessel, %s: miss %.2f m, caught after %.0f s\n", vehicle, *r.miss_distance_m,
                r.steps[0].t_end - r.steps[0].t_start);
  }
}

TEST(InterceptInTheLoop, PlanCheckerRejectsAnOutOfRangeTaskParameter) {
  json plan = json::parse(read(kExamples / "intercept.json"));
  plan["steps"][0]["tasks"] = {{"guidance.intercept", {{"pn_gain", 1000.0}}}};
  const Loaded l = load(plan.dump());
  ASSERT_FALSE(l.check.valid());
  ASSERT_FALSE(l.check.errors.empty());
  EXPECT_EQ(l.check.errors[0].code, "param.range");
  EXPECT_EQ(l.check.errors[0].pointer, "/steps/0/tasks/guidance.intercept/pn_gain");
}

TEST(InterceptInTheLoop, PlanCheckerRejectsATaskTheStepDoesNotRun) {
  json plan = json::parse(read(kExamples / "intercept.json"));
  plan["steps"][0]["tasks"] = {{"guidance.dock", {{"astern_m", 5.0}}}};
  const Loaded l = load(plan.dump());
  ASSERT_FALSE(l.check.valid());
  EXPECT_EQ(l.check.errors[0].code, "step.unknown_task");
  EXPECT_EQ(l.check.errors[0].pointer, "/steps/0/tasks/guidance.dock");
}

/// Runs `plan` on each vehicle in a 0.3 m/s current towards eight directions (20°, 65°, …
/// 335°) and hands each report to `check` with a label naming the run.
template <class Check>
void across_vehicles_and_currents(const Loaded& plan, Check check) {
  for (const char* vehicle : {"morvarid", "delfim", "otter"}) {
    const drivers::VehicleDefinition v = drivers::resolve_vehicle(vehicle).vehicle.value();
    for (int towards_deg = 20; towards_deg < 360; towards_deg += 45) {
      SimOptions o = options_for(plan);
      o.current_ned_mps = math::current_velocity_ned(0.3, math::deg_to_rad(towards_deg));
      MissionRunner runner(*plan.check.mission, v, o);
      check(runner.run(), std::string(vehicle) + ", current towards " + std::to_string(towards_deg) + "°");
    }
  }
}

// A corner approached against a current stronger than the corner's speed is still reached:
// the capture law's limits are on the speed over the ground (tasks/path_follower.cpp). Before,
// the harbour survey in 0.3 m/s towards 200° held every vehicle 0.7 m short of the return
// route's first corner (123°, corner speed 0.15 m/s through the water) until the step timed
// out and the mission aborted. Every vehicle, the current from eight directions: every step
// done.
TEST(PathInTheLoop, EveryCornerIsReachedInAThirdOfAMetrePerSecondCurrentFromAnyDirection) {
  const Loaded survey = load(read(kExamples / "harbour_survey.json"));
  ASSERT_TRUE(survey.check.verified());
  across_vehicles_and_currents(survey, [](const RunReport& r, const std::string& what) {
    EXPECT_EQ(r.outcome, "completed") << what;
    for (const auto& s : r.steps) EXPECT_EQ(s.state, StepState::Done) << what << ", step " << s.id;
  });
}

// Serret–Frenet (REFERENCE.md §1.2) on a tight survey (10 m lines, U-turns of 5 m radius) in a
// 0.3 m/s current from eight directions, on each vehicle: the crab angle comes from the
// current triangle of the course asked (tasks/serret_frenet_guidance.cpp). Before, measured as
// χ − ψ while the hull turned slowly in the current, it moved the heading setpoint with the
// heading: DELFIM towards 250° spun and drifted 1.2 km off; the Otter towards 190° held a
// heading away from the path until the run's time limit. Measured now: every run completed,
// the survey's cross-track RMS at most 1.27 m and its max 5.9 m (DELFIM towards 200°).
TEST(PathInTheLoop, SerretFrenetSurveyHoldsItsLinesInAThirdOfAMetrePerSecondCurrentFromAnyDirection) {
  const Loaded plan = load(R"({"gannet_plan": 1, "name": "sf-survey", "vehicle": "delfim", "steps": [
    {"id": "transit", "do": "goto", "to": {"n": -90, "e": -60}, "speed_mps": 1.0},
    {"id": "survey", "do": "survey_grid", "speed_mps": 1.0, "spacing_m": 10, "guidance": "serret_frenet",
     "area": [{"n": -100, "e": -100}, {"n": -100, "e": 0}, {"n": -50, "e": -20}, {"n": -20, "e": -110}]}]})");
  ASSERT_TRUE(plan.check.verified());
  across_vehicles_and_currents(plan, [](const RunReport& r, const std::string& what) {
    EXPECT_EQ(r.outcome, "completed") << what;
    ASSERT_EQ(r.steps.size(), 2u) << what;
    EXPECT_LE(r.steps[1].cross_track_rms_m, 1.5) << what;
    EXPECT_LE(r.steps[1].cross_track_max_m, 7.0) << what;
  });
}

/// Runs `plan` (a 1.5 m/s goto north) on each vehicle in still water and in a 0.3 m/s current
/// towards 0 / 90 / 180 / 270°, with 600 s of hold after the end and `events` scripted, and
/// hands each report and runner to `check` with the vehicle's name and a label naming the run.
template <class Check>
void hold_after_end(const std::string& plan, const std::vector<std::pair<double, std::string>>& events, Check check) {
  const Loaded l = load(plan);
  ASSERT_TRUE(l.check.verified());
  for (const std::string vehicle : {"morvarid", "otter", "delfim"})
    for (int towards_deg : {-1, 0, 90, 180, 270}) {  // -1: still water
      SimOptions o = options_for(l);
      if (towards_deg >= 0) o.current_ned_mps = math::current_velocity_ned(0.3, math::deg_to_rad(towards_deg));
      o.after_s = 600;
      o.scripted_events = events;
      MissionRunner runner(*l.check.mission, drivers::resolve_vehicle(vehicle).vehicle.value(), o);
      const RunReport r = runner.run();
      const std::string what = vehicle + ", current towards " + std::to_string(towards_deg);
      ASSERT_TRUE(r.hold_after_max_m) << what;
      EXPECT_NEAR(r.sim_time_s - runner.end_time_s(), 600.0, 0.05) << what;
      EXPECT_TRUE(runner.holding()) << what;
      std::printf("hold after the end: %s: %.2f m (goto %.1f s)\n", what.c_str(), *r.hold_after_max_m,
                  r.steps[0].t_end - r.steps[0].t_start);
      check(r, vehicle, what, o.hold_radius_m);
    }
}

// After completed the vehicle keeps station where it ended, in still water and a 0.3 m/s
// current from four sides of its last leg, for the --after time: it stays inside the hold's 5 m
// watch circle of the end position (issue 12 item 5). The goto ends the mission, so it slows to
// come to rest at its end (the path followers' stop_decel_mps2, half the astern thrust over the
// surge mass) instead of arriving at 1.5 m/s. Before, braking from cruise in the hold, DELFIM
// (56 N astern per thruster) went 5.4 m in still water and 7.6 m with the current astern,
// Morvarid 2.3–4.4 m, the Otter 1.7–4.2 m. Measured now (docs/validation.md, Primitives in the
// loop): DELFIM 1.1–3.6 m, Morvarid 2.3–3.2 m, the Otter 1.7–2.8 m; the goto lasts at most 1.5 s
// longer (DELFIM).
TEST(HoldAfterEnd, KeepsStationInCurrentAfterCompletion) {
  hold_after_end(R"({"gannet_plan": 1, "name": "short", "vehicle": "morvarid",
    "steps": [{"id": "go", "do": "goto", "to": {"n": 100, "e": 0}, "speed_mps": 1.5}]})",
                 {}, [](const RunReport& r, const std::string&, const std::string& what, double radius_m) {
                   EXPECT_EQ(r.outcome, "completed") << what;
                   EXPECT_LE(*r.hold_after_max_m, radius_m) << what;
                   EXPECT_GT(*r.hold_after_max_m, 0.0) << what;
                 });
}

// An abort cannot be anticipated: the vehicle is at cruise speed when it comes, and the hold's
// braking run from there is unavoidable. Measured (docs/validation.md), abort at 40 s of a
// 1.5 m/s goto: within the watch circle on Morvarid and the Otter (at most 4.5 and 4.2 m, the
// current astern); DELFIM, which cannot stop from 1.5 m/s within it, 7.4 m with the current
// astern, is held to twice the radius (the station moves to where it came to rest).
TEST(HoldAfterEnd, AbortAtCruiseSpeedBrakesThenKeepsStation) {
  hold_after_end(R"({"gannet_plan": 1, "name": "short", "vehicle": "morvarid",
    "steps": [{"id": "go", "do": "goto", "to": {"n": 300, "e": 0}, "speed_mps": 1.5}]})",
                 {{40.0, "abort"}}, [](const RunReport& r, const std::string& vehicle, const std::string& what, double radius_m) {
                   EXPECT_EQ(r.outcome, "aborted") << what;
                   EXPECT_LE(*r.hold_after_max_m, (vehicle == "delfim" ? 2.0 : 1.0) * radius_m) << what;
                 });
}

TEST(HoldAfterEnd, ReleasedVehicleStopsThrusters) {
  const std::string text = R"({"gannet_plan": 1, "name": "short", "vehicle": "morvarid",
    "steps": [{"id": "go", "do": "goto", "to": {"n": 60, "e": 0}, "speed_mps": 1.5}]})";
  const Loaded l = load(text);
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l));
  (void)runner.run();
  for (int i = 0; i < 500; ++i) runner.hold_cycle();
  runner.release();
  EXPECT_FALSE(runner.holding());
  for (int i = 0; i < 50; ++i) runner.hold_cycle();
  EXPECT_DOUBLE_EQ(runner.snapshot().cmd_port_n, 0.0);
  EXPECT_DOUBLE_EQ(runner.snapshot().cmd_stbd_n, 0.0);
  EXPECT_FALSE(runner.snapshot().holding);
  EXPECT_EQ(runner.log().back().kind, "operator");
  EXPECT_EQ(runner.log().back().name, "release");
}

// wait keeps station where it began; with "drift": true it drifts with the current. The wait
// follows a transit, as in a mission: the navigation filter's current estimate has settled
// (from a cold start at rest the first 40 s drift up to 13 m before it has: docs/runtime.md).
TEST(WaitStep, KeepsStationUnlessItDrifts) {
  for (const bool drift : {false, true}) {
    json plan = {{"gannet_plan", 1}, {"name", "wait"}, {"vehicle", "morvarid"},
                 {"steps", {{{"id", "go"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 200}}}, {"speed_mps", 1.5}},
                            {{"id", "w"}, {"do", "wait"}, {"duration_s", 600}, {"drift", drift}}}}};
    const Loaded l = load(plan.dump());
    ASSERT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
    SimOptions o = options_for(l);
    o.current_ned_mps = math::current_velocity_ned(0.3, 0.0);
    MissionRunner runner(*l.check.mission, l.vehicle, o);
    double worst = 0;
    std::optional<math::Vec2> began;
    while (runner.cycle()) {
      if (runner.steps()[1].state != StepState::Running) continue;
      if (!began) began = runner.snapshot().true_pos;
      worst = std::max(worst, (runner.snapshot().true_pos - *began).norm());
    }
    ASSERT_TRUE(began);
    if (drift) EXPECT_GT(worst, 100.0);  // 0.3 m/s for 10 minutes: ~180 m
    else EXPECT_LE(worst, 1.5 * 5.0);    // the wait's 5 m watch circle, with the coast from 1.5 m/s
    std::printf("wait%s: %.1f m from where it began at most\n", drift ? " (drift)" : "", worst);
  }
}

// The simulator's own limit never cuts a step short of its timeout; a run that ends on the
// limit says so in its log.
TEST(TimeLimit, NeverCutsAStepShortOfItsTimeoutAndSaysWhy) {
  const std::string text = R"({"gannet_plan": 1, "name": "slow", "vehicle": "morvarid",
    "steps": [{"id": "hold", "do": "hold_heading", "heading_deg": 0, "speed_mps": 0.5, "duration_s": 3000, "timeout_s": 2500}]})";
  const Loaded l = load(text);
  ASSERT_TRUE(l.check.verified());
  SimOptions o = options_for(l);
  o.time_limit_s = 0;  // the default: from the plan's estimate and its timeouts
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  const RunReport r = runner.run();
  EXPECT_EQ(r.outcome, "aborted");  // the step's timeout fails it; on_fail abort
  EXPECT_GE(r.sim_time_s, 2500.0);
  EXPECT_FALSE(r.time_limited);
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_EQ(r.steps[0].state, StepState::Failed);

  SimOptions cut = options_for(l);
  cut.time_limit_s = 100;  // an explicit limit below the timeout: cut, and logged
  MissionRunner limited(*l.check.mission, l.vehicle, cut);
  const RunReport lr = limited.run();
  EXPECT_EQ(lr.outcome, "failed");
  EXPECT_TRUE(lr.time_limited);
  EXPECT_NEAR(lr.sim_time_s - lr.start_wait_s, 100.0, 0.05);  // the limit counts from the start (the gate's wait)
  const LogEntry& last = limited.log().back();
  EXPECT_EQ(last.kind, "alarm");
  EXPECT_EQ(last.name, "mission.time_limit");
  EXPECT_EQ(last.step, "hold");
  EXPECT_NE(last.detail.find("time limit of 100 s"), std::string::npos) << last.detail;
}

}  // namespace
}  // namespace gannet::runtime
