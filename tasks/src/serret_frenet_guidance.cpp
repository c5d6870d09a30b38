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
      stop_decel_spec(),
      speed_spec(),
      {"approach_angle_rad", ParamType::Real, "rad", 1.0, 0.05, 1.5, "theta_a: largest approach angle far from the path"},
      {"approach_gain", ParamType::Real, "1/m", 0.1, 1e-4, 10.0, "k of the approach angle -theta_a tanh(k e)"},
      {"course_filter_s", ParamType::Real, "s", 5.0, 0.0, 600.0, "time constant of the crab-angle filter"},
      {"crab_max_rad", ParamType::Real, "rad", 0.7, 0.0, 1.5, "largest crab angle compensated (a current of sin(0.7) = 0.64 of the speed)"},
      {"crab_min_surge_mps", ParamType::Real, "m/s", 0.3, 0.0, 20.0,
       "the crab angle is measured only while the surge through the water is at least this"},
      {"crab_max_yaw_rate_rps", ParamType::Real, "rad/s", 0.05, 0.0, 10.0,
       "the crab angle is measured only while the yaw rate is at most this"},
      {"crab_from_current", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "with a current estimate, the crab angle from the current triangle (else measured)"},
      {"curvature_feedforward", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "feed the Serret-Frenet yaw rate forward"},
  };
  return schema;
}

void SerretFrenetGuidance::configure_law(const ParamSet& p) {
  approach_rad_ = param_real(p, "approach_angle_rad", approach_rad_);
  gain_ = param_real(p, "approach_gain", gain_);
  filter_s_ = param_real(p, "course_filter_s", filter_s_);
  crab_max_rad_ = param_real(p, "crab_max_rad", crab_max_rad_);
  crab_min_surge_mps_ = param_real(p, "crab_min_surge_mps", crab_min_surge_mps_);
  crab_max_yaw_rate_rps_ = param_real(p, "crab_max_yaw_rate_rps", crab_max_yaw_rate_rps_);
  curvature_ff_ = param_bool(p, "curvature_feedforward", curvature_ff_);
  crab_from_current_ = param_bool(p, "crab_from_current", crab_from_current_);
}

void SerretFrenetGuidance::start_law(math::Time) noexcept { crab_ = 0.0; }

GuidanceCommand SerretFrenetGuidance::guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept {
  const double ground_speed = nav.vel_ned_mps.norm();
  const double e = p.cross_track_m;
  const double th = std::tanh(gain_ * e);
  const double approach = -approach_rad_ * th;
  const double course = math::wrap_pi(p.path_angle_rad + approach);  // χ_p + χ̃_d
  const double a = filter_s_ > 0.0 ? std::clamp(dt_s / filter_s_, 0.0, 1.0) : 1.0;  // the crab filter's step
  if (crab_from_current_ && nav.current_valid) {
    // The crab angle that makes good the course through the estimated current c at the water
    // speed U_w with the hull's sideslip β_s: U_w sin(ψ + β_s − χ) + c·n = 0, n the course's
    // starboard normal, so β̂ = β_s + asin(c·n / U_w). It depends on the course, not on the
    // heading actually flown, so it holds through turns (a crab measured on one line is wrong on
    // the next line flown the other way).
    const math::Vec2 w = nav.vel_water_body_mps;
    const double u_w = std::max({w.norm(), speed_ref(p), 0.1});
    const double sideslip = w.norm() > 0.2 ? std::atan2(w.y(), w.x()) : 0.0;
    const double across = nav.current_ned_mps.dot(math::Vec2{-std::sin(course), std::cos(course)});
    const double wanted = std::clamp(sideslip + std::asin(std::clamp(across / u_w, -1.0, 1.0)), -crab_max_rad_, crab_max_rad_);
    crab_ += a * (wanted - crab_);  // the same filter as the measured angle's (the sideslip is noisy)
  } else if (ground_speed > 0.2 && nav.vel_water_body_mps.x() >= crab_min_surge_mps_ &&
             std::abs(nav.yaw_rate_rps) <= crab_max_yaw_rate_rps_) {
    // Measured (REFERENCE.md §1.2: DELFIM's filter gives the velocity over the ground only).
    // χ − ψ is a crab angle only while the hull makes way through the water on a steady
    // heading. Turning, or drifting slowly in a current, it is the current's direction seen
    // from a hull that turns with it: fed back into ψ_d it moves the setpoint with the
    // heading, and the vehicle spins (DELFIM, 0.3 m/s current, a survey line's capture: 1.2 km
    // off in 3 h). The estimate holds meanwhile, and is bounded.
    const double measured = math::angle_difference(math::bearing_of(nav.vel_ned_mps), nav.heading_rad);
    crab_ = std::clamp(math::wrap_pi(crab_ + a * math::angle_difference(measured, crab_)), -crab_max_rad_, crab_max_rad_);
  }
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Setpoint;
  c.heading_rad = math::wrap_pi(course - crab_);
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
