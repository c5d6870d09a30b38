// `gannet intercept-study`, `gannet dock-study`, `gannet survey-study`: the published scenarios
// of REFERENCE.md §3 and §2.3 (issue 4), printed as a table or JSON.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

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
}

}  // namespace gannet::apps
