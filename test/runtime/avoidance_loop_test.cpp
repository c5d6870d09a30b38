// Collision avoidance in the closed loop (seeded, deterministic): the plan's static and moving
// obstacles against the path ahead, the safety distance kept, the path rejoined, and nothing
// changed when nothing is near.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "../support/mission_fixture.hpp"

namespace gannet::runtime {
namespace {

using nlohmann::json;
using test::kExamples;
using test::load;
using test::Loaded;
using test::options_for;
using test::read;

struct Flight {
  RunReport report;
  int detours = 0;             ///< avoid.detour entries in the log
  double final_cross_m = 1e9;  ///< |cross-track| of the last true track point from the final leg
};

/// Runs `plan` (a JSON object) with `seed`; the final leg is `a`→`b` (n, e) for the rejoin check.
Flight fly(const json& plan, std::uint64_t seed, std::array<double, 4> final_leg = {0, 0, 0, 0}) {
  const Loaded l = load(plan.dump());
  EXPECT_TRUE(l.check.verified()) << (l.check.errors.empty() ? "" : l.check.errors[0].to_string());
  if (!l.check.verified()) return {};
  MissionRunner runner(*l.check.mission, l.vehicle, options_for(l, seed));
  Flight out;
  out.report = runner.run();
  for (const auto& e : runner.log()) out.detours += e.kind == "note" && e.name == "avoid.detour";
  if (!runner.true_track().empty() && final_leg != std::array<double, 4>{0, 0, 0, 0}) {
    const math::Vec2 a(final_leg[0], final_leg[1]), b(final_leg[2], final_leg[3]), p = runner.true_track().back();
    const math::Vec2 ab = (b - a).normalized(), ap = p - a;
    out.final_cross_m = std::abs(ab.x() * ap.y() - ab.y() * ap.x());
  }
  return out;
}

double safety_of(const std::string& vehicle) {
  return missions::kDefaultSafetyLengths * drivers::resolve_vehicle(vehicle).vehicle->length_m;
}

json line_through(const std::string& vehicle, const json& obstacles) {
  return {{"gannet_plan", 1},
          {"name", "line"},
          {"vehicle", vehicle},
          {"obstacles", obstacles},
          {"steps",
           {{{"id", "east"},
             {"do", "follow_path"},
             {"path", {{{"n", 0}, {"e", 0}}, {{"n", 0}, {"e", 500}}, {{"n", 0}, {"e", 700}}}},
             {"speed_mps", 1.2},
             {"timeout_s", 1800}}}}};
}

// A charted obstacle dead on the line, and one a little off it on either side: the vehicle
// goes round on the open side, keeps the safety distance and is back on the line at the end.
TEST(AvoidanceInTheLoop, StaticObstacleOnTheLineIsPassedAtTheSafetyDistance) {
  for (const std::string vehicle : {"morvarid", "delfim", "otter"}) {
    const double safety = safety_of(vehicle);
    double closest = 1e9;
    for (const double offset : {0.0, 12.0, -20.0}) {
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const Flight r = fly(line_through(vehicle, {{{"center", {{"n", offset}, {"e", 250}}}, {"radius_m", 30}}}), seed,
                          {0, 500, 0, 700});
        SCOPED_TRACE(vehicle + " offset " + std::to_string(offset) + " seed " + std::to_string(seed));
        EXPECT_EQ(r.report.outcome, "completed");
        ASSERT_TRUE(r.report.min_obstacle_distance_m.has_value());
        EXPECT_GE(*r.report.min_obstacle_distance_m, safety);
        EXPECT_GE(r.detours, 1);
        EXPECT_LT(r.final_cross_m, 3.0);  // rejoined the path
        closest = std::min(closest, r.report.min_obstacle_distance_m.value_or(1e9));
      }
    }
    std::printf("%s: closest pass %.1f m from the edge (safety distance %.1f m)\n", vehicle.c_str(), closest, safety);
  }
}

// The plan's own safety distance is the one kept.
TEST(AvoidanceInTheLoop, ThePlansSafetyDistanceIsKept) {
  json plan = line_through("morvarid", {{{"center", {{"n", 0}, {"e", 250}}}, {"radius_m", 20}}});
  plan["limits"] = {{"safety_distance_m", 30}};
  const Flight r = fly(plan, 1);
  EXPECT_EQ(r.report.outcome, "completed");
  EXPECT_GE(r.report.min_obstacle_distance_m.value_or(0), 30.0);
  EXPECT_LT(r.report.min_obstacle_distance_m.value_or(1e9), 45.0);  // a detour, not a flight
}

// The path ahead is tested, not the heading ray: an obstacle straight ahead of a leg, beyond
// the corner where the path turns away, is no reason to leave the path; one beyond a corner
// where the path turns into it is avoided before the turn is finished.
TEST(AvoidanceInTheLoop, ThePathAheadDecidesNotTheHeadingRay) {
  auto corner = [](double obstacle_n) {
    return json{{"gannet_plan", 1},
                {"name", "corner"},
                {"vehicle", "morvarid"},
                {"obstacles", {{{"center", {{"n", obstacle_n}, {"e", 420}}}, {"radius_m", 25}}}},
                {"steps",
                 {{{"id", "leg"},
                   {"do", "follow_path"},
                   {"path", {{{"n", 0}, {"e", 0}}, {{"n", 0}, {"e", 330}}, {{"n", 300}, {"e", 330}}}},
                   {"speed_mps", 1.2},
                   {"timeout_s", 1800}}}}};
  };
  const Flight clear_plan = fly(corner(0.0), 2);  // straight on past the corner: never flown there
  EXPECT_EQ(clear_plan.report.outcome, "completed");
  EXPECT_EQ(clear_plan.detours, 0);
  json none = corner(0.0);
  none["obstacles"] = json::array();
  const Flight reference = fly(none, 2);
  EXPECT_NEAR(clear_plan.report.cross_track_rms_m, reference.report.cross_track_rms_m, 1e-9);

  // Now the second leg runs past it: the obstacle at (150, 420) is 90 m from the second leg
  // (not blocking), at (150, 360) it is 30 m off it, inside the disc — avoided.
  auto after_turn = corner(150.0);
  after_turn["obstacles"][0]["center"]["e"] = 350;
  const Flight avoided = fly(after_turn, 2);
  EXPECT_EQ(avoided.report.outcome, "completed");
  EXPECT_GE(avoided.detours, 1);
  EXPECT_GE(avoided.report.min_obstacle_distance_m.value_or(0), safety_of("morvarid"));
}

// A vessel crossing the line (a moving obstacle of the plan): the seed's slow-down lets it
// pass, at the safety distance.
TEST(AvoidanceInTheLoop, MovingObstacleCrossingTheLineIsLetPast) {
  const double safety = safety_of("morvarid");
  double closest = 1e9;
  for (const double speed : {0.4, 0.6, 0.9}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      // Timed to cross the line where and when the vehicle would be there (about 5 min in).
      const double cross_e = 360.0, eta_s = cross_e / 1.15;
      const json obstacles = {{{"center", {{"n", speed * eta_s}, {"e", cross_e}}}, {"radius_m", 6},
                               {"velocity", {{"n", -speed}, {"e", 0}}}}};
      const Flight r = fly(line_through("morvarid", obstacles), seed, {0, 500, 0, 700});
      SCOPED_TRACE("speed " + std::to_string(speed) + " seed " + std::to_string(seed));
      EXPECT_EQ(r.report.outcome, "completed");
      EXPECT_GE(r.report.min_obstacle_distance_m.value_or(0), safety);
      EXPECT_LT(r.final_cross_m, 3.0);
      closest = std::min(closest, r.report.min_obstacle_distance_m.value_or(1e9));
    }
  }
  std::printf("crossing vessel: closest %.1f m from its edge (safety distance %.1f m)\n", closest, safety);
}

