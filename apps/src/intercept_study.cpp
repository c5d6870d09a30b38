#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/kinematic_vehicle_3d.hpp"
#include "gannet/math/random.hpp"
#include "gannet/tasks/target_tracker.hpp"
#include "studies.hpp"

namespace gannet::apps {
namespace {

using math::Vec3;

/// The thesis's scenario (seed 002 appendix A): both vehicles at 20 m/s, interceptor from
/// (0, 0, −12) heading π/2, targets pitched 0.05 rad up from 100 m depth. Positions here are
/// NED (z down), so the thesis's z = −12 / −100 become depths 12 / 100 m.
struct Scenario {
  math::KinematicState3D target;
};

Scenario scenario(TargetMotion m) {
  Scenario s;
  s.target.speed_mps = 20.0;
  s.target.pitch_rad = 0.05;
  switch (m) {
    case TargetMotion::Straight:
      s.target.pos_ned_m = {50.0, 1500.0, 100.0};
      s.target.heading_rad = -math::kPi / 2;
      break;
    case TargetMotion::Zigzag:
      s.target.pos_ned_m = {0.0, 1500.0, 100.0};
      s.target.heading_rad = -5.0 * math::kPi / 12;
      break;
    case TargetMotion::Sine:
      s.target.pos_ned_m = {0.0, 1000.0, 100.0};
      s.target.heading_rad = 0.0;
      break;
  }
  return s;
}

// The thesis gives only the initial headings of the manoeuvring targets (the S-function
// blocks are not printed). Choices, stated in docs/validation.md:
//  * zigzag: legs alternating between −5π/12 and −7π/12 (±15° about west), 10 s each, the
//    first 5 s long so the mean course is west; turns at the 0.5 rad/s limit;
//  * sinusoidal: heading −π/2 + (π/2) cos(2π t / 24 s): starts north (the thesis's ψ0 = 0),
//    weaves ±90° about west, peak turn rate (π/2)(2π/24 s) = 0.41 rad/s.
double target_yaw_rate(TargetMotion m, double t, const math::KinematicState3D& x) {
  constexpr double kTrack = 2.0;  // 1/s: how tightly the target follows its heading programme
  switch (m) {
    case TargetMotion::Straight:
      return 0.0;
    case TargetMotion::Zigzag: {
      const int leg = t < 5.0 ? 0 : 1 + static_cast<int>((t - 5.0) / 10.0);
      const double want = leg % 2 == 0 ? -5.0 * math::kPi / 12 : -7.0 * math::kPi / 12;
      return std::clamp(kTrack * math::angle_difference(want, x.heading_rad), -0.5, 0.5);
    }
    case TargetMotion::Sine: {
      constexpr double kW = 2.0 * math::kPi / 24.0;
      const double want = -math::kPi / 2 + (math::kPi / 2) * std::cos(kW * t);
      const double rate = -(math::kPi / 2) * kW * std::sin(kW * t);
      return std::clamp(rate + kTrack * math::angle_difference(want, x.heading_rad), -0.5, 0.5);
    }
  }
  return 0.0;
}

/// Closest distance between two points moving linearly from a0→a1 and b0→b1 over one step.
double segment_min_distance(const Vec3& d0, const Vec3& d1) {
  const Vec3 dd = d1 - d0;
  const double den = dd.squaredNorm();
  const double s = den > 0.0 ? std::clamp(-d0.dot(dd) / den, 0.0, 1.0) : 0.0;
  return (d0 + s * dd).norm();
}

InterceptRun run_once(const InterceptConfig& c, std::uint64_t run_index) {
  math::KinematicLimits lim;
  lim.max_turn_rate_rps = 0.5;
  math::KinematicState3D own0;
  own0.pos_ned_m = {0.0, 0.0, 12.0};
  own0.heading_rad = math::kPi / 2;
  own0.speed_mps = 20.0;
  math::KinematicVehicle3D own(lim, own0);
  math::KinematicVehicle3D target(lim, scenario(c.target).target);

  tasks::InterceptGuidance guidance;
  const char* law = c.law == tasks::InterceptGuidance::Law::Pursuit ? "pursuit"
                    : c.law == tasks::InterceptGuidance::Law::Lqr   ? "lqr"
                                                                    : "pn";
  (void)guidance.configure({{"law", std::string(law)}});
  tasks::TargetTracker tracker;
  (void)tracker.configure({{"mode", std::string(c.info == TargetInfo::Angle ? "angle" : "range-angle")},
                           {"range_sigma_m", c.range_sigma_m},
                           {"angle_sigma_rad", c.angle_sigma_rad}});
  math::Rng rng(c.seed, run_index);

  const int steps = static_cast<int>(std::lround(c.duration_s / c.sim_step_s));
  const int per_control = std::max(1, static_cast<int>(std::lround(c.control_period_s / c.sim_step_s)));
  guidance.start(math::Time{});
  tracker.start(math::Time{});
  tasks::TurnRateCommand cmd;
  InterceptRun out;
  out.miss_m = (target.state().pos_ned_m - own.state().pos_ned_m).norm();
  for (int k = 0; k < steps; ++k) {
    const double t = k * c.sim_step_s;
    const math::Time now = math::time_at(t);
    if (k % per_control == 0) {
      const Vec3 pa = own.state().pos_ned_m;
      const Vec3 pt = target.state().pos_ned_m;
      guidance.set_own(own.state());
      if (c.info == TargetInfo::True) {
        guidance.set_target(pt - pa, target.velocity_ned() - own.velocity_ned());
      } else {
        tasks::TargetObservation o = tasks::observe(pa, pt, now);
        // Seed 002 §IV.B: σr = 10 m, σα = σβ = 1°, range error bounded by 10 % of the range.
        const double dr = std::clamp(c.range_sigma_m * rng.normal(), -0.1 * o.range_m, 0.1 * o.range_m);
        o.range_m = c.info == TargetInfo::Angle ? std::numeric_limits<double>::quiet_NaN() : o.range_m + dr;
        o.bearing_rad = math::wrap_pi(o.bearing_rad + c.angle_sigma_rad * rng.normal());
        o.elevation_rad += c.angle_sigma_rad * rng.normal();
        tracker.push(o);
        tracker.update(now, math::from_seconds(c.control_period_s));
        if (c.info == TargetInfo::Angle) {
          guidance.set_target_angles(tracker.angles());
        } else {
          guidance.set_target(tracker.position_ned_m() - pa, tracker.velocity_ned_mps() - own.velocity_ned());
        }
      }
      guidance.update(now, math::from_seconds(c.control_period_s));
      cmd = guidance.command();
    }
    const Vec3 d0 = target.state().pos_ned_m - own.state().pos_ned_m;
    own.step(cmd.valid ? cmd.pitch_rate_rps : 0.0, cmd.valid ? cmd.yaw_rate_rps : 0.0, 20.0, c.sim_step_s);
    target.step(0.0, target_yaw_rate(c.target, t, target.state()), 20.0, c.sim_step_s);
    const Vec3 d1 = target.state().pos_ned_m - own.state().pos_ned_m;
    const double m = segment_min_distance(d0, d1);
    if (m < out.miss_m) {
      out.miss_m = m;
      out.time_s = t + c.sim_step_s;
    }
  }
  return out;
}

}  // namespace

InterceptResult run_intercept_study(const InterceptConfig& c) {
  InterceptResult r;
  for (int i = 0; i < c.runs; ++i) r.runs.push_back(run_once(c, static_cast<std::uint64_t>(i)));
  double sum = 0.0;
  for (const auto& run : r.runs) sum += run.miss_m;
  r.mean_miss_m = r.runs.empty() ? 0.0 : sum / static_cast<double>(r.runs.size());
  if (r.runs.size() > 1) {
    double ss = 0.0;
    for (const auto& run : r.runs) ss += (run.miss_m - r.mean_miss_m) * (run.miss_m - r.mean_miss_m);
    r.std_miss_m = std::sqrt(ss / static_cast<double>(r.runs.size() - 1));
  }
  return r;
}

}  // namespace gannet::apps
