#pragma once
// The published-scenario studies behind `gannet intercept-study`, `dock-study` and
// `survey-study` (issue 4): each wires simulated vehicles, sensors and the guidance tasks and
// returns the figures compared in docs/validation.md. Kept apart from the CLI so the scenario
// tests run the very same code. Deterministic for a seed.

#include <cstdint>
#include <string>
#include <vector>

#include "gannet/tasks/intercept_guidance.hpp"

namespace gannet::apps {

// ---- Intercept (REFERENCE.md §3, seed 002 ch. IV) ----

enum class TargetMotion : std::uint8_t { Straight, Zigzag, Sine };
enum class TargetInfo : std::uint8_t { True, RangeAngle, Angle };

struct InterceptConfig {
  tasks::InterceptGuidance::Law law = tasks::InterceptGuidance::Law::ProportionalNavigation;
  TargetMotion target = TargetMotion::Straight;
  TargetInfo info = TargetInfo::True;
  int runs = 1;
  std::uint64_t seed = 1;
  double duration_s = 42.0;
  double control_period_s = 0.1;     ///< guidance and measurement period
  double sim_step_s = 0.01;          ///< integration step of both vehicles
  double range_sigma_m = 10.0;
  double angle_sigma_rad = 0.0174533;
};

struct InterceptRun {
  double miss_m = 0.0;      ///< closest approach of the two centres over the run
  double time_s = 0.0;      ///< when it happened
};

struct InterceptResult {
  std::vector<InterceptRun> runs;
  double mean_miss_m = 0.0;
  double std_miss_m = 0.0;  ///< sample standard deviation (0 for one run)
};

InterceptResult run_intercept_study(const InterceptConfig& config);

// ---- Docking (REFERENCE.md §3, seed 002 ch. V) ----

struct DockConfig {
  int runs = 20;
  std::uint64_t seed = 1;
  bool noisy = false;               ///< range/bearing sensor + tracker instead of true platform state
  std::string speed_law = "lqr";    ///< DockingGuidance speed_law
  double max_range_m = 300.0;       ///< initial platform position uniform in this disc
  double min_platform_speed_mps = 0.5;
  double max_platform_speed_mps = 2.0;
  double max_speed_mps = 5.0;       ///< docking vehicle
  double speed_lag_per_s = 0.5;
  double time_limit_s = 900.0;
  double hold_s = 30.0;             ///< after docking, keep running this long and score
  double success_distance_m = 1.0;
  double success_speed_mps = 0.2;
  double range_sigma_m = 5.0;       ///< seed 002 docking initialisation
  double angle_sigma_rad = 0.0174533;
  double process_intensity = 0.1;  ///< tracker q: a platform on a straight line (seed 002 used 2)
};

struct DockRun {
  bool docked = false;          ///< the task declared docking within the time limit
  bool success = false;         ///< docked and held: true distance ≤ success_distance_m throughout the hold,
                                ///< true relative speed ≤ success_speed_mps at its end
  std::string side;
  double platform_speed_mps = 0.0;
  double initial_range_m = 0.0;
  double time_to_dock_s = 0.0;
  double dock_distance_m = 0.0;     ///< true distance to the docking point when docked
  double dock_rel_speed_mps = 0.0;  ///< true relative speed when docked
  double final_distance_m = 0.0;    ///< at the end of the hold (or of the time limit)
  double final_rel_speed_mps = 0.0;
  double max_hold_distance_m = 0.0;
  int retries = 0;
};

struct DockResult {
  std::vector<DockRun> runs;
  double success_rate = 0.0;
  double mean_time_s = 0.0, max_time_s = 0.0;           ///< over docked runs
  double mean_final_distance_m = 0.0, max_final_distance_m = 0.0;
  double mean_final_speed_mps = 0.0, max_final_speed_mps = 0.0;
  double max_dock_speed_mps = 0.0;
};

DockResult run_dock_study(const DockConfig& config);

// ---- Survey (REFERENCE.md §2.3, seed 000) ----

struct SurveyConfig {
  std::string law = "ilos";            ///< ilos | search-ball | serret-frenet
  double current_speed_mps = 0.2;
  double current_towards_rad = 0.0;    ///< flowing towards (0 = north: across the east-going lines)
  bool obstacles = true;
  double gps_sigma_m = 1.5;
  std::uint64_t seed = 1;
  double speed_mps = 1.0;
  double time_limit_s = 6000.0;
  bool faithful_end = false;           ///< search-ball only: reproduce the published end oscillation
};

struct SurveyResult {
  bool completed = false;
  double time_s = 0.0;
  double line_rms_m = 0.0, line_max_m = 0.0;     ///< straight lines, outside the obstacle zones
  double turn_rms_m = 0.0, turn_max_m = 0.0;     ///< U-turns
  double obstacle_zone_max_m = 0.0;              ///< largest cross-track inside the obstacle zones (the detours)
  double min_obstacle_clearance_m = 0.0;         ///< hull (radius L/2) to obstacle edge; +inf without obstacles
  double mean_speed_mps = 0.0;
  double end_drift_m = 0.0;                      ///< distance travelled in the 60 s after the end was reached
  double end_mean_thrust_n = 0.0;                ///< mean |T_port| + |T_stbd| over those 60 s
  bool emergency_stop = false;
};

SurveyResult run_survey_study(const SurveyConfig& config);

}  // namespace gannet::apps
