#include "gannet/tasks/serret_frenet_guidance.hpp"

#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& SerretFrenetGuidance::static_schema() {
  static const ParamSchema schema{
      switch_distance_spec(),
      arrival_radius_spec(),
      corner_radius_spec(),
      corner_turn_rate_spec(),
      corner_decel_spec(),
      speed_spec(),
      {"approach_angle_rad", ParamType::Real, "rad", 1.0, 0.05, 1.5, "theta_a: largest approach angle far from the path"},
      {"approach_gain", ParamType::Real, "1/m", 0.1, 1e-4, 10.0, "k of the approach angle -theta_a tanh(k e)"},
      {"course_filter_s", ParamType::Real, "s", 5.0, 0.0, 600.0, "time constant of the crab-angle filter"},
      {"curvature_feedforward", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "feed the Serret-Frenet yaw rate forward"},
  };
  return schema;
}

void SerretFrenetGuidance::configure_law(const ParamSet& p) {
  approach_rad_ = param_real(p, "approach_angle_rad", approach_rad_);
  gain_ = param_real(p, "approach_gain", gain_);
  filter_s_ = param_real(p, "course_filter_s", filter_s_);
  curvature_ff_ = param_bool(p, "curvature_feedforward", curvature_ff_);
}

void SerretFrenetGuidance::start_law(math::Time) noexcept { crab_ = 0.0; }

GuidanceCommand SerretFrenetGuidance::guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept {
  const double ground_speed = nav.vel_ned_mps.norm();
  if (ground_speed > 0.2) {
    const double measured = math::angle_difference(math::bearing_of(nav.vel_ned_mps), nav.heading_rad);
    const double a = filter_s_ > 0.0 ? std::clamp(dt_s / filter_s_, 0.0, 1.0) : 1.0;
    crab_ = math::wrap_pi(crab_ + a * math::angle_difference(measured, crab_));
  }
  const double e = p.cross_track_m;
  const double th = std::tanh(gain_ * e);
  const double approach = -approach_rad_ * th;
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Setpoint;
  c.heading_rad = math::wrap_pi(p.path_angle_rad + approach - crab_);
  c.speed_mps = speed_ref(p);
  if (curvature_ff_) {
    const double u = ground_speed > 0.2 ? ground_speed : c.speed_mps;
    const double chi_err = ground_speed > 0.2 ? math::angle_difference(math::bearing_of(nav.vel_ned_mps), p.path_angle_rad)
                                              : approach;
    const double k = p.curvature_1pm;
    const double s_dot = u * std::cos(chi_err) / std::max(0.2, 1.0 - k * e);
    const double e_dot = u * std::sin(chi_err);
    const double d_approach = -approach_rad_ * gain_ * (1.0 - th * th);
    c.yaw_rate_ff_rps = k * s_dot + d_approach * e_dot;
  }
  return c;
}

}  // namespace gannet::tasks