// The example survey's two wrecks lie between its lines: avoidance leaves the lines alone.
TEST(AvoidanceInTheLoop, NothingNearLeavesTheSurveyUnchanged) {
  json plan = json::parse(read(kExamples / "harbour_survey.json"));
  const Flight with = fly(plan, 1);
  plan["obstacles"] = json::array();
  const Flight without = fly(plan, 1);
  ASSERT_GT(without.report.survey_cross_track_rms_m, 0.0);
  EXPECT_NEAR(with.report.survey_cross_track_rms_m, without.report.survey_cross_track_rms_m, 0.05);
  EXPECT_GE(with.report.min_obstacle_distance_m.value_or(0), safety_of("morvarid"));
}

// A wreck on a survey line: the survey goes round it and still completes every line.
TEST(AvoidanceInTheLoop, ObstacleOnASurveyLine) {
  json plan = json::parse(read(kExamples / "harbour_survey.json"));
  plan["obstacles"] = {{{"center", {{"n", 150}, {"e", 400}}}, {"radius_m", 20}}};
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Flight r = fly(plan, seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    EXPECT_EQ(r.report.outcome, "completed");
    EXPECT_GE(r.detours, 1);
    EXPECT_GE(r.report.min_obstacle_distance_m.value_or(0), safety_of("morvarid"));
  }
}

}  // namespace
}  // namespace gannet::runtime
