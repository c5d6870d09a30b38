#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/kinematic_vehicle_3d.hpp"
#include "gannet/math/random.hpp"
#include "gannet/tasks/docking_guidance.hpp"
#include "gannet/tasks/target_tracker.hpp"
#include "studies.hpp"

namespace gannet::apps {
namespace {

using math::Vec3;

constexpr double kSimStep = 0.05;
constexpr double kControlPeriod = 0.1;

DockRun run_once(const DockConfig& c, int index) {
  math::Rng rng(c.seed, static_cast<std::uint64_t>(index));
  DockRun out;
  out.side = index % 2 == 0 ? "starboard" : "port";
  // Initial conditions: platform uniform in the disc of max_range around the docking vehicle
  // (at least 20 m away), random headings, platform speed uniform in the configured range,
  // docking vehicle starting at a random speed up to its top speed.
  const double rho = std::max(20.0, c.max_range_m * std::sqrt(rng.uniform()));
  const double phi = rng.uniform(-math::kPi, math::kPi);
  math::KinematicState3D p0;
  p0.pos_ned_m = {rho * std::cos(phi), rho * std::sin(phi), 0.0};
  p0.heading_rad = rng.uniform(-math::kPi, math::kPi);
  p0.speed_mps = rng.uniform(c.min_platform_speed_mps, c.max_platform_speed_mps);
  math::KinematicState3D a0;
  a0.heading_rad = rng.uniform(-math::kPi, math::kPi);
  a0.speed_mps = rng.uniform(0.0, c.max_speed_mps);
  out.platform_speed_mps = p0.speed_mps;
  out.initial_range_m = rho;

  math::KinematicLimits plim;
  math::KinematicVehicle3D platform(plim, p0);
  math::KinematicLimits alim;
  alim.max_turn_rate_rps = 0.5;
  alim.speed_lag_per_s = c.speed_lag_per_s;
  alim.max_speed_mps = c.max_speed_mps;
  math::KinematicVehicle3D own(alim, a0);

  tasks::DockingGuidance dock;
  const auto diags = dock.configure({{"side", out.side},
                                     {"speed_law", c.speed_law},
                                     {"max_speed_mps", c.max_speed_mps},
                                     {"speed_lag_per_s", c.speed_lag_per_s}});
  if (!diags.empty()) return out;
  tasks::TargetTracker tracker;
  (void)tracker.configure({{"range_sigma_m", c.range_sigma_m},
                           {"angle_sigma_rad", c.angle_sigma_rad},
                           {"process_intensity", c.process_intensity}});
  dock.start(math::Time{});
  tracker.start(math::Time{});
  const int per_control = static_cast<int>(std::lround(kControlPeriod / kSimStep));
  tasks::TurnRateCommand cmd;
  double docked_at = -1.0;
  bool held = true;
  for (int k = 0;; ++k) {
    const double t = k * kSimStep;
    if (docked_at < 0.0 && t > c.time_limit_s) break;
    if (docked_at >= 0.0 && t > docked_at + c.hold_s) break;
    const math::Time now = math::time_at(t);
    if (k % per_control == 0) {
      dock.set_own(own.state());
      if (c.noisy) {
        tasks::TargetObservation o = tasks::observe(own.state().pos_ned_m, platform.state().pos_ned_m, now);
        const double dr = std::clamp(c.range_sigma_m * rng.normal(), -0.1 * o.range_m, 0.1 * o.range_m);
        o.range_m += dr;
        o.bearing_rad = math::wrap_pi(o.bearing_rad + c.angle_sigma_rad * rng.normal());
        o.elevation_rad += c.angle_sigma_rad * rng.normal();
        tracker.push(o);
        tracker.update(now, math::from_seconds(kControlPeriod));
        dock.set_platform(tracker.position_ned_m(), tracker.velocity_ned_mps());
      } else {
        dock.set_platform(platform.state().pos_ned_m, platform.velocity_ned());
      }
      dock.update(now, math::from_seconds(kControlPeriod));
      cmd = dock.command();
      const Vec3 dp = dock.docking_point(platform.state().pos_ned_m, platform.velocity_ned());
      const double dist = (dp - own.state().pos_ned_m).norm();
      const double rel_speed = (platform.velocity_ned() - own.velocity_ned()).norm();
      if (docked_at < 0.0 && dock.stage() == tasks::DockingGuidance::Stage::Docked) {
        docked_at = t;
        out.docked = true;
        out.time_to_dock_s = t;
        out.dock_distance_m = dist;
        out.dock_rel_speed_mps = rel_speed;
      }
      if (docked_at >= 0.0) {
        out.max_hold_distance_m = std::max(out.max_hold_distance_m, dist);
        held = held && dist <= c.success_distance_m;
      }
      out.final_distance_m = dist;
      out.final_rel_speed_mps = rel_speed;
    }
    own.step(cmd.valid ? cmd.pitch_rate_rps : 0.0, cmd.valid ? cmd.yaw_rate_rps : 0.0,
             cmd.valid ? cmd.speed_mps : own.state().speed_mps, kSimStep);
    platform.step(0.0, 0.0, p0.speed_mps, kSimStep);
  }
  out.retries = dock.retries();
  out.success = out.docked && held && out.final_rel_speed_mps <= c.success_speed_mps;
  return out;
}

}  // namespace

DockResult run_dock_study(const DockConfig& c) {
  DockResult r;
  int docked = 0;
  int ok = 0;
  for (int i = 0; i < c.runs; ++i) {
    r.runs.push_back(run_once(c, i));
    const DockRun& d = r.runs.back();
    ok += d.success ? 1 : 0;
    if (!d.docked) continue;
    ++docked;
    r.mean_time_s += d.time_to_dock_s;
    r.max_time_s = std::max(r.max_time_s, d.time_to_dock_s);
    r.mean_final_distance_m += d.final_distance_m;
    r.max_final_distance_m = std::max(r.max_final_distance_m, d.final_distance_m);
    r.mean_final_speed_mps += d.final_rel_speed_mps;
    r.max_final_speed_mps = std::max(r.max_final_speed_mps, d.final_rel_speed_mps);
    r.max_dock_speed_mps = std::max(r.max_dock_speed_mps, d.dock_rel_speed_mps);
  }
  if (docked > 0) {
    r.mean_time_s /= docked;
    r.mean_final_distance_m /= docked;
    r.mean_final_speed_mps /= docked;
  }
  r.success_rate = c.runs > 0 ? static_cast<double>(ok) / c.runs : 0.0;
  return r;
}

}  // namespace gannet::apps
