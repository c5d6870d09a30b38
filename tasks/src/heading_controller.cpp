#include "gannet/tasks/heading_controller.hpp"

#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

const ParamSchema& HeadingController::static_schema() {
  static const ParamSchema schema{
      {"bandwidth_low_rps", ParamType::Real, "rad/s", 0.25, 0.01, 5.0, "closed-loop natural frequency at rest"},
      {"bandwidth_high_rps", ParamType::Real, "rad/s", 0.45, 0.01, 5.0,
       "closed-loop natural frequency at schedule_speed_mps and above"},
      {"schedule_speed_mps", ParamType::Real, "m/s", 1.5, 0.05, 20.0, "speed at which the high bandwidth applies"},
      {"damping_ratio", ParamType::Real, "1", 0.9, 0.3, 0.99, "closed-loop damping ratio of the dominant pair"},
      {"max_turn_rate_rps", ParamType::Real, "rad/s", 0.15, 0.01, 5.0,
       "rate limit of the heading reference (large steps become constant-rate turns)"},
      {"reference_bandwidth_rps", ParamType::Real, "rad/s", 0.25, 0.01, 10.0,
       "the heading reference approaches the setpoint at this rate inside the rate limit"},
      {"integral_time_s", ParamType::Real, "s", 30.0, 1.0, 1e4, "integral time Ti (ki = kp / Ti)"},
      {"integral_zone_rad", ParamType::Real, "rad", 0.1, 0.0, 3.2, "the integrator runs only while |error| is below this"},
      {"integral_limit_nm", ParamType::Real, "N*m", 100.0, 0.0, 1e5, "bound on the integral term's moment"},
      {"max_yaw_moment_nm", ParamType::Real, "N*m", 0.0, 0.0, 1e6,
       "output limit; 0 = full differential thrust, (max ahead + max astern) * B / 2"},
  };
  return schema;
}

HeadingController::HeadingController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept
    : hull_(hull), thrusters_(thrusters) {}

math::Diagnostics HeadingController::do_validate(const ParamSet& p) const {
  if (param_real(p, "bandwidth_high_rps", 0) < param_real(p, "bandwidth_low_rps", 0)) {
    return {{"heading.schedule", "/bandwidth_high_rps", "bandwidth_high_rps must not be below bandwidth_low_rps", {}}};
  }
  return {};
}

void HeadingController::do_configure(const ParamSet& p) {
  w_low_ = param_real(p, "bandwidth_low_rps", w_low_);
  w_high_ = param_real(p, "bandwidth_high_rps", w_high_);
  sched_speed_ = param_real(p, "schedule_speed_mps", sched_speed_);
  zeta_ = param_real(p, "damping_ratio", zeta_);
  ti_s_ = param_real(p, "integral_time_s", ti_s_);
  max_rate_ = param_real(p, "max_turn_rate_rps", max_rate_);
  ref_bw_ = param_real(p, "reference_bandwidth_rps", ref_bw_);
  int_limit_nm_ = param_real(p, "integral_limit_nm", int_limit_nm_);
  zone_rad_ = param_real(p, "integral_zone_rad", zone_rad_);
  const double limit = param_real(p, "max_yaw_moment_nm", 0.0);
  max_yaw_nm_ = limit > 0.0 ? limit
                            : (thrusters_.max_forward_n + thrusters_.max_reverse_n) * 0.5 * hull_.thruster_separation_m;
}

HeadingController::Gains HeadingController::gains_at(double surge_mps) const noexcept {
  const double u = std::abs(surge_mps);
  const double f = std::clamp(u / sched_speed_, 0.0, 1.0);
  const double w = w_low_ + (w_high_ - w_low_) * f;
  const double z = zeta_;
  // Linearised sway–yaw model at surge u (REFERENCE.md §2.1, v = r = 0):
  //   v̇ = −α v − (m11 u / m22) r,   ṙ = ((m11 − m22) u / m33) v − (dr / m33) r + N / m33,
  // whose coupling product g = m11 (m22 − m11) u² / (m22 m33) makes a hull with m22 > m11
  // directionally unstable at speed: a PD designed on the yaw axis alone goes unstable.
  // With N = −kp ψ − kd r the closed loop is s³ + (c1 + α) s² + (c0 + α c1 − g) s + α c0,
  // c0 = kp / m33, c1 = (dr + kd) / m33. Matching (s + a)(s² + 2ζω s + ω²) gives the
  // third pole a below, always > 0, and reduces to the decoupled design when u = 0 (a = α).
  const double alpha = hull_.dv / hull_.m22_kg;
  const double g = hull_.m11_kg * (hull_.m22_kg - hull_.m11_kg) * u * u / (hull_.m22_kg * hull_.m33_kgm2);
  const double den = w * w + alpha * alpha - 2.0 * alpha * z * w;
  const double a = alpha * (1.0 + g / den);
  Gains out;
  out.kp = hull_.m33_kgm2 * a * w * w / alpha;
  out.kd = std::max(0.0, hull_.m33_kgm2 * (a + 2.0 * z * w - alpha) - hull_.dr);
  out.ki = out.kp / ti_s_;
  return out;
}

