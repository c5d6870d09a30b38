// COLREGs encounters in the closed loop (seeded, simulated clock): the plan's scripted vessels
// reach the contact task as AIS would (class A intervals, position noise), the own ship flies a
// line east and meets each situation of rules 13–17. The oracle is Woerner et al.'s: the
// safety distance kept; head-on and give-way alter to starboard early and visibly (≥ 15°);
// the stand-on vessel keeps its course until the rule lets it act.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "../support/mission_fixture.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;
using test::load;
using test::Loaded;
using test::options_for;

constexpr double kSpeed = 1.2;  // own ship, m/s, east along n = 0

struct Flight {
  RunReport report;
  std::vector<math::Vec2> track;  ///< true, 1 Hz
  std::vector<TraceSample> trace;
  double safety_m = 0;
};

json line_with(const json& vessels, double length_e = 900) {
  // One vessel braced in is the object itself (nlohmann's initialiser lists), not an array.
  const json contacts = vessels.is_object() ? json::array({vessels}) : vessels;
  return {{"gannet_plan", 1},
          {"name", "colregs"},
          {"vehicle", "morvarid"},
          {"contacts", contacts},
          {"steps",
           {{{"id", "east"},
             {"do", "follow_path"},
             {"path", {{{"n", 0}, {"e", 0}}, {{"n", 0}, {"e", length_e}}}},
             {"speed_mps", kSpeed},
             {"timeout_s", 3000}}}}};
}

json vessel(const std::string& name, double n, double e, double heading_deg, double speed, double turn_dps = 0, double length = 20) {
  json v = {{"name", name}, {"start", {{"n", n}, {"e", e}}}, {"heading_deg", heading_deg}, {"speed_mps", speed}, {"length_m", length}};
  if (turn_dps != 0) v["turn_rate_dps"] = turn_dps;
  return v;
}

Flight fly(const json& plan, std::uint64_t seed) {
  const Loaded l = load(plan.dump());
  EXPECT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  Flight f;
  if (!l.check.verified()) return f;
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, seed));
  f.report = runner.run();
  f.track = runner.true_track();
  f.trace = runner.trace();
  f.safety_m = missions::kDefaultSafetyLengths * l.vehicle.length_m;
  return f;
}

const EncounterReport* encounter(const Flight& f, const std::string& contact) {
  for (const auto& e : f.report.encounters)
    if (e.contact == contact) return &e;
  return nullptr;
}

void print(const Flight& f, const std::string& what) {
  for (const auto& e : f.report.encounters)
    std::printf("[%s] %s %s action %+.0f deg at t %.0f s (tcpa %.0f s, range %.0f m), cpa %.1f m at %.0f s, rule_ok %d\n",
                what.c_str(), e.contact.c_str(), e.situation.c_str(), e.first_action_deg.value_or(0), e.t_action_s,
                e.tcpa_at_action_s, e.range_at_action_m, e.cpa_m.value_or(-1), e.t_cpa_s.value_or(-1), e.rule_ok);
}

/// Largest |true heading − 90°| before mission time t.
double heading_excursion_before(const Flight& f, double t_s, double from_s = 60) {
  double worst = 0;
  for (const auto& s : f.trace)
    if (s.t_s >= from_s && s.t_s < t_s) worst = std::max(worst, std::abs(math::rad_to_deg(math::angle_difference(s.true_heading_rad, math::kPi / 2))));
  return worst;
}

void expect_gives_way(const Flight& f, const std::string& name, const std::string& situation) {
  ASSERT_EQ(f.report.outcome, "completed");
  const EncounterReport* e = encounter(f, name);
  ASSERT_NE(e, nullptr) << "no encounter with " << name;
  EXPECT_EQ(e->situation, situation);
  ASSERT_TRUE(e->first_action_deg.has_value());
  EXPECT_GE(*e->first_action_deg, 15.0);          // to starboard, visibly
  EXPECT_GT(e->tcpa_at_action_s, 60.0);           // early: before the stand-on vessel may act
  ASSERT_TRUE(e->cpa_m.has_value());
  EXPECT_GE(*e->cpa_m, f.safety_m);
  EXPECT_TRUE(e->rule_ok);
  ASSERT_TRUE(f.report.min_contact_distance_m.has_value());
  EXPECT_GE(*f.report.min_contact_distance_m, f.safety_m);
  // Back on the line at the end.
  ASSERT_FALSE(f.track.empty());
  EXPECT_LT(std::abs(f.track.back().x()), 5.0);
}

