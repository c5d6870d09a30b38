#include "gannet/tasks/target_tracker.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

math::Vec3 line_of_sight(double bearing_rad, double elevation_rad) noexcept {
  const double cb = std::cos(elevation_rad);
  return {cb * std::cos(bearing_rad), cb * std::sin(bearing_rad), -std::sin(elevation_rad)};
}

TargetObservation observe(const math::Vec3& own, const math::Vec3& target, math::Time stamp) noexcept {
  const math::Vec3 d = target - own;
  TargetObservation o;
  o.stamp = stamp;
  o.range_m = d.norm();
  o.bearing_rad = std::atan2(d.y(), d.x());
  o.elevation_rad = std::atan2(-d.z(), d.head<2>().norm());
  o.own_pos_ned_m = own;
  return o;
}

const ParamSchema& TargetTracker::static_schema() {
  static const ParamSchema schema{
      {"mode", ParamType::Text, "", std::string("range-angle"), std::nullopt, std::nullopt,
       "range-angle (6-state position/velocity filter) or angle (4-state angle/rate filter)"},
      {"range_sigma_m", ParamType::Real, "m", 10.0, 0.01, 1e4, "range 1-sigma, sigma_r"},
      {"angle_sigma_rad", ParamType::Real, "rad", 0.0174533, 1e-6, 1.0, "bearing and elevation 1-sigma"},
      {"range_sigma_fraction", ParamType::Real, "1", 0.0577, 0.0, 1.0,
       "range sigma is at most this fraction of the estimated range (0 = no bound)"},
      {"process_intensity", ParamType::Real, "m/s^1.5", 1.0, 1e-4, 1e3, "q of the constant-velocity model"},
      {"turn_rate_time_s", ParamType::Real, "s", 0.0, 0.0, 1e4,
       "range-angle: 0 = the constant-velocity model; > 0 the velocity turns in the prediction at the target's turn rate, "
       "estimated from the filtered course with this time constant (a vessel on a steady turn is tracked without the "
       "lag a constant-velocity filter has: a / omega_n^2, metres at a small q)"},
      {"initial_variance", ParamType::Real, "m^2", 1e5, 1.0, 1e10, "P0 = initial_variance * I"},
      {"rate_variance", ParamType::Real, "rad^2/s^2", 5.0, 1e-6, 1e4,
       "variance of the differentiated-angle pseudo-measurements (angle mode)"},
  };
  return schema;
}

math::Diagnostics TargetTracker::do_validate(const ParamSet& p) const {
  const std::string m = param_text(p, "mode", "range-angle");
  if (m != "range-angle" && m != "angle") {
    return {{"tracker.mode", "/mode", "mode must be \"range-angle\" or \"angle\", not \"" + m + "\"", {}}};
  }
  return {};
}

void TargetTracker::do_configure(const ParamSet& p) {
  mode_ = param_text(p, "mode", "range-angle") == "angle" ? Mode::AngleOnly : Mode::RangeAngle;
  sigma_r_ = param_real(p, "range_sigma_m", sigma_r_);
  sigma_a_ = param_real(p, "angle_sigma_rad", sigma_a_);
  range_fraction_ = param_real(p, "range_sigma_fraction", range_fraction_);
  q_ = param_real(p, "process_intensity", q_);
  turn_tau_s_ = param_real(p, "turn_rate_time_s", turn_tau_s_);
  p0_ = param_real(p, "initial_variance", p0_);
  rate_var_ = param_real(p, "rate_variance", rate_var_);
}

void TargetTracker::do_start(math::Time now) noexcept {
  queue_.clear();
  initialised_ = false;
  have_last_angles_ = false;
  turn_rate_ = 0.0;
  have_turn_course_ = false;
  t_ = now;
}

