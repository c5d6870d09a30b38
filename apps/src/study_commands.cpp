// `gannet intercept-study`, `gannet dock-study`, `gannet survey-study`: the published scenarios
// of REFERENCE.md §3 and §2.3 (issue 4), printed as a table or JSON.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "gannet/math/angles.hpp"
#include "studies.hpp"

namespace gannet::apps {
namespace {

struct InterceptOptions {
  std::string guidance = "pn";
  std::string target = "straight";
  std::string info = "true";
  int runs = 10;
  std::uint64_t seed = 1;
  bool json = false;
};

int run_intercept(const InterceptOptions& o) {
  InterceptConfig c;
  (void)tasks::parse_intercept_law(o.guidance, c.law);
  c.target = o.target == "zigzag" ? TargetMotion::Zigzag : o.target == "sine" ? TargetMotion::Sine : TargetMotion::Straight;
  c.info = o.info == "range-angle" ? TargetInfo::RangeAngle : o.info == "angle" ? TargetInfo::Angle : TargetInfo::True;
  if (c.law == tasks::InterceptGuidance::Law::Lqr && c.info == TargetInfo::Angle) {
    std::fprintf(stderr,
                 "gannet intercept-study: --guidance lqr needs the target's range (--info true or range-angle); "
                 "an angle-only filter estimates no position (REFERENCE.md 3; the thesis did not run it either)\n");
    return kExitUsage;
  }
  c.runs = c.info == TargetInfo::True ? 1 : o.runs;  // true information is deterministic
  c.seed = o.seed;
  const InterceptResult r = run_intercept_study(c);
  if (o.json) {
    nlohmann::json j;
    j["guidance"] = o.guidance;
    j["target"] = o.target;
    j["info"] = o.info;
    j["runs"] = c.runs;
    j["seed"] = o.seed;
    j["miss_mean_m"] = r.mean_miss_m;
    j["miss_std_m"] = r.std_miss_m;
    auto& arr = j["miss_m"] = nlohmann::json::array();
    auto& times = j["closest_approach_s"] = nlohmann::json::array();
    for (const auto& run : r.runs) {
      arr.push_back(run.miss_m);
      times.push_back(run.time_s);
    }
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  std::printf("intercept: guidance %s, target %s, information %s, %d run%s, seed %llu\n", o.guidance.c_str(),
              o.target.c_str(), o.info.c_str(), c.runs, c.runs == 1 ? "" : "s",
              static_cast<unsigned long long>(o.seed));
  std::printf("miss distance: mean %.2f m, std %.2f m\n", r.mean_miss_m, r.std_miss_m);
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    std::printf("  run %2zu  miss %7.2f m at t = %5.2f s\n", i, r.runs[i].miss_m, r.runs[i].time_s);
  }
  return kExitOk;
}

struct DockOptions {
  int runs = 20;
  std::uint64_t seed = 1;
  std::string info = "true";
  std::string speed_law = "lqr";
  double tracker_q = 0.1;
  bool json = false;
};

int run_dock(const DockOptions& o) {
  DockConfig c;
  c.runs = o.runs;
  c.seed = o.seed;
  c.noisy = o.info == "range-angle";
  c.speed_law = o.speed_law;
  c.process_intensity = o.tracker_q;
  const DockResult r = run_dock_study(c);
  int docked = 0;
  for (const auto& d : r.runs) docked += d.docked ? 1 : 0;
  if (o.json) {
    nlohmann::json j;
    j["runs"] = o.runs;
    j["seed"] = o.seed;
    j["info"] = o.info;
    j["speed_law"] = o.speed_law;
    j["tracker_q"] = o.tracker_q;
    j["success_rate"] = r.success_rate;
    j["docked"] = docked;
    j["time_to_dock_s"] = {{"mean", r.mean_time_s}, {"max", r.max_time_s}};
    j["final_distance_m"] = {{"mean", r.mean_final_distance_m}, {"max", r.max_final_distance_m}};
    j["final_relative_speed_mps"] = {{"mean", r.mean_final_speed_mps}, {"max", r.max_final_speed_mps}};
    j["max_contact_speed_mps"] = r.max_dock_speed_mps;
    auto& arr = j["run"] = nlohmann::json::array();
    for (const auto& d : r.runs) {
      arr.push_back({{"side", d.side},
                     {"platform_speed_mps", d.platform_speed_mps},
                     {"initial_range_m", d.initial_range_m},
                     {"docked", d.docked},
                     {"success", d.success},
                     {"time_to_dock_s", d.time_to_dock_s},
                     {"contact_distance_m", d.dock_distance_m},
                     {"contact_relative_speed_mps", d.dock_rel_speed_mps},
                     {"final_distance_m", d.final_distance_m},
                     {"final_relative_speed_mps", d.final_rel_speed_mps},
                     {"max_hold_distance_m", d.max_hold_distance_m},
                     {"retries", d.retries}});
    }
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  std::printf("docking: %d runs, seed %llu, information %s, speed law %s\n", o.runs,
              static_cast<unsigned long long>(o.seed), o.info.c_str(), o.speed_law.c_str());
  std::printf("success %.1f %% (%d docked); time to dock mean %.1f s, max %.1f s\n", 100.0 * r.success_rate, docked,
              r.mean_time_s, r.max_time_s);
  std::printf("after a %.0f s hold: distance to the docking point mean %.3f m, max %.3f m; relative speed mean %.3f m/s, "
              "max %.3f m/s; max contact speed %.3f m/s\n",
              c.hold_s, r.mean_final_distance_m, r.max_final_distance_m, r.mean_final_speed_mps, r.max_final_speed_mps,
              r.max_dock_speed_mps);
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    const auto& d = r.runs[i];
    std::printf("  run %2zu %-9s platform %.2f m/s at %5.1f m: %s t %6.1f s  final %.3f m %.3f m/s  retries %d\n", i,
                d.side.c_str(), d.platform_speed_mps, d.initial_range_m,
                d.success ? "ok    " : (d.docked ? "UNHELD" : "FAILED"), d.time_to_dock_s, d.final_distance_m,
                d.final_rel_speed_mps, d.retries);
  }
  return kExitOk;
}

struct SurveyOptions {
  std::string law = "all";
  std::string current = "0.2@0";
  std::string obstacles = "true";
  double gps_sigma_m = 1.5;
  std::uint64_t seed = 1;
  bool faithful_end = false;
  bool json = false;
};

bool parse_current(const std::string& text, double& speed, double& dir_deg) {
  const auto at = text.find('@');
  if (at == std::string::npos) return false;
  try {
    std::size_t ua = 0;
    std::size_t ub = 0;
    const std::string a = text.substr(0, at);
    const std::string b = text.substr(at + 1);
    speed = std::stod(a, &ua);
    dir_deg = std::stod(b, &ub);
    return ua == a.size() && ub == b.size() && std::isfinite(speed) && std::isfinite(dir_deg) && speed >= 0.0 &&
           speed <= 2.0;
  } catch (const std::exception&) {
    return false;
  }
}

int run_survey(const SurveyOptions& o) {
  double cur = 0.0;
  double dir = 0.0;
  if (!parse_current(o.current, cur, dir)) {
    std::fprintf(stderr,
                 "gannet survey-study: --current expects SPEED@DIR_DEG (m/s in [0, 2], flowing towards DIR from "
                 "north), e.g. 0.2@0 (got \"%s\")\n",
                 o.current.c_str());
    return kExitUsage;
  }
  std::vector<std::string> laws;
  if (o.law == "all") laws = {"ilos", "serret-frenet", "search-ball"};
  else laws = {o.law};
  nlohmann::json out = nlohmann::json::array();
  if (!o.json) {
    std::printf("survey (REFERENCE.md 2.3): Morvarid, 3 x 800 m lines 150 m apart, U-turns, 1 m/s; current %.2f m/s "
                "towards %.0f deg; obstacles %s; GPS sigma %.2f m; seed %llu\n",
                cur, dir, o.obstacles.c_str(), o.gps_sigma_m, static_cast<unsigned long long>(o.seed));
    std::printf("%-14s %9s %9s %9s %9s %11s %13s %8s %9s %10s\n", "law", "line rms", "line max", "turn rms", "turn max",
                "detour max", "min clearance", "time", "complete", "end drift");
  }
  for (const std::string& law : laws) {
    SurveyConfig c;
    c.law = law;
    c.current_speed_mps = cur;
    c.current_towards_rad = math::deg_to_rad(dir);
    c.obstacles = o.obstacles == "true";
    c.gps_sigma_m = o.gps_sigma_m;
    c.seed = o.seed;
    c.faithful_end = o.faithful_end;
    const SurveyResult r = run_survey_study(c);
    const double clearance = std::isfinite(r.min_obstacle_clearance_m) ? r.min_obstacle_clearance_m : -1.0;
    if (o.json) {
      out.push_back({{"law", law},
                     {"completed", r.completed},
                     {"time_s", r.time_s},
                     {"line_rms_m", r.line_rms_m},
                     {"line_max_m", r.line_max_m},
                     {"turn_rms_m", r.turn_rms_m},
                     {"turn_max_m", r.turn_max_m},
                     {"obstacle_zone_max_m", r.obstacle_zone_max_m},
                     {"min_obstacle_clearance_m", std::isfinite(r.min_obstacle_clearance_m)
                                                      ? nlohmann::json(r.min_obstacle_clearance_m)
                                                      : nlohmann::json(nullptr)},
                     {"mean_speed_mps", r.mean_speed_mps},
                     {"end_drift_m", r.end_drift_m},
                     {"end_mean_thrust_n", r.end_mean_thrust_n},
                     {"emergency_stop", r.emergency_stop}});
      continue;
    }
    std::printf("%-14s %7.2f m %7.2f m %7.2f m %7.2f m %9.1f m %11.1f m %6.0f s %9s %8.1f m\n", law.c_str(),
                r.line_rms_m, r.line_max_m, r.turn_rms_m, r.turn_max_m, r.obstacle_zone_max_m, clearance, r.time_s,
                r.completed ? "yes" : "NO", r.end_drift_m);
  }
  if (o.json) {
    nlohmann::json j;
    j["current_mps"] = cur;
    j["current_towards_deg"] = dir;
    j["obstacles"] = o.obstacles == "true";
    j["gps_sigma_m"] = o.gps_sigma_m;
    j["seed"] = o.seed;
    j["faithful_end"] = o.faithful_end;
    j["laws"] = out;
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("line figures exclude the first %d m of line 1 (capture of the 10 m start offset) and the obstacle "
                "zones (edge + 80 m either side); clearance is hull (radius 1.9 m) to obstacle edge; end drift is the "
                "distance run in the 60 s after the path was complete.\n",
                100);
  }
  return kExitOk;
}

}  // namespace

void register_study_commands(CLI::App& app, int& exit_code) {
  {
    auto o = std::make_shared<InterceptOptions>();
    CLI::App* cmd = app.add_subcommand(
        "intercept-study", "Intercept scenario of the NPS thesis (REFERENCE.md 3): miss distance of a guidance law");
    cmd->add_option("--guidance", o->guidance, "pursuit, pn or lqr")
        ->check(CLI::IsMember({"pursuit", "pn", "lqr"}))
        ->capture_default_str();
    cmd->add_option("--target", o->target, "target motion: straight, zigzag or sine")
        ->check(CLI::IsMember({"straight", "zigzag", "sine"}))
        ->capture_default_str();
    cmd->add_option("--info", o->info, "target information: true, range-angle or angle")
        ->check(CLI::IsMember({"true", "range-angle", "angle"}))
        ->capture_default_str();
    cmd->add_option("--runs", o->runs, "Monte-Carlo runs (noisy information; true information runs once)")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "seed of the measurement noise")->capture_default_str();
    cmd->add_flag("--json", o->json, "print the result as JSON");
    cmd->callback([o, &exit_code] { exit_code = run_intercept(*o); });
  }
  {
    auto o = std::make_shared<DockOptions>();
    CLI::App* cmd = app.add_subcommand(
        "dock-study", "Three-stage LQR docking to a moving platform (REFERENCE.md 3) from random initial conditions");
    cmd->add_option("--runs", o->runs, "number of random initial conditions (alternating sides)")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "seed of the initial conditions and the sensor noise")->capture_default_str();
    cmd->add_option("--info", o->info, "platform information: true or range-angle (noisy sonar + tracker)")
        ->check(CLI::IsMember({"true", "range-angle"}))
        ->capture_default_str();
    cmd->add_option("--speed-law", o->speed_law, "lqr (LQR surge channel, stage speed as limit) or thesis (stage speed held)")
        ->check(CLI::IsMember({"lqr", "thesis"}))
        ->capture_default_str();
    cmd->add_option("--tracker-q", o->tracker_q,
                    "process intensity q of the platform tracker with --info range-angle (the thesis used 2)")
        ->check(CLI::Range(1e-4, 1e3))
        ->capture_default_str();
    cmd->add_flag("--json", o->json, "print the result as JSON");
    cmd->callback([o, &exit_code] { exit_code = run_dock(*o); });
  }
  {
    auto o = std::make_shared<SurveyOptions>();
    CLI::App* cmd = app.add_subcommand(
        "survey-study", "Morvarid survey of REFERENCE.md 2.3 (lines, U-turns, obstacles, cross current) per path-following law");
    cmd->add_option("--law", o->law, "ilos, serret-frenet, search-ball or all")
        ->check(CLI::IsMember({"ilos", "serret-frenet", "search-ball", "all"}))
        ->capture_default_str();
    cmd->add_option("--current", o->current, "water current SPEED@DIR_DEG (m/s, flowing towards DIR from north)")
        ->capture_default_str();
    cmd->add_option("--obstacles", o->obstacles, "true or false: the 70 m and 100 m obstacles on lines 1 and 2")
        ->check(CLI::IsMember({"true", "false"}))
        ->capture_default_str();
    cmd->add_option("--gps-sigma", o->gps_sigma_m, "GPS noise per axis, 1 sigma (m)")
        ->check(CLI::Range(0.0, 50.0))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "seed of sensor noise and waves")->capture_default_str();
    cmd->add_flag("--faithful-end", o->faithful_end, "search-ball: reproduce the published end-of-path oscillation");
    cmd->add_flag("--json", o->json, "print the result as JSON");
    cmd->callback([o, &exit_code] { exit_code = run_survey(*o); });
  }
}

}  // namespace gannet::apps
