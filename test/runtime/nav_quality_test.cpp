// Navigation and control quality on the README's main job: the harbour survey in a 0.2 m/s
// cross current, on the three vehicles and over seeds (issue "Navigation and control
// quality"). Figures are scored on the simulated truth; every run is seeded.
#include "gannet/runtime/mission_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <vector>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "../support/mission_fixture.hpp"

namespace gannet::runtime {
namespace {

using test::kExamples;
using test::load;
using test::Loaded;
using test::options_for;
using test::read;

/// One run's figures: the report's and a few measured on the snapshots at every cycle.
struct Quality {
  RunReport report;
  /// Thrust statistics measured independently from the loop snapshots, on the cycles whose
  /// cross-track is scored (a straight leg) and true speed ≥ 0.8 m/s ("cruising straight").
  double cruise_diff_std_n = 0;
  int cruise_reversals = 0;
  std::uint64_t cruise_samples = 0;
  double end_drift_m = 0;  ///< true distance run in the 60 s after the end (a clean stop holds)
};

/// The vehicle with the default navigation (the EKF with current states) and a thruster rate
/// limit: DELFIM's file keeps its complementary filter and no limit (docs/validation.md), so
/// it is measured here with full thrust from rest in 2 s (47 N/s) like the others.
drivers::VehicleDefinition with_default_navigation(const std::string& name) {
  drivers::VehicleDefinition v = drivers::load_builtin_vehicle(name).vehicle.value();
  v.navigation = drivers::NavigationKind::CurrentEkf;
  if (v.thrusters.max_rate_nps <= 0) v.thrusters.max_rate_nps = v.thrusters.max_forward_n / 2.0;
  return v;
}

/// The survey plan with `tasks` overrides for its path steps' ILOS law (a JSON object's body,
/// e.g. `"lookahead_m": 12`), for the measurements below.
std::string survey_plan(const std::string& ilos_params) {
  std::string text = read(kExamples / "harbour_survey.json");
  if (ilos_params.empty()) return text;
  for (const char* step : {"\"do\": \"survey_grid\",", "\"do\": \"follow_path\","}) {
    const auto at = text.find(step);
    if (at != std::string::npos)
      text.insert(at + std::string(step).size(), " \"tasks\": {\"guidance.ilos\": {" + ilos_params + "}},");
  }
  return text;
}

Quality run_survey(const std::string& vehicle, std::uint64_t seed, double current_mps = 0.2) {
  const char* ilos = std::getenv("GANNET_ILOS_PARAMS");
  Loaded l = load(survey_plan(ilos ? ilos : ""));
  l.vehicle = with_default_navigation(vehicle);
  SimOptions o = options_for(l, seed);
  o.current_ned_mps = math::current_velocity_ned(current_mps, 0.0);  // across the east-west transects
  o.start_now = std::getenv("GANNET_START_NOW") != nullptr;  // the start before the gate, for A/B
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  Quality q;
  double sum = 0, sum2 = 0;
  int sign[2] = {0, 0};
  const double eps = 0.01 * l.vehicle.thrusters.max_forward_n;
  q.report = runner.run(
      [&](const LoopSnapshot& s) {
        if (s.cross_track_m == 0.0 || s.speed_mps < 0.8 || s.paused || s.holding) return;
        const double d = s.cmd_port_n - s.cmd_stbd_n;
        sum += d, sum2 += d * d, ++q.cruise_samples;
        const double t[2] = {s.cmd_port_n, s.cmd_stbd_n};
        for (int i = 0; i < 2; ++i) {
          const int sg = t[i] > eps ? 1 : t[i] < -eps ? -1 : 0;
          if (sg != 0 && sign[i] != 0 && sg != sign[i]) ++q.cruise_reversals;
          if (sg != 0) sign[i] = sg;
        }
      },
      1);
  if (q.cruise_samples > 0) {
    const double n = static_cast<double>(q.cruise_samples);
    q.cruise_diff_std_n = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
  }
  return q;
}

/// What the differential thrust follows, on the report's cruising cycles of one step: the
/// heading demand's rate, the heading error, and the navigation error across the track
/// (the estimate's position error normal to the true heading, which ILOS turns into heading
/// demand through 1/Δ).
struct DemandStats {
  std::uint64_t n = 0;
  double diff = 0, diff2 = 0, rate_sum = 0, rate2 = 0, err2 = 0, nav2 = 0, nav_rate2 = 0, diff_rate = 0, xt2 = 0, est2 = 0;
  void add(double d, double rate, double err, double nav, double nav_rate, double xt) {
    xt2 += xt * xt, est2 += (xt + nav) * (xt + nav);  // nav: the estimate less the truth, across
    ++n, diff += d, diff2 += d * d, rate_sum += rate, rate2 += rate * rate, err2 += err * err, nav2 += nav * nav;
    nav_rate2 += nav_rate * nav_rate, diff_rate += d * rate;
  }
  void print(const char* what) const {
    if (n == 0) return;
    const double k = static_cast<double>(n), mean = diff / k;
    const double sd = std::sqrt(std::max(0.0, diff2 / k - mean * mean)), sr = std::sqrt(rate2 / k);
    const double corr = (diff_rate / k - mean * rate_sum / k) / (sd * std::sqrt(std::max(1e-18, rate2 / k - (rate_sum / k) * (rate_sum / k))));
    std::cout << "[ measured ]   " << what << ": " << n << " cycles, diff std " << sd << " N, demand rate RMS "
              << 1e3 * sr << " mrad/s, corr(diff, demand rate) " << corr
              << ", heading error RMS " << 1e3 * std::sqrt(err2 / k) << " mrad, nav error across RMS "
              << std::sqrt(nav2 / k) << " m, its rate RMS " << 1e3 * std::sqrt(nav_rate2 / k)
              << " mm/s, true cross-track RMS " << std::sqrt(xt2 / k) << " m, estimated cross-track RMS "
              << std::sqrt(est2 / k) << " m\n";
  }
};

void print(const std::string& vehicle, std::uint64_t seed, const Quality& q) {
  const RunReport& r = q.report;
  std::cout << "[ measured ] " << vehicle << " seed " << seed << ": " << r.outcome << " survey xt RMS "
            << r.survey_cross_track_rms_m << " m, mission xt RMS " << r.cross_track_rms_m << " m, max "
            << r.cross_track_max_m << " m, nav RMS " << r.nav_error_rms_m << " m, cruise diff-thrust std "
            << q.cruise_diff_std_n << " N, reversals " << q.cruise_reversals << " (" << q.cruise_samples
            << " samples), report: diff std " << r.thrust_diff_std_n << " N, reversals " << r.thrust_reversals
            << ", rate RMS " << r.thrust_rate_rms_nps << " N/s, t " << r.sim_time_s << " s, start wait " << r.start_wait_s << " s\n";
}

TEST(NavQuality, HarbourSurveyMorvaridSeedOne) {
  const Quality q = run_survey("morvarid", 1);
  print("morvarid", 1, q);
  ASSERT_EQ(q.report.outcome, "completed");
}

TEST(NavQuality, AcrossVehiclesAndTwentySeeds) {
  // 3 vehicles × 20 seeds of the harbour survey in a 0.2 m/s cross current. Asserted on every
  // run: completion and the issue's navigation target (error RMS ≤ 0.5 m). Thrust: the issue's
  // targets (report differential std ≤ 15 N, no reversal while cruising) are met and asserted.
  // Track: the mission's target (≤ 0.5 m) is met and asserted; the transects' (≤ 0.3 m) and the
  // max's (≤ 3 m) are NOT MET, with the start gate as without it (docs/validation.md, "Navigation and control quality"): their bounds
  // below are the measured worst with a small margin, so that a regression fails; they are not the
  // issue's targets.
  struct Worst {
    double survey = 0, mission = 0, max = 0, nav = 0, diff = 0, report_diff = 0, rate = 0;
    int reversals = 0, report_reversals = 0, incomplete = 0;
  };
  for (const char* vehicle : {"morvarid", "delfim", "otter"}) {
    Worst w;
    double mean_survey = 0, mean_mission = 0, mean_diff = 0, mean_report_diff = 0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      const Quality q = run_survey(vehicle, seed);
      const RunReport& r = q.report;
      if (std::getenv("GANNET_PRINT_RUNS")) print(vehicle, seed, q);
      w.incomplete += r.outcome == "completed" ? 0 : 1;
      w.survey = std::max(w.survey, r.survey_cross_track_rms_m);
      w.mission = std::max(w.mission, r.cross_track_rms_m);
      w.max = std::max(w.max, r.cross_track_max_m);
      w.nav = std::max(w.nav, r.nav_error_rms_m);
      w.diff = std::max(w.diff, q.cruise_diff_std_n);
      w.reversals = std::max(w.reversals, q.cruise_reversals);
      w.report_diff = std::max(w.report_diff, r.thrust_diff_std_n);
      w.report_reversals = std::max(w.report_reversals, r.thrust_reversals);
      w.rate = std::max(w.rate, r.thrust_rate_rms_nps);
      mean_survey += r.survey_cross_track_rms_m / 20, mean_mission += r.cross_track_rms_m / 20;
      mean_diff += q.cruise_diff_std_n / 20, mean_report_diff += r.thrust_diff_std_n / 20;
      EXPECT_LE(r.nav_error_rms_m, 0.5) << vehicle << " seed " << seed;
      // Navigation ready well before the gate's timeout (measured 17.6–18.1 s): no alarm start.
      EXPECT_LT(r.start_wait_s, 40.0) << vehicle << " seed " << seed;
    }
    std::cout << "[ measured ] " << vehicle << ", 20 seeds (mean / worst): survey xt RMS " << mean_survey << " / "
              << w.survey << " m, mission xt RMS " << mean_mission << " / " << w.mission << " m, max xt " << w.max
              << " m, nav RMS worst " << w.nav << " m; on legs at >= 0.8 m/s, captures included: diff-thrust std "
              << mean_diff << " / " << w.diff << " N, reversals worst " << w.reversals
              << "; report (cruising): diff-thrust std " << mean_report_diff << " / " << w.report_diff
              << " N, reversals worst " << w.report_reversals << ", rate RMS worst " << w.rate << " N/s; incomplete "
              << w.incomplete << "\n";
    EXPECT_EQ(w.incomplete, 0) << vehicle;
    // With the start gate (docs/validation.md, "Track: a start that waits for navigation"):
    EXPECT_LE(w.survey, 0.42) << vehicle;   // NOT MET (≤ 0.3 m): measured worst 0.383 / 0.385 / 0.322 m (0.445 / 0.476 / 0.411 before the gate)
    EXPECT_LE(w.mission, 0.5) << vehicle;   // the issue's target: measured worst 0.401 / 0.432 / 0.369 m
    EXPECT_LE(w.max, 4.0) << vehicle;       // NOT MET (≤ 3 m): measured worst 3.60 / 3.75 / 3.56 m (the home corner; 4.30 m before the gate, the first 15 s)
    EXPECT_LE(w.report_diff, 15.0) << vehicle;  // the issue's target: measured worst 8.5 / 3.2 / 0.45 N
    EXPECT_EQ(w.report_reversals, 0) << vehicle;
  }
}

TEST(NavQuality, WhatTheDifferentialThrustFollows) {
  // A measurement, not a bound: Morvarid seed 1 (GANNET_VEHICLE / GANNET_SEED to change), the
  // report's cruising cycles split by step (1 m/s transects, 1.5 m/s return leg).
  const char* ilos = std::getenv("GANNET_ILOS_PARAMS");
  Loaded l = load(survey_plan(ilos ? ilos : ""));
  ASSERT_TRUE(l.check.verified());
  const char* vehicle = std::getenv("GANNET_VEHICLE");
  l.vehicle = with_default_navigation(vehicle ? vehicle : "morvarid");
  const char* seed = std::getenv("GANNET_SEED");
  SimOptions o = options_for(l, seed ? std::strtoull(seed, nullptr, 10) : 1);
  o.current_ned_mps = math::current_velocity_ned(0.2, 0.0);
  o.start_now = std::getenv("GANNET_START_NOW") != nullptr;
  MissionRunner runner(*l.check.mission, l.vehicle, o);
  DemandStats survey, home;
  double last_t = -1, last_cmd = 0, last_nav = 0, max_xt = 0, max_xt_t = 0;
  const double eps = 0.01 * l.vehicle.thrusters.max_forward_n;
  int sign[2] = {0, 0};
  std::string max_xt_step;
  struct Row {
    double t, n, e, xt, speed, cmd, hdg, diff;
    bool cruising;
    double nav_n, nav_e;  ///< the published estimate less the truth
  };
  std::vector<Row> rows;
  // The survey's cross-track by where it is flown: the lines (the true heading within 30° of
  // east or west, after the step's first 60 s), the run onto the first line (its first 60 s)
  // and the joins (the rest). Sums of squares and counts.
  double part2[3] = {0, 0, 0}, part_max[3] = {0, 0, 0};
  std::uint64_t part_n[3] = {0, 0, 0};
  double survey_t0 = -1;
  const RunReport r = runner.run(
      [&](const LoopSnapshot& s) {
        if (s.step == "survey" && s.cross_track_m != 0.0) {
          if (survey_t0 < 0) survey_t0 = s.t_s;
          const bool on_line = std::abs(std::sin(s.true_heading_rad)) >= std::cos(math::deg_to_rad(30.0));
          const int part = s.t_s - survey_t0 < 60.0 ? 1 : (on_line ? 0 : 2);
          part2[part] += s.cross_track_m * s.cross_track_m, ++part_n[part];
          part_max[part] = std::max(part_max[part], std::abs(s.cross_track_m));
        }
        if (std::getenv("GANNET_DUMP"))
          rows.push_back({s.t_s, s.true_pos.x(), s.true_pos.y(), s.cross_track_m, s.speed_mps, s.heading_cmd_rad,
                          s.true_heading_rad, s.cmd_port_n - s.cmd_stbd_n, s.cruising, s.est_pos.x() - s.true_pos.x(),
                          s.est_pos.y() - s.true_pos.y()});
        if (std::abs(s.cross_track_m) > max_xt) max_xt = std::abs(s.cross_track_m), max_xt_t = s.t_s, max_xt_step = s.step;
        const math::Vec2 across{-std::sin(s.true_heading_rad), std::cos(s.true_heading_rad)};
        const double nav = (s.est_pos - s.true_pos).dot(across);
        if (s.cruising) {  // where the report's reversals are (its rule: a sign change beyond 1 % of full thrust)
          const double th[2] = {s.cmd_port_n, s.cmd_stbd_n};
          for (int i = 0; i < 2; ++i) {
            const int sg = th[i] > eps ? 1 : th[i] < -eps ? -1 : 0;
            if (sg != 0 && sign[i] != 0 && sg != sign[i])
              std::cout << "[ measured ]   reversal at " << s.t_s << " s, step " << s.step << ", xt " << s.cross_track_m
                        << " m, speed " << s.speed_mps << " m/s, " << (i == 0 ? "port" : "starboard") << "\n";
            if (sg != 0) sign[i] = sg;
          }
        }
        if (s.cruising && last_t >= 0) {
          const double dt = s.t_s - last_t;
          const double rate = math::wrap_pi(s.heading_cmd_rad - last_cmd) / dt;
          const double d = s.cmd_port_n - s.cmd_stbd_n;
          const double err = math::wrap_pi(s.heading_cmd_rad - s.est_heading_rad);
          (s.step == "home" ? home : survey).add(d, rate, err, nav, (nav - last_nav) / dt, s.cross_track_m);
        }
        last_t = s.t_s, last_cmd = s.heading_cmd_rad, last_nav = nav;
      },
      1);
  std::cout << "[ measured ] " << (vehicle ? vehicle : "morvarid") << " seed " << o.seed << " ilos {"
            << (ilos ? ilos : "") << "}: report diff std " << r.thrust_diff_std_n << " N, reversals "
            << r.thrust_reversals << ", survey xt RMS " << r.survey_cross_track_rms_m << " m, max "
            << r.cross_track_max_m << " m (at " << max_xt_t << " s, step " << max_xt_step << "), start waited "
            << r.start_wait_s << " s\n";
  // GANNET_DUMP_AT=<s> centres the dump there instead of at the largest cross-track.
  const char* dump_at = std::getenv("GANNET_DUMP_AT");
  const double centre = dump_at ? std::strtod(dump_at, nullptr) : max_xt_t;
  for (const Row& w : rows)
    if (std::abs(w.t - centre) < 120 && static_cast<long>(w.t * 50) % 50 == 0)
      std::cout << "  t " << w.t << " ne " << w.n << " " << w.e << " xt " << w.xt << " U " << w.speed << " cmd "
                << math::rad_to_deg(w.cmd) << " hdg " << math::rad_to_deg(w.hdg) << " diff " << w.diff << " cr "
                << w.cruising << " nav err ne " << w.nav_n << " " << w.nav_e << "\n";
  const char* part_name[3] = {"lines (heading within 30 deg of the lines), after the first 60 s", "the first 60 s (capture from rest)", "joins"};
  double all2 = 0;
  for (double v : part2) all2 += v;
  for (int i = 0; i < 3; ++i)
    if (part_n[i] > 0)
      std::cout << "[ measured ]   survey, " << part_name[i] << ": " << part_n[i] << " cycles, cross-track RMS "
                << std::sqrt(part2[i] / static_cast<double>(part_n[i])) << " m, max " << part_max[i] << " m, "
                << 100.0 * part2[i] / all2 << " % of the survey's sum of squares\n";
  std::cout << "[ measured ]   the survey step began at " << survey_t0 << " s\n";
  survey.print("survey (1 m/s)");
  home.print("home (1.5 m/s)");
  EXPECT_EQ(r.outcome, "completed");
}

TEST(NavQuality, StationKeepingInAThirdOfAMetrePerSecondCurrent) {
  // Issue target: within 3 m of the station for 95 % of 10 minutes in a 0.3 m/s current, with
  // the vehicle's thruster limits (rate limit included). Three vehicles, five seeds, four
  // current directions; the vehicle starts at the station facing north, carried by the
  // current. Measured worst 97.2 % (DELFIM; 98.2 % before the start gate: the step now begins
  // where the wait's hold left the vehicle, up to ~3 m down-current while the current was not
  // yet trusted), every sample inside from the second minute on.
  // (Before the station keeper stemmed the current while turning to face it: 90–92 %, up to
  // 12 m off in the first minute, when the current came from astern.)
  constexpr double kMinInside = 0.95;
  const std::string plan = R"({"gannet_plan": 1, "name": "hold", "vehicle": "morvarid",
    "steps": [{"id": "hold", "do": "station_keep", "at": {"n": 0, "e": 0}, "radius_m": 3, "duration_s": 600}]})";
  for (const char* vehicle : {"morvarid", "delfim", "otter"}) {
    double worst_inside = 1.0, worst_late = 1.0, worst_max = 0.0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      Loaded l = load(plan);
      ASSERT_TRUE(l.check.verified());
      l.vehicle = with_default_navigation(vehicle);
      SimOptions o = options_for(l, seed);
      o.current_ned_mps = math::current_velocity_ned(0.3, 90.0 * static_cast<double>(seed % 4) + 20.0);
      o.start_now = std::getenv("GANNET_START_NOW") != nullptr;
      MissionRunner runner(*l.check.mission, l.vehicle, o);
      std::uint64_t n = 0, inside = 0, n_late = 0, inside_late = 0;
      double max_m = 0, t0 = -1;
      const RunReport r = runner.run(
          [&](const LoopSnapshot& s) {
            if (s.step != "hold") return;
            const double d = s.true_pos.norm();
            if (t0 < 0) t0 = s.t_s;
            ++n, inside += d <= 3.0 ? 1 : 0, max_m = std::max(max_m, d);
            if (s.t_s - t0 >= 60.0) ++n_late, inside_late += d <= 3.0 ? 1 : 0;
          },
          1);
      ASSERT_EQ(r.outcome, "completed") << vehicle << " seed " << seed;
      ASSERT_GT(n, 29000u);  // 600 s at 50 Hz
      const double frac = static_cast<double>(inside) / static_cast<double>(n);
      const double frac_late = static_cast<double>(inside_late) / static_cast<double>(n_late);
      worst_inside = std::min(worst_inside, frac);
      worst_late = std::min(worst_late, frac_late);
      worst_max = std::max(worst_max, max_m);
      EXPECT_GE(frac, kMinInside) << vehicle << " seed " << seed;
      EXPECT_GE(frac_late, 0.95) << vehicle << " seed " << seed;
    }
    std::cout << "[ measured ] station keeping, " << vehicle << ", 0.3 m/s, 5 seeds: worst " << 100 * worst_inside
              << " % of samples within 3 m (" << 100 * worst_late << " % after the first minute), farthest "
              << worst_max << " m\n";
  }
}

}  // namespace
}  // namespace gannet::runtime
