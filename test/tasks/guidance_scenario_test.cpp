// Seeded closed-loop scenarios against the published figures (REFERENCE.md §3 and §2.3),
// through the same study code as `gannet intercept-study`, `dock-study` and `survey-study`.
#include "studies.hpp"

#include <gtest/gtest.h>

namespace gannet::apps {
namespace {

using Law = tasks::InterceptGuidance::Law;

double miss(Law law, TargetMotion target, TargetInfo info, int runs = 1) {
  InterceptConfig c;
  c.law = law;
  c.target = target;
  c.info = info;
  c.runs = runs;
  c.seed = 1;
  return run_intercept_study(c).mean_miss_m;
}

TEST(InterceptStudy, ProportionalNavigationHitsEveryTargetWithTrueInformation) {
  // Issue 4: ≤ 1.0 m on all three (thesis: 0.35 / 0.33 / 0.39 m). Measured 0.00 / 0.00 / 0.83.
  EXPECT_LE(miss(Law::ProportionalNavigation, TargetMotion::Straight, TargetInfo::True), 1.0);
  EXPECT_LE(miss(Law::ProportionalNavigation, TargetMotion::Zigzag, TargetInfo::True), 1.0);
  EXPECT_LE(miss(Law::ProportionalNavigation, TargetMotion::Sine, TargetInfo::True), 1.0);
}

TEST(InterceptStudy, PursuitIsClearlyWorseAndLqrInBetweenWithTrueInformation) {
  // "Clearly worse": at least 1 m more than PN on every target (thesis: +3.4, +9.0, +14.6 m).
  for (TargetMotion t : {TargetMotion::Straight, TargetMotion::Zigzag, TargetMotion::Sine}) {
    const double pn = miss(Law::ProportionalNavigation, t, TargetInfo::True);
    const double lqr = miss(Law::Lqr, t, TargetInfo::True);
    const double pursuit = miss(Law::Pursuit, t, TargetInfo::True);
    EXPECT_GT(pursuit, pn + 1.0) << static_cast<int>(t);
    EXPECT_GT(lqr, pn) << static_cast<int>(t);
    EXPECT_LT(lqr, pursuit) << static_cast<int>(t);
  }
}

TEST(InterceptStudy, ProportionalNavigationWithNoisyRangeAndAngleMissesByLessThanTwoMetres) {
  // Issue 4: mean ≤ 2.0 m over runs (thesis, 10 runs: 1.29 straight, 1.20 zigzag).
  // 10 runs as in the thesis; measured 0.15 and 1.51 m for seed 1.
  EXPECT_LE(miss(Law::ProportionalNavigation, TargetMotion::Straight, TargetInfo::RangeAngle, 10), 2.0);
  EXPECT_LE(miss(Law::ProportionalNavigation, TargetMotion::Zigzag, TargetInfo::RangeAngle, 10), 2.0);
  // Pursuit stays clearly worse on the straight target with noise (thesis 4.33 vs 1.29).
  EXPECT_GT(miss(Law::Pursuit, TargetMotion::Straight, TargetInfo::RangeAngle, 10),
            miss(Law::ProportionalNavigation, TargetMotion::Straight, TargetInfo::RangeAngle, 10) + 1.0);
}

TEST(DockStudy, DocksEveryRandomStartWithTrueInformation) {
  DockConfig c;
  c.runs = 40;
  c.seed = 3;
  const DockResult r = run_dock_study(c);
  EXPECT_EQ(r.success_rate, 1.0);
  EXPECT_LE(r.max_final_speed_mps, 0.2);
  EXPECT_LE(r.max_final_distance_m, 1.0);
}

TEST(DockStudy, DocksAtLeast95PercentWithNoisySonar) {
  DockConfig c;
  c.runs = 40;
  c.seed = 4;
  c.noisy = true;
  const DockResult r = run_dock_study(c);
  EXPECT_GE(r.success_rate, 0.95);
  EXPECT_LE(r.max_final_speed_mps, 0.2);
}

TEST(DockStudy, TheThesisFixedSpeedLawOverrunsTheGoal) {
  // Documented finding, not a target: holding the stage speed (platform + 0.1 m/s) as the
  // thesis's code does, the vehicle passes the docking point and never meets the 0.2 m test.
  DockConfig c;
  c.runs = 6;
  c.seed = 3;
  c.speed_law = "thesis";
  EXPECT_LT(run_dock_study(c).success_rate, 0.5);
}


SurveyConfig survey(const std::string& law, double current_mps, bool obstacles) {
  SurveyConfig c;
  c.law = law;
  c.current_speed_mps = current_mps;  // towards north: across the east-going lines
  c.obstacles = obstacles;
  c.gps_sigma_m = 1.5;
  c.seed = 1;
  return c;
}

TEST(SurveyStudy, IlosMeetsTheCrossTrackAndClearanceTargetsInCrossCurrentWithGpsNoise) {
  // Issue 4 targets for the best law: line RMS ≤ 1 m under 0.2 m/s cross current with
  // GPS σ = 1.5 m, no obstacle closer than 10 m to the hull. Measured (seed 1): 0.39 m RMS,
  // 12.1 m clearance. The clearance margin (15 m planned, 12 m reached) is the overshoot of
  // the turn onto the tangent; the RMS margin covers other seeds (the GPS noise reaches the
  // path through the complementary filter).
  const SurveyResult r = run_survey_study(survey("ilos", 0.2, true));
  ASSERT_TRUE(r.completed);
  EXPECT_LE(r.line_rms_m, 1.0);
  EXPECT_GE(r.min_obstacle_clearance_m, 10.0);
  EXPECT_FALSE(r.emergency_stop);
  EXPECT_LT(r.turn_max_m, 3.0);  // U-turns at 0.8 m/s with curvature feedforward: 1.1 m measured
  // Stops at the end instead of hunting: zero thrust, reached at the thrusters' rate limit.
  EXPECT_LT(r.end_mean_thrust_n, 1.0);
}

TEST(SurveyStudy, SerretFrenetAlsoMeetsTheTargets) {
  const SurveyResult r = run_survey_study(survey("serret-frenet", 0.2, true));
  ASSERT_TRUE(r.completed);
  EXPECT_LE(r.line_rms_m, 1.0);  // 0.38 m measured
  EXPECT_GE(r.min_obstacle_clearance_m, 10.0);
}

TEST(SurveyStudy, SearchBallFollowsInStillWaterButNotInCurrentOrAroundObstacles) {
  // Documented behaviour of the published law as implemented here (docs/validation.md): it
  // completes the survey in still water (1.2 m RMS, weaving), is carried ~10 m down-current
  // (no integral action), and stalls in front of an obstacle centred on the line (the
  // potential-field local minimum). These are findings, asserted so that a change shows.
  const SurveyResult still = run_survey_study(survey("search-ball", 0.0, false));
  ASSERT_TRUE(still.completed);
  EXPECT_LT(still.line_rms_m, 2.0);
  EXPECT_LT(still.end_mean_thrust_n, 1.0);  // zero, reached at the thrusters' rate limit
  const SurveyResult current = run_survey_study(survey("search-ball", 0.2, false));
  EXPECT_GT(current.line_rms_m, 3.0);
  const SurveyResult blocked = run_survey_study(survey("search-ball", 0.0, true));
  EXPECT_FALSE(blocked.completed);
}
}  // namespace
}  // namespace gannet::apps
