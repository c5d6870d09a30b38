#include "gannet/tasks/docking_guidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gannet/math/angles.hpp"
#include "gannet/tasks/dlqr.hpp"

namespace gannet::tasks {

const ParamSchema& DockingGuidance::static_schema() {
  static const ParamSchema schema{
      {"side", ParamType::Text, "", std::string("starboard"), std::nullopt, std::nullopt,
       "side of the platform to dock on: port or starboard"},
      {"law", ParamType::Text, "", std::string("lqr"), std::nullopt, std::nullopt,
       "lqr (seed 002's three-stage LQR) or constant_bearing (the same stages, a velocity law)"},
      {"course_min_speed_mps", ParamType::Real, "m/s", 0.3, 0.0, 10.0,
       "below this estimated platform speed its course (the goals' frame) is held: a slow vessel's estimated course is noise"},
      {"cb_bandwidth_per_s", ParamType::Real, "1/s", 0.1, 0.001, 10.0,
       "constant_bearing: rate the goal error decays at near the goal (U_a / Δ)"},
      {"cb_integral_per_s2", ParamType::Real, "1/s^2", 0.0025, 0.0, 1.0,
       "constant_bearing: integral gain on the goal error (bw^2/4, critically damped), so a steady error of the velocity flown "
       "(the current estimate's, the speed loop's) is taken out instead of holding the vehicle off the goal; 0 = none"},
      {"cb_integral_zone_m", ParamType::Real, "m", 10.0, 0.0, 1000.0,
       "constant_bearing: the integral runs only while the goal error is below this (not on the way in)"},
      {"cb_bias_limit_mps", ParamType::Real, "m/s", 0.5, 0.0, 10.0, "constant_bearing: bound on the integral's velocity"},
      {"course_rate_time_s", ParamType::Real, "s", 10.0, 0.1, 1000.0,
       "time constant of the platform's estimated turn rate, with which a goal off the platform is led (ω × offset)"},
      {"turn_gain_per_s", ParamType::Real, "1/s", 0.0, 0.0, 10.0,
       "with a turn-rate curve (a vehicle's heading loop): the speed asked is at most the fastest at which the hull can "
       "turn at this x the heading error (a hull unstable at speed loses the heading in a turn near full speed); 0 = no limit"},
      {"approach_turn_limit", ParamType::Boolean, "", false, std::nullopt, std::nullopt,
       "with a turn-rate curve: the approach goal's offset from a turning platform is shortened (to the alongside "
       "distance at most) so that it moves no faster than the speed at which the hull sustains her turn rate "
       "(times approach_turn_margin)"},
      {"approach_turn_margin", ParamType::Real, "1", 1.25, 1.0, 10.0,
       "approach_turn_limit: the hull's sustained rate at the goal's speed is at least this times her turn rate (the "
       "rest for the heading loop's corrections)"},
      {"speed_law", ParamType::Text, "", std::string("lqr"), std::nullopt, std::nullopt,
       "lqr (surge acceleration from the LQR, stage speed as a limit) or thesis (stage speed held)"},
      {"astern_m", ParamType::Real, "m", 10.0, 0.0, 1000.0, "stage 1 goal: distance astern of the platform"},
      {"approach_lateral_m", ParamType::Real, "m", 20.0, 0.0, 1000.0, "stage 1 goal: lateral offset"},
      {"alongside_m", ParamType::Real, "m", 5.0, 0.0, 1000.0, "stage 2 goal: lateral offset abeam"},
      {"contact_lateral_m", ParamType::Real, "m", 0.0, 0.0, 100.0, "docking point: lateral offset abeam (0 = the tracked point)"},
      {"approach_speed_margin_mps", ParamType::Real, "m/s", 2.0, 0.0, 20.0, "stage 1 speed above the platform's"},
      {"alongside_speed_margin_mps", ParamType::Real, "m/s", 1.0, 0.0, 20.0, "stage 2 speed above the platform's"},
      {"final_speed_margin_mps", ParamType::Real, "m/s", 0.1, 0.0, 20.0, "stage 3 speed above the platform's"},
      {"approach_switch_m", ParamType::Real, "m", 3.0, 0.01, 100.0, "stage 1 → 2 when the goal error is below this"},
      {"alongside_switch_m", ParamType::Real, "m", 1.0, 0.01, 100.0, "stage 2 → 3 when the goal error is below this"},
      {"dock_radius_m", ParamType::Real, "m", 0.2, 0.01, 10.0, "stage 3 → docked inside this distance of the docking point"},
      {"dock_relative_speed_mps", ParamType::Real, "m/s", 0.2, 0.01, 10.0, "... and below this relative speed"},
      {"dock_dwell_s", ParamType::Real, "s", 0.0, 0.0, 600.0,
       "stage 3 → docked only once both docking conditions have held this long (0 = at once, as seed 002)"},
      {"undock_distance_m", ParamType::Real, "m", 2.0, 0.05, 100.0, "docked → stage 3 beyond this distance"},
      {"final_fallback_m", ParamType::Real, "m", 0.0, 0.0, 1000.0,
       "stage 3 → stage 2 beyond this goal error (0 = never): the final approach's 0.1 m/s margin cannot bring back a "
       "vehicle set off by more than it"},
      {"retry_distance_m", ParamType::Real, "m", 40.0, 1.0, 1e4,
       "stage 2/3 → stage 1 beyond this goal error (above the 18 m jump of the goal at the stage 1 → 2 switch)"},
      {"max_turn_rate_rps", ParamType::Real, "rad/s", 0.5, 0.01, 10.0, "bound on |(q, r)|"},
      {"max_speed_mps", ParamType::Real, "m/s", 5.0, 0.1, 50.0, "the docking vehicle's top speed"},
      {"min_speed_mps", ParamType::Real, "m/s", 0.3, 0.0, 50.0, "lowest speed demand (steerage)"},
      {"speed_lag_per_s", ParamType::Real, "1/s", 0.5, 0.01, 100.0, "k of the vehicle's speed response u' = k (u_d - u)"},
      {"lqr_period_s", ParamType::Real, "s", 1.0, 0.01, 100.0, "discretisation period of the LQR design"},
      {"control_weight", ParamType::Real, "1", 0.1, 1e-6, 1e6, "R = weight * I (seed 002: 0.1)"},
  };
  return schema;
}

math::Diagnostics DockingGuidance::do_validate(const ParamSet& p) const {
  math::Diagnostics d;
  const std::string side = param_text(p, "side", "starboard");
  if (side != "port" && side != "starboard") {
    d.push_back({"dock.side", "/side", "side must be port or starboard, not \"" + side + "\"", {}});
  }
  const std::string guidance = param_text(p, "law", "lqr");
  if (guidance != "lqr" && guidance != "constant_bearing") {
    d.push_back({"dock.law", "/law", "law must be lqr or constant_bearing, not \"" + guidance + "\"", {}});
  }
  const std::string law = param_text(p, "speed_law", "lqr");
  if (law != "lqr" && law != "thesis") {
    d.push_back({"dock.speed_law", "/speed_law", "speed_law must be lqr or thesis, not \"" + law + "\"", {}});
  }
  if (param_real(p, "min_speed_mps", 0.3) > param_real(p, "max_speed_mps", 5.0)) {
    d.push_back({"dock.speed_range", "/min_speed_mps", "min_speed_mps exceeds max_speed_mps", {}});
  }
  return d;
}

void DockingGuidance::do_configure(const ParamSet& p) {
  side_ = param_text(p, "side", "starboard") == "port" ? -1.0 : 1.0;
  thesis_speed_ = param_text(p, "speed_law", "lqr") == "thesis";
  constant_bearing_ = param_text(p, "law", "lqr") == "constant_bearing";
  cb_bandwidth_ = param_real(p, "cb_bandwidth_per_s", cb_bandwidth_);
  course_min_speed_ = param_real(p, "course_min_speed_mps", course_min_speed_);
  cb_integral_ = param_real(p, "cb_integral_per_s2", cb_integral_);
  cb_zone_m_ = param_real(p, "cb_integral_zone_m", cb_zone_m_);
  cb_bias_limit_ = param_real(p, "cb_bias_limit_mps", cb_bias_limit_);
  course_rate_tau_s_ = param_real(p, "course_rate_time_s", course_rate_tau_s_);
  turn_gain_ = param_real(p, "turn_gain_per_s", turn_gain_);
  approach_turn_limit_ = param_bool(p, "approach_turn_limit", approach_turn_limit_);
  approach_turn_margin_ = param_real(p, "approach_turn_margin", approach_turn_margin_);
  astern_m_ = param_real(p, "astern_m", astern_m_);
  lateral1_m_ = param_real(p, "approach_lateral_m", lateral1_m_);
  lateral2_m_ = param_real(p, "alongside_m", lateral2_m_);
  contact_m_ = param_real(p, "contact_lateral_m", contact_m_);
  margin_[0] = param_real(p, "approach_speed_margin_mps", margin_[0]);
  margin_[1] = param_real(p, "alongside_speed_margin_mps", margin_[1]);
  margin_[2] = margin_[3] = param_real(p, "final_speed_margin_mps", margin_[2]);
  switch1_m_ = param_real(p, "approach_switch_m", switch1_m_);
  switch2_m_ = param_real(p, "alongside_switch_m", switch2_m_);
  dock_radius_m_ = param_real(p, "dock_radius_m", dock_radius_m_);
  dock_speed_mps_ = param_real(p, "dock_relative_speed_mps", dock_speed_mps_);
  dwell_s_ = param_real(p, "dock_dwell_s", dwell_s_);
  fallback_m_ = param_real(p, "final_fallback_m", fallback_m_);
  undock_m_ = param_real(p, "undock_distance_m", undock_m_);
  retry_m_ = param_real(p, "retry_distance_m", retry_m_);
  max_rate_ = param_real(p, "max_turn_rate_rps", max_rate_);
  max_speed_ = param_real(p, "max_speed_mps", max_speed_);
  min_speed_ = param_real(p, "min_speed_mps", min_speed_);
  lag_ = param_real(p, "speed_lag_per_s", lag_);
  math::Mat<6, 6> f;
  math::Mat<6, 3> h;
  double_integrator_3d(param_real(p, "lqr_period_s", 1.0), f, h);
  const math::Mat3 r = param_real(p, "control_weight", 0.1) * math::Mat3::Identity();
  // Position : velocity weights of seed 002 ch. V: 1 : 1 (×500), 1 : 50, 1 : 500.
  const double pos_w[4] = {500.0, 500.0, 10.0, 1.0};
  for (int s = 0; s < 4; ++s) {
    math::Vec<6> q;
    q << pos_w[s], pos_w[s], pos_w[s], 500.0, 500.0, 500.0;
    k_[s] = solve_dlqr<6, 3>(f, h, q.asDiagonal(), r).gain;
  }
}

double DockingGuidance::turn_limited_speed_mps(double heading_error_rad) const noexcept {
  return std::max(min_speed_, turn_curve_.turn_limited_speed(turn_gain_, heading_error_rad, TurnRateCurve::Beyond::FastestTurn));
}

void DockingGuidance::do_start(math::Time now) noexcept {
  stage_ = Stage::Approach;
  have_platform_ = false;
  done_raised_ = false;
  retries_ = 0;
  err_.setZero();
  bias_.setZero();
  held_s_ = 0.0;
  held_err_.setZero();
  course_rate_ = 0.0;
  have_rate_course_ = false;
  cmd_ = {now};
}

double DockingGuidance::course_of(const math::Vec3& vel) const noexcept {
  // A platform barely moving gives no usable course: keep the last one.
  if (vel.head<2>().norm() > course_min_speed_) last_course_ = std::atan2(vel.y(), vel.x());
  return last_course_;
}

math::Vec3 DockingGuidance::goal_for(Stage s, const math::Vec3& pos, double course) const noexcept {
  const math::Vec3 ahead{std::cos(course), std::sin(course), 0.0};
  const math::Vec3 right{-std::sin(course), std::cos(course), 0.0};
  switch (s) {
    case Stage::Approach: {
      const math::Vec3 r = -astern_m_ * ahead + side_ * lateral1_m_ * right;
      if (!approach_turn_limit_ || course_rate_ == 0.0) return pos + r;
      // The goal moves at v_p + k ω × r: the largest k ≤ 1 with that speed within what the hull
      // sustains at her rate, |v_p + k w| = u (the larger root of a k² + b k + c = 0), not
      // nearer her than the alongside goal.
      const double u = turn_curve_.fastest_speed_sustaining(approach_turn_margin_ * course_rate_);
      const math::Vec3 w = course_rate_ * math::Vec3{-r.y(), r.x(), 0.0};
      const double a = w.squaredNorm(), b = 2.0 * platform_vel_.dot(w), c = platform_vel_.squaredNorm() - u * u;
      const double k_min = lateral1_m_ > 0.0 ? std::min(1.0, lateral2_m_ / lateral1_m_) : 1.0;
      double k = 1.0;
      if (std::isfinite(u) && a > 0.0 && a + b + c > 0.0) {
        const double disc = b * b - 4.0 * a * c;
        k = disc >= 0.0 ? (-b + std::sqrt(disc)) / (2.0 * a) : k_min;
      }
      return pos + std::clamp(k, k_min, 1.0) * r;
    }
    case Stage::Alongside:
      return pos + side_ * lateral2_m_ * right;
    case Stage::Final:
    case Stage::Docked:
      break;
  }
  return pos + side_ * contact_m_ * right;
}

math::Vec3 DockingGuidance::docking_point(const math::Vec3& platform_pos, const math::Vec3& platform_vel) const noexcept {
  const double saved = last_course_;
  const math::Vec3 p = goal_for(Stage::Final, platform_pos, course_of(platform_vel));
  last_course_ = saved;
  return p;
}

void DockingGuidance::update_course_rate(double dt_s) noexcept {
  // The platform's turn rate from its estimated course, only while that course is measured
  // (above course_min_speed_mps); it decays to 0 while the course is held.
  if (dt_s <= 0.0) return;
  const double a = 1.0 - std::exp(-dt_s / course_rate_tau_s_);
  if (platform_vel_.head<2>().norm() > course_min_speed_) {
    const double c = std::atan2(platform_vel_.y(), platform_vel_.x());
    if (have_rate_course_) {
      const double r = std::clamp(math::angle_difference(c, rate_course_) / dt_s, -kMaxCourseRate_rps, kMaxCourseRate_rps);
      course_rate_ += a * (r - course_rate_);
    }
    rate_course_ = c;
    have_rate_course_ = true;
  } else {
    course_rate_ -= a * course_rate_;
    have_rate_course_ = false;
  }
}

void DockingGuidance::do_update(math::Time now, math::Duration dt) noexcept {
  cmd_ = {now};
  if (!have_platform_) {
    set_health(HealthLevel::Degraded, "dock.no_platform", now);
    return;
  }
  const double dt_s = std::chrono::duration<double>(dt).count();
  update_course_rate(dt_s);
  const double course = course_of(platform_vel_);
  const math::Vec3 own_vel = own_.speed_mps * math::body_x_ned(own_.heading_rad, own_.pitch_rad);
  const math::Vec3 ev = platform_vel_ - own_vel;
  err_ = goal_for(stage_, platform_pos_, course) - own_.pos_ned_m;
  // Explicit stage switching (see the class comment); at most one transition per period.
  const Stage before = stage_;
  const double dist = err_.norm();
  switch (stage_) {
    case Stage::Approach:
      if (dist < switch1_m_) stage_ = Stage::Alongside;
      break;
    case Stage::Alongside:
      if (dist < switch2_m_) stage_ = Stage::Final;
      else if (dist > retry_m_) stage_ = Stage::Approach;
      break;
    case Stage::Final:
      // Held for dock_dwell_s: one sample inside both bounds is a swing through the point as
      // often as a match of the platform's motion.
      if (dwell_s_ <= 0.0) {
        if (dist < dock_radius_m_ && ev.norm() < dock_speed_mps_) stage_ = Stage::Docked;
      } else {
        // The relative speed over the dwell from the goal error's change, not the own
        // velocity estimate: the error is the measured relative geometry, while a velocity
        // estimate can carry a bias of the docking tolerance's size (DELFIM's complementary
        // filter reads 0.1–0.3 m/s fast alongside, docs/validation.md).
        if (dist >= dock_radius_m_) held_s_ = 0.0, held_err_ = err_;
        else if (held_s_ <= 0.0) held_s_ = 1e-9, held_err_ = err_;
        else held_s_ += dt_s;
        const bool slow = (err_ - held_err_).norm() < dock_speed_mps_ * held_s_;
        if (dist < dock_radius_m_ && held_s_ >= dwell_s_ && slow) stage_ = Stage::Docked;
        else if (held_s_ >= dwell_s_ && !slow) held_s_ = 0.0;  // swinging through: start again
      }
      if (stage_ == Stage::Final && dist > retry_m_) stage_ = Stage::Approach;
      else if (stage_ == Stage::Final && fallback_m_ > 0.0 && dist > fallback_m_) stage_ = Stage::Alongside;
      break;
    case Stage::Docked:
      if (dist > undock_m_) stage_ = Stage::Final;
      break;
  }
  if (stage_ != before) err_ = goal_for(stage_, platform_pos_, course) - own_.pos_ned_m;
  if (stage_ == Stage::Approach && before != Stage::Approach) {
    ++retries_;
    set_health(HealthLevel::Degraded, "dock.retry", now);
  } else if (stage_ == Stage::Final && before == Stage::Docked) {
    set_health(HealthLevel::Degraded, "dock.lost", now);
  } else if (stage_ == Stage::Docked) {
    set_health(HealthLevel::Ok, "", now);
  }
  if (stage_ == Stage::Docked && !done_raised_) {
    done_raised_ = true;
    raise(TaskEventKind::Done, now, "dock.docked");
  }

  const int si = static_cast<int>(stage_) - 1;
  if (constant_bearing_) {
    const double ua = std::max(margin_[si], 1e-3);
    const double delta = ua / cb_bandwidth_;
    // The goal is a point of the platform's frame: it moves with the platform's velocity plus
    // its turn carrying the goal's offset round (ω × r, ω positive clockwise from above).
    const math::Vec3 offset = err_ + own_.pos_ned_m - platform_pos_;
    const math::Vec3 goal_vel = platform_vel_ + course_rate_ * math::Vec3{-offset.y(), offset.x(), 0.0};
    // Integral of the error near the goal: what the vehicle flies over the ground differs from
    // what it is asked (the current estimate's error, the speed loop's), and the law's
    // correction alone is capped at the stage's margin (0.1 m/s in the final approach).
    // It is kept in the platform's frame (ahead, right): alongside, the vehicle heads as she
    // does, and the steady errors of its heading and speed loops turn with her.
    const double cc = std::cos(course), sc = std::sin(course);
    if (cb_integral_ > 0.0 && dt_s > 0.0 && err_.norm() < cb_zone_m_) {
      bias_ += cb_integral_ * dt_s * math::Vec3{cc * err_.x() + sc * err_.y(), -sc * err_.x() + cc * err_.y(), 0.0};
      if (const double n = bias_.norm(); n > cb_bias_limit_) bias_ *= cb_bias_limit_ / n;
    } else if (dt_s > 0.0) {
      // Out of the zone the integral is no longer the error it learnt: held, it would push the
      // vehicle away at more than the final stage's margin. It fades instead.
      bias_ *= std::exp(-dt_s * cb_bandwidth_);
    }
    const math::Vec3 bias_ned{cc * bias_.x() - sc * bias_.y(), sc * bias_.x() + cc * bias_.y(), 0.0};
    math::Vec3 vd = goal_vel + bias_ned + ua / std::sqrt(err_.squaredNorm() + delta * delta) * err_;
    if (const double n = vd.norm(); n > max_speed_) vd *= max_speed_ / n;
    cmd_.valid = true;
    cmd_.has_velocity = true;
    cmd_.velocity_ned_mps = vd;
    cmd_.speed_mps = vd.norm();
    // Alongside a turning platform the demand turns with her: the heading loop's feed-forward.
    cmd_.yaw_rate_rps = course_rate_;
    return;
  }
  const math::Mat3 c = math::ned_to_body_3d(own_.heading_rad, own_.pitch_rad);
  double ax = 0.0;
  const double v = std::max(own_.speed_mps, std::max(min_speed_, 0.1));
  const math::Vec2 u = intercept::lqr(k_[si], c * err_, c * ev, v, max_rate_, &ax);
  const double platform_speed = platform_vel_.norm();
  const double cap = std::min(max_speed_, platform_speed + margin_[si]);
  cmd_.valid = true;
  cmd_.yaw_rate_rps = u.x();
  cmd_.pitch_rate_rps = -u.y();
  cmd_.speed_mps = thesis_speed_ ? cap : std::clamp(own_.speed_mps + ax / lag_, std::min(min_speed_, cap), cap);
}

void DockingGuidance::do_snapshot(StateWriter& out) const {
  out.put(static_cast<int>(stage_)), out.put(retries_), out.put(done_raised_), out.put(last_course_);
  out.put(have_platform_), out.put_matrix(platform_pos_), out.put_matrix(platform_vel_), out.put_matrix(err_);
  out.put_matrix(bias_), out.put(held_s_), out.put_matrix(held_err_);
  out.put(course_rate_), out.put(rate_course_), out.put(have_rate_course_);
}

RestoreResult DockingGuidance::do_restore(StateReader& in) noexcept {
  const auto stage = static_cast<Stage>(in.integer(static_cast<int>(Stage::Approach), static_cast<int>(Stage::Docked)));
  const int retries = static_cast<int>(in.integer(0, 1 << 30));
  const bool done_raised = in.flag();
  const double last_course = in.real();
  const bool have_platform = in.flag();
  math::Vec3 pos, vel, err;
  in.matrix(pos), in.matrix(vel), in.matrix(err);
  math::Vec3 bias;
  in.matrix(bias);
  const double held = in.real();
  math::Vec3 held_err;
  in.matrix(held_err);
  const double course_rate = in.real(), rate_course = in.real();
  const bool have_rate_course = in.flag();
  if (!std::isfinite(last_course) || !pos.allFinite() || !vel.allFinite() || !err.allFinite() || !bias.allFinite() ||
      !std::isfinite(course_rate) || !std::isfinite(rate_course))
    in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  stage_ = stage, retries_ = retries, done_raised_ = done_raised, last_course_ = last_course;
  have_platform_ = have_platform, platform_pos_ = pos, platform_vel_ = vel, err_ = err;
  bias_ = bias, held_s_ = std::isfinite(held) && held_err.allFinite() ? held : 0.0, held_err_ = held_err;
  course_rate_ = course_rate, rate_course_ = rate_course, have_rate_course_ = have_rate_course;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