void HeadingController::do_start(math::Time now) noexcept {
  integral_ = 0.0;
  saturated_ = false;
  ref_valid_ = false;
  out_ = {now, 0.0, 0.0};
}

void HeadingController::do_update(math::Time now, math::Duration dt) noexcept {
  out_ = {now, 0.0, 0.0};
  saturated_ = false;
  if (cmd_.mode != GuidanceCommand::Mode::Setpoint || !nav_.valid) {
    integral_ = 0.0;
    ref_valid_ = false;
    const bool starved = cmd_.mode == GuidanceCommand::Mode::Setpoint;  // a setpoint but no navigation
    set_health(starved ? HealthLevel::Degraded : HealthLevel::Ok, starved ? "control.nav_invalid" : "", now);
    return;
  }
  set_health(HealthLevel::Ok, "", now);
  const double dt_s = math::to_seconds(dt);
  const Gains g = gains_at(nav_.vel_water_body_mps.x());
  // Reference model: the setpoint moving at r_ff, approached at ref_bw inside ±max_rate, so a
  // 90° step becomes a constant-rate turn the saturated hull can follow without overshoot.
  if (!ref_valid_) {
    ref_heading_ = nav_.heading_rad;  // bumpless start
    ref_valid_ = true;
  }
  const double ref_err = math::angle_difference(cmd_.heading_rad, ref_heading_);
  double ref_rate = std::clamp(cmd_.yaw_rate_ff_rps + ref_bw_ * ref_err, -max_rate_, max_rate_);
  // A long period must not step the reference past the setpoint.
  const double approach = (ref_rate - cmd_.yaw_rate_ff_rps) * dt_s;
  if (dt_s > 0.0 && approach * ref_err > 0.0 && std::abs(approach) > std::abs(ref_err)) {
    ref_rate = cmd_.yaw_rate_ff_rps + ref_err / dt_s;
  }
  ref_heading_ = math::wrap_pi(ref_heading_ + ref_rate * dt_s);
  const double e = math::angle_difference(ref_heading_, nav_.heading_rad);
  const double r_ff = ref_rate;
  // Steady turn at r_ff: yaw damping minus the Munk moment of the steady sway the turn brings
  // (the sway equation at rest, d_v(v_ss) = −m11 u r); without the second term the hull,
  // which turns itself once sway builds up, runs ahead of the reference in every turn.
  const double u = nav_.vel_water_body_mps.x();
  const double side_force = -hull_.m11_kg * u * r_ff;
  double v_ss = side_force / hull_.dv;
  for (int i = 0; i < 8; ++i) {  // Newton on the monotone cubic; converges in a few steps
    v_ss -= (math::axis_damping(hull_.dv, hull_.dv2, hull_.dv3, v_ss) - side_force) /
            math::axis_damping_slope(hull_.dv, hull_.dv2, hull_.dv3, v_ss);
  }
  const double n_ff =
      math::axis_damping(hull_.dr, hull_.dr2, hull_.dr3, r_ff) - (hull_.m11_kg - hull_.m22_kg) * u * v_ss;
  const double n_pd = g.kp * e - g.kd * (nav_.yaw_rate_rps - r_ff) + n_ff;
  const double n_unsat = n_pd + g.ki * integral_;
  // Conditional integration: hold the integrator while saturated in the error's direction.
  const bool pushing_limit = std::abs(n_unsat) >= max_yaw_nm_ && (n_unsat > 0.0) == (e > 0.0);
  // Integrate only near the reference: the integral is for steady moments, not transients.
  if (!pushing_limit && std::abs(e) < zone_rad_ && dt_s > 0.0 && g.ki > 0.0) {
    integral_ += e * dt_s;
    const double bound = int_limit_nm_ / g.ki;
    integral_ = std::clamp(integral_, -bound, bound);
  }
  const double n = n_pd + g.ki * integral_;
  out_.yaw_nm = std::clamp(n, -max_yaw_nm_, max_yaw_nm_);
  saturated_ = out_.yaw_nm != n;
}

void HeadingController::do_snapshot(StateWriter& out) const {
  out.put(ref_heading_), out.put(ref_valid_), out.put(integral_), out.put(saturated_);
}

RestoreResult HeadingController::do_restore(StateReader& in) noexcept {
  const double ref = in.real();
  const bool ref_valid = in.flag();
  const double integral = in.real();
  const bool saturated = in.flag();
  if (!std::isfinite(ref) || !std::isfinite(integral)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  ref_heading_ = ref, ref_valid_ = ref_valid, integral_ = integral, saturated_ = saturated;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