TEST(ColregsInTheLoop, HeadOnAltersToStarboardEarly) {
  for (const double offset : {0.0, 8.0, -8.0})
    for (const double speed : {1.5, 3.0})
      for (std::uint64_t seed = 1; seed <= 2; ++seed) {
        const Flight f = fly(line_with({vessel("ferry", offset, 900, 270, speed)}), seed);
        print(f, "head-on");
        expect_gives_way(f, "ferry", "head_on");
      }
}

TEST(ColregsInTheLoop, CrossingFromStarboardGivesWayToStarboard) {
  // On a collision course: the contact reaches our line where we do.
  for (const double speed : {1.5, 2.5})
    for (const double meet_e : {300.0, 450.0})
      for (std::uint64_t seed = 1; seed <= 2; ++seed) {
        const double t = meet_e / kSpeed;
        const Flight f = fly(line_with({vessel("tug", -speed * t, meet_e, 0, speed)}), seed);
        print(f, "give-way");
        expect_gives_way(f, "tug", "crossing_give_way");
      }
}

TEST(ColregsInTheLoop, CrossingFromPortStandsOnUntilTheRuleLetsItAct) {
  for (const double speed : {1.5, 2.5})
    for (std::uint64_t seed = 1; seed <= 2; ++seed) {
      const double meet_e = 400, t = meet_e / kSpeed;
      const Flight f = fly(line_with({vessel("trawler", speed * t, meet_e, 180, speed)}), seed);
      print(f, "stand-on");
      ASSERT_EQ(f.report.outcome, "completed");
      const EncounterReport* e = encounter(f, "trawler");
      ASSERT_NE(e, nullptr);
      EXPECT_EQ(e->situation, "crossing_stand_on");
      // The scripted vessel does not give way, so the own ship must act in the end (rule
      // 17(b)), but only once the CPA is still short this close, and not to port (17(c)).
      ASSERT_TRUE(e->first_action_deg.has_value());
      EXPECT_GT(*e->first_action_deg, 0.0);
      EXPECT_LE(e->tcpa_at_action_s, 61.0);
      // Course kept until then (within the path follower's own wander).
      EXPECT_LT(heading_excursion_before(f, e->t_action_s), 6.0);
      ASSERT_TRUE(e->cpa_m.has_value());
      EXPECT_GE(*e->cpa_m, f.safety_m);
      EXPECT_TRUE(e->rule_ok);
    }
}

TEST(ColregsInTheLoop, OvertakingKeepsClear) {
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const Flight f = fly(line_with({vessel("barge", 0, 150, 90, 0.5, 0, 30)}), seed);
    print(f, "overtaking");
    ASSERT_EQ(f.report.outcome, "completed");
    const EncounterReport* e = encounter(f, "barge");
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->situation, "overtaking");
    ASSERT_TRUE(e->first_action_deg.has_value());
    EXPECT_GE(std::abs(*e->first_action_deg), 15.0);
    EXPECT_GE(e->cpa_m.value_or(0), f.safety_m);
    EXPECT_TRUE(e->rule_ok);
  }
}

TEST(ColregsInTheLoop, OvertakenStandsOnThenActsWhenTheOvertakingVesselDoesNot) {
  // A faster vessel comes up astern on our line and does not keep clear (rule 13 is its duty).
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const Flight f = fly(line_with({vessel("launch", 0, -150, 90, 2.5)}), seed);
    print(f, "overtaken");
    ASSERT_EQ(f.report.outcome, "completed");
    const EncounterReport* e = encounter(f, "launch");
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->situation, "overtaken");
    ASSERT_TRUE(e->first_action_deg.has_value());
    EXPECT_GE(std::abs(*e->first_action_deg), 15.0);  // dead astern: either side is away from it
    EXPECT_LE(e->tcpa_at_action_s, 61.0);
    EXPECT_GE(e->cpa_m.value_or(0), f.safety_m);
    EXPECT_TRUE(e->rule_ok);
  }
}

