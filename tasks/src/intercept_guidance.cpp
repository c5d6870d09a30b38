#include "gannet/tasks/intercept_guidance.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "gannet/tasks/dlqr.hpp"

namespace gannet::tasks {
namespace intercept {

math::Vec2 saturate(const math::Vec2& u, double max_rate) noexcept {
  const double n = u.norm();
  if (!std::isfinite(n)) return math::Vec2::Zero();
  return n > max_rate ? math::Vec2(u * (max_rate / n)) : u;
}

math::Vec2 pursuit(const math::Vec3& rb, double kp, double max_rate) noexcept {
  const double r = rb.norm();
  if (!(r > 0.0)) return math::Vec2::Zero();
  return saturate({kp * std::atan2(rb.y(), r), kp * std::atan2(rb.z(), r)}, max_rate);
}

math::Vec2 proportional_navigation(const math::Vec3& rb, const math::Vec3& vb, double own_speed_mps, double kpn,
                                   double max_rate) noexcept {
  const double r2 = rb.squaredNorm();
  if (!(r2 > 0.0) || !(own_speed_mps > 0.0)) return math::Vec2::Zero();
  const math::Vec3 w = rb.cross(vb) / r2;
  const math::Vec3 dir = w.cross(math::Vec3::UnitX());
  const double dn = dir.norm();
  if (!(dn > 1e-15)) return math::Vec2::Zero();  // no line-of-sight rotation: on a collision course
  const double mag = kpn * vb.norm() * w.norm() / own_speed_mps;
  return saturate({mag * dir.y() / dn, mag * dir.z() / dn}, max_rate);
}

math::Vec2 lqr(const math::Mat<3, 6>& k, const math::Vec3& rb, const math::Vec3& vb, double own_speed_mps,
               double max_rate, double* surge_accel) noexcept {
  math::Vec<6> x;
  x << rb, vb;
  const math::Vec3 a = k * x;
  if (surge_accel != nullptr) *surge_accel = a.x();
  const double v = std::max(own_speed_mps, 0.1);
  return saturate({a.y() / v, a.z() / v}, max_rate);
}

}  // namespace intercept

bool parse_intercept_law(std::string_view text, InterceptGuidance::Law& out) noexcept {
  if (text == "pursuit") out = InterceptGuidance::Law::Pursuit;
  else if (text == "pn") out = InterceptGuidance::Law::ProportionalNavigation;
  else if (text == "lqr") out = InterceptGuidance::Law::Lqr;
  else return false;
  return true;
}

const ParamSchema& InterceptGuidance::static_schema() {
  static const ParamSchema schema{
      {"law", ParamType::Text, "", std::string("pn"), std::nullopt, std::nullopt, "pursuit, pn or lqr"},
      {"pursuit_gain", ParamType::Real, "1/s", 3.0, 0.0, 100.0, "k_p (seed 002: 3)"},
      {"pn_gain", ParamType::Real, "1", 4.0, 0.0, 100.0, "k_pn (seed 002: 4)"},
      {"max_turn_rate_rps", ParamType::Real, "rad/s", 0.5, 0.01, 10.0, "bound on |(q, r)| (seed 002: 0.5)"},
      {"lqr_period_s", ParamType::Real, "s", 1.0, 0.01, 100.0, "discretisation period of the LQR design (seed 002: 1)"},
      {"lqr_position_weight", ParamType::Real, "1", 500.0, 0.0, 1e9, "Q weight of the relative position"},
      {"lqr_velocity_weight", ParamType::Real, "1", 0.0, 0.0, 1e9, "Q weight of the relative velocity"},
      {"lqr_control_weight", ParamType::Real, "1", 1.0, 1e-9, 1e9, "R = weight * I"},
      {"capture_radius_m", ParamType::Real, "m", 20.0, 0.0, 1e5, "Done is raised when the range opens after closing inside this"},
      {"pass_margin_m", ParamType::Real, "m", 1.0, 0.0, 1e4, "... and has opened by this much beyond the closest approach"},
      {"turn_gain_per_s", ParamType::Real, "1/s", 0.0, 0.0, 10.0,
       "no faster than the hull sustains this gain times the heading error at (with a turn-rate curve); 0: no limit"},
  };
  return schema;
}

math::Diagnostics InterceptGuidance::do_validate(const ParamSet& p) const {
  Law law{};
  const std::string text = param_text(p, "law", "pn");
  if (!parse_intercept_law(text, law)) {
    return {{"intercept.law", "/law", "law must be pursuit, pn or lqr, not \"" + text + "\"", {}}};
  }
  return {};
}

void InterceptGuidance::do_configure(const ParamSet& p) {
  (void)parse_intercept_law(param_text(p, "law", "pn"), law_);
  kp_ = param_real(p, "pursuit_gain", kp_);
  kpn_ = param_real(p, "pn_gain", kpn_);
  max_rate_ = param_real(p, "max_turn_rate_rps", max_rate_);
  capture_m_ = param_real(p, "capture_radius_m", capture_m_);
  pass_margin_m_ = param_real(p, "pass_margin_m", pass_margin_m_);
  turn_gain_ = param_real(p, "turn_gain_per_s", turn_gain_);
  math::Mat<6, 6> f;
  math::Mat<6, 3> h;
  double_integrator_3d(param_real(p, "lqr_period_s", 1.0), f, h);
  math::Vec<6> qd;
  const double wp = param_real(p, "lqr_position_weight", 500.0);
  const double wv = param_real(p, "lqr_velocity_weight", 0.0);
  qd << wp, wp, wp, wv, wv, wv;
  const math::Mat3 r = param_real(p, "lqr_control_weight", 1.0) * math::Mat3::Identity();
  k_ = solve_dlqr<6, 3>(f, h, qd.asDiagonal(), r).gain;
}

void InterceptGuidance::do_start(math::Time now) noexcept {
  have_target_ = angle_only_ = closed_in_ = passed_ = false;
  closest_m_ = std::numeric_limits<double>::infinity();
  cmd_ = {now};
}

void InterceptGuidance::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  cmd_ = {now};
  cmd_.speed_mps = own_.speed_mps;
  if (!have_target_) {
    set_health(HealthLevel::Degraded, "intercept.no_target", now);
    return;
  }
  math::Vec2 u = math::Vec2::Zero();
  if (angle_only_) {
    switch (law_) {
      case Law::Pursuit: {
        const math::Vec3 los = math::Vec3(std::cos(angles_[1]) * std::cos(angles_[0]),
                                          std::cos(angles_[1]) * std::sin(angles_[0]), -std::sin(angles_[1]));
        u = intercept::pursuit(math::ned_to_body_3d(own_.heading_rad, own_.pitch_rad) * los, kp_, max_rate_);
        break;
      }
      case Law::ProportionalNavigation:
        // Inertial line-of-sight rates (seed 002 appendix C): yaw follows α̇, pitch follows β̇.
        u = intercept::saturate({kpn_ * angles_[2], -kpn_ * angles_[3]}, max_rate_);
        break;
      case Law::Lqr:
        set_health(HealthLevel::Fault, "intercept.lqr_needs_range", now);
        return;
    }
  } else {
    const math::Mat3 c = math::ned_to_body_3d(own_.heading_rad, own_.pitch_rad);
    const math::Vec3 rb = c * rel_pos_;
    const math::Vec3 vb = c * rel_vel_;
    switch (law_) {
      case Law::Pursuit:
        u = intercept::pursuit(rb, kp_, max_rate_);
        break;
      case Law::ProportionalNavigation:
        u = intercept::proportional_navigation(rb, vb, own_.speed_mps, kpn_, max_rate_);
        break;
      case Law::Lqr:
        u = intercept::lqr(k_, rb, vb, own_.speed_mps, max_rate_);
        break;
    }
    const double range = rel_pos_.norm();
    const double closing = rel_pos_.dot(rel_vel_);
    if (range < capture_m_ && closing < 0.0) closed_in_ = true;
    if (closed_in_) closest_m_ = std::min(closest_m_, range);
    // Passed: opening, and farther than the closest approach by the margin (a noisy range
    // rate alone flips sign near the target).
    if (closed_in_ && !passed_ && closing > 0.0 && range > closest_m_ + pass_margin_m_) {
      passed_ = true;
      raise(TaskEventKind::Done, now, "intercept.passed");
    }
  }
  set_health(HealthLevel::Ok, "", now);
  cmd_.valid = true;
  cmd_.yaw_rate_rps = u.x();
  cmd_.pitch_rate_rps = -u.y();  // body z is down: a downward turn is a negative pitch rate
}

void InterceptGuidance::do_snapshot(StateWriter& out) const {
  out.put(closed_in_), out.put(passed_), out.put(closest_m_);
}

RestoreResult InterceptGuidance::do_restore(StateReader& in) noexcept {
  const bool closed_in = in.flag(), passed = in.flag();
  const double closest = in.real();
  if (!(closest >= 0.0)) in.reject();  // +inf before closing in
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  closed_in_ = closed_in, passed_ = passed, closest_m_ = closest;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