void TargetTracker::predict_to(math::Time t) noexcept {
  const double dt = math::to_seconds(t - t_);
  if (dt <= 0.0) return;
  t_ = t;
  const double q2 = q_ * q_;
  const double s11 = q2 * dt * dt * dt / 3.0;
  const double s12 = q2 * dt * dt / 2.0;
  const double s22 = q2 * dt;
  if (mode_ == Mode::RangeAngle) {
    math::Mat<6, 6> f = math::Mat<6, 6>::Identity();
    f.topRightCorner<3, 3>() = dt * math::Mat3::Identity();
    if (turn_rate_ != 0.0) {
      // A steady turn: the horizontal velocity turns by ω dt, the position follows the mean of
      // the two velocities (trapezoid; the arc's error is O((ω dt)²) of the step).
      const double c = std::cos(turn_rate_ * dt), sn = std::sin(turn_rate_ * dt);
      math::Mat3 rot = math::Mat3::Identity();
      rot(0, 0) = c, rot(0, 1) = -sn, rot(1, 0) = sn, rot(1, 1) = c;
      f.bottomRightCorner<3, 3>() = rot;
      f.topRightCorner<3, 3>() = 0.5 * dt * (math::Mat3::Identity() + rot);
    }
    x_ = f * x_;
    math::Mat<6, 6> q = math::Mat<6, 6>::Zero();
    for (int i = 0; i < 3; ++i) {
      q(i, i) = s11;
      q(i, i + 3) = q(i + 3, i) = s12;
      q(i + 3, i + 3) = s22;
    }
    p_ = f * p_ * f.transpose() + q;
  } else {
    math::Mat4 f = math::Mat4::Identity();
    f(0, 2) = f(1, 3) = dt;
    a_ = f * a_;
    a_[0] = math::wrap_pi(a_[0]);
    math::Mat4 q = math::Mat4::Zero();
    for (int i = 0; i < 2; ++i) {
      q(i, i) = s11;
      q(i, i + 2) = q(i + 2, i) = s12;
      q(i + 2, i + 2) = s22;
    }
    pa_ = f * pa_ * f.transpose() + q;
  }
}

void TargetTracker::update_cartesian(const TargetObservation& o) noexcept {
  if (!std::isfinite(o.range_m)) return;  // a passive fix carries no range: nothing to convert
  const double r = o.range_m, al = o.bearing_rad, be = o.elevation_rad;
  const math::Vec3 z = o.own_pos_ned_m + r * line_of_sight(al, be);
  double sr = sigma_r_;
  if (initialised_ && range_fraction_ > 0.0) {
    const double r_hat = (x_.head<3>() - o.own_pos_ned_m).norm();
    sr = std::max(1e-3, std::min(sr, range_fraction_ * r_hat));
  }
  if (!initialised_) {
    x_ << z, math::Vec3::Zero();
    p_ = p0_ * math::Mat<6, 6>::Identity();
    initialised_ = true;
    t_ = o.stamp;
  }
  // G = ∂p/∂(r, α, β) (seed 002 eq. 2.10, here for the NED line of sight).
  const double ca = std::cos(al), sa = std::sin(al), cb = std::cos(be), sb = std::sin(be);
  math::Mat3 g;
  g << cb * ca, -r * cb * sa, -r * sb * ca,  //
      cb * sa, r * cb * ca, -r * sb * sa,     //
      -sb, 0.0, -r * cb;
  const math::Vec3 rstar{sr * sr, sigma_a_ * sigma_a_, sigma_a_ * sigma_a_};
  const math::Mat3 rk = g * rstar.asDiagonal() * g.transpose();
  const math::Mat3 s = p_.topLeftCorner<3, 3>() + rk;
  const math::Mat<6, 3> k = p_.leftCols<3>() * s.inverse();
  x_ += k * (z - x_.head<3>());
  math::Mat<6, 6> ikh = math::Mat<6, 6>::Identity();
  ikh.leftCols<3>() -= k;
  p_ = ikh * p_ * ikh.transpose() + k * rk * k.transpose();
}

void TargetTracker::update_angles(const TargetObservation& o) noexcept {
  if (!initialised_) {
    a_ << o.bearing_rad, o.elevation_rad, 0.0, 0.0;
    pa_ = p0_ * math::Mat4::Identity();
    initialised_ = true;
    t_ = o.stamp;
    last_obs_ = o;
    have_last_angles_ = true;
    return;
  }
  const double dt = math::to_seconds(o.stamp - last_obs_.stamp);
  math::Vec4 y;
  y << o.bearing_rad, o.elevation_rad, 0.0, 0.0;
  if (have_last_angles_ && dt > 0.0) {
    y[2] = math::angle_difference(o.bearing_rad, last_obs_.bearing_rad) / dt;
    y[3] = (o.elevation_rad - last_obs_.elevation_rad) / dt;
  }
  math::Vec4 innov = y - a_;
  innov[0] = math::angle_difference(y[0], a_[0]);  // asin(sin(·)) in the thesis's code
  const math::Vec4 rdiag{sigma_a_ * sigma_a_, sigma_a_ * sigma_a_, rate_var_, rate_var_};
  const math::Mat4 s = pa_ + math::Mat4(rdiag.asDiagonal());
  const math::Mat4 k = pa_ * s.inverse();
  a_ += k * innov;
  a_[0] = math::wrap_pi(a_[0]);
  const math::Mat4 ikh = math::Mat4::Identity() - k;
  pa_ = ikh * pa_ * ikh.transpose() + k * rdiag.asDiagonal() * k.transpose();
  last_obs_ = o;
}