// Overtaken by a vessel converging from the starboard quarter (course 66°, 2.2 m/s, on a
// collision course with our line 20° off it; drawn at random, docs/validation.md "Random
// encounters"): the way away from it is to port. Rule 17(c)'s "not to port" is for crossings;
// when the overtaken ship could turn only to starboard it turned into the vessel (CPA -0.3 m:
// contact) and three more of 60 random encounters collided or came within 9 m.
TEST(ColregsInTheLoop, OvertakenByAVesselOnTheStarboardQuarterTurnsAwayToPort) {
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const Flight f = fly(line_with({vessel("speedboat", -235.0, -218.6, 66.1, 2.23)}), seed);
    print(f, "overtaken, starboard quarter");
    ASSERT_EQ(f.report.outcome, "completed");
    const EncounterReport* e = encounter(f, "speedboat");
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->situation, "overtaken");
    ASSERT_TRUE(e->first_action_deg.has_value());
    EXPECT_LE(*e->first_action_deg, -15.0);
    EXPECT_LE(e->tcpa_at_action_s, 61.0);
    EXPECT_GE(e->cpa_m.value_or(0), f.safety_m);
    EXPECT_TRUE(e->rule_ok);
  }
}

TEST(ColregsInTheLoop, HeadOnAndCrossingAtOnceKeepTheSafetyDistanceFromBoth) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const double meet_e = 400, t = meet_e / kSpeed;
    const Flight f = fly(line_with({vessel("ferry", 0, 1000, 270, 2.0), vessel("tug", -2.0 * t, meet_e, 0, 2.0),
                                    vessel("trawler", 600, 700, 180, 1.0)}),
                         seed);
    print(f, "multi");
    ASSERT_EQ(f.report.outcome, "completed");
    ASSERT_TRUE(f.report.min_contact_distance_m.has_value());
    EXPECT_GE(*f.report.min_contact_distance_m, f.safety_m);
    for (const auto& e : f.report.encounters) EXPECT_TRUE(e.rule_ok) << e.contact << " " << e.situation;
    ASSERT_NE(encounter(f, "ferry"), nullptr);
    // The tug is an encounter unless the action for the ferry (both to starboard) has already
    // opened its CPA: then it must have passed well clear. Which comes first depends on how
    // soon own ship is on its line (it starts at rest facing north).
    double tug_closest = 1e18;
    for (std::size_t k = 0; k < f.track.size(); ++k) {
      const math::Vec2 tug{-2.0 * t + 2.0 * static_cast<double>(k), meet_e};  // 1 Hz track, tug north at 2 m/s
      tug_closest = std::min(tug_closest, (f.track[k] - tug).norm());
    }
    std::cout << "[multi] tug closest " << tug_closest << " m (safety " << f.safety_m << " m)\n";
    if (encounter(f, "tug") == nullptr) {
      EXPECT_GE(tug_closest, 3.0 * f.safety_m) << "seed " << seed;
    }
  }
}

TEST(ColregsInTheLoop, AContactThatTurnsIntoUsIsAvoided) {
  // Heading west 80 m to starboard of our line, passing clear at first (a CPA of 80 m is not
  // an encounter); it turns to starboard at 0.04°/s, towards our line, and would meet us on it.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Flight f = fly(line_with({vessel("rogue", -80, 1100, 270, 2.0, 0.04)}, 1300), seed);
    print(f, "turner");
    ASSERT_EQ(f.report.outcome, "completed");
    ASSERT_TRUE(f.report.min_contact_distance_m.has_value());
    EXPECT_GE(*f.report.min_contact_distance_m, f.safety_m);
    ASSERT_EQ(f.report.encounters.size(), 1u);
    // Clear on its first reports: the encounter began only once its turn closed the CPA.
    EXPECT_GT(f.report.encounters[0].t_action_s, 30.0);
    EXPECT_GE(f.report.encounters[0].first_action_deg.value_or(0), 15.0);
  }
}

TEST(ColregsInTheLoop, NothingChangesWithoutContacts) {
  const Flight with = fly(line_with({vessel("far", 3000, 3000, 0, 1.0)}), 1);
  const Flight without = fly(line_with(json::array()), 1);
  ASSERT_EQ(with.report.outcome, "completed");
  EXPECT_TRUE(with.report.encounters.empty());
  EXPECT_EQ(with.report.cross_track_rms_m, without.report.cross_track_rms_m);
  EXPECT_EQ(with.report.track_length_m, without.report.track_length_m);
}

}  // namespace
}  // namespace gannet::runtime