void TargetTracker::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  while (!queue_.empty()) {
    const TargetObservation o = queue_.front();
    queue_.pop();
    if (initialised_) predict_to(o.stamp);
    if (mode_ == Mode::RangeAngle) update_cartesian(o);
    else update_angles(o);
  }
  if (initialised_) predict_to(now);
  if (initialised_ && mode_ == Mode::RangeAngle && turn_tau_s_ > 0.0) update_turn_rate(now);
  set_health(initialised_ ? HealthLevel::Ok : HealthLevel::Degraded, initialised_ ? "" : "tracker.no_contact", now);
}

void TargetTracker::update_turn_rate(math::Time now) noexcept {
  // The course of the filtered velocity, differenced between updates and low-passed; below
  // kTurnMinSpeed_mps the course is noise, and the rate decays to a straight line.
  const double dt = have_turn_course_ ? math::to_seconds(now - turn_time_) : 0.0;
  const double speed = x_.segment<2>(3).norm();
  if (speed < kTurnMinSpeed_mps) {
    if (dt > 0.0) turn_rate_ *= std::exp(-dt / turn_tau_s_);
    have_turn_course_ = false;
    return;
  }
  const double course = std::atan2(x_(4), x_(3));
  if (have_turn_course_ && dt > 0.0) {
    const double r = std::clamp(math::angle_difference(course, turn_course_) / dt, -kMaxTurnRate_rps, kMaxTurnRate_rps);
    turn_rate_ += (1.0 - std::exp(-dt / turn_tau_s_)) * (r - turn_rate_);
  }
  if (!have_turn_course_ || dt > 0.0) turn_course_ = course, turn_time_ = now, have_turn_course_ = true;
}

void TargetTracker::do_snapshot(StateWriter& out) const {
  out.put(initialised_), out.put(t_), out.put_matrix(x_), out.put_matrix(p_), out.put_matrix(a_), out.put_matrix(pa_);
  out.put(have_last_angles_), out.put(last_obs_.stamp), out.put(last_obs_.range_m), out.put(last_obs_.bearing_rad);
  out.put(last_obs_.elevation_rad), out.put_matrix(last_obs_.own_pos_ned_m);
  out.put(turn_rate_), out.put(have_turn_course_), out.put(turn_course_), out.put(turn_time_);
}

RestoreResult TargetTracker::do_restore(StateReader& in) noexcept {
  const bool initialised = in.flag();
  const math::Time t = in.time();
  math::Vec<6> x;
  math::Mat<6, 6> p;
  math::Vec4 a;
  math::Mat4 pa;
  in.matrix(x), in.matrix(p), in.matrix(a), in.matrix(pa);
  const bool have_last = in.flag();
  TargetObservation last;
  last.stamp = in.time();
  last.range_m = in.real();  // NaN: an angles-only observation
  last.bearing_rad = in.real();
  last.elevation_rad = in.real();
  in.matrix(last.own_pos_ned_m);
  const double turn_rate = in.real();
  const bool have_turn_course = in.flag();
  const double turn_course = in.real();
  const math::Time turn_time = in.time();
  bool fits = std::isfinite(turn_rate) && std::isfinite(turn_course);
  fits = fits && x.allFinite() && p.allFinite() && a.allFinite() && pa.allFinite() && last.own_pos_ned_m.allFinite();
  for (int i = 0; i < 6; ++i) fits = fits && p(i, i) >= 0.0;
  for (int i = 0; i < 4; ++i) fits = fits && pa(i, i) >= 0.0;
  if (!fits) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  initialised_ = initialised, t_ = t, x_ = x, p_ = p, a_ = a, pa_ = pa;
  have_last_angles_ = have_last, last_obs_ = last;
  turn_rate_ = turn_rate, have_turn_course_ = have_turn_course, turn_course_ = turn_course, turn_time_ = turn_time;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
