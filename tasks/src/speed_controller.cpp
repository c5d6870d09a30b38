#include "gannet/tasks/speed_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

const ParamSchema& SpeedController::static_schema() {
  static const ParamSchema schema{
      {"bandwidth_rps", ParamType::Real, "rad/s", 0.3, 0.01, 10.0, "closed-loop bandwidth of the speed loop"},
      {"integral_time_s", ParamType::Real, "s", 20.0, 0.5, 1e4, "integral time Ti (ki = kp / Ti)"},
      {"max_accel_mps2", ParamType::Real, "m/s^2", 0.2, 0.001, 10.0, "slew limit of the speed reference"},
      {"brake_decel_mps2", ParamType::Real, "m/s^2", 0.5, 0.001, 10.0,
       "how fast the speed reference falls when the guidance brakes (a hold coming to rest)"},
      {"integral_limit_n", ParamType::Real, "N", 100.0, 0.0, 1e5, "bound on the integral term's force"},
      {"stem_current_in_turns", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "turn first: the speed the heading error's cosine holds back is replaced by the surge that stems the "
       "estimated current along the bow, so a turn in place does not drift with the current"},
      {"turn_limit_gain_per_s", ParamType::Real, "1/s", 0.25, 0.0, 10.0,
       "turn first: no faster than the speed at which the hull sustains this gain × the heading error (the heading "
       "loop's turn-rate curve; 0: no such limit)"},
  };
  return schema;
}

SpeedController::SpeedController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept
    : hull_(hull), thrusters_(thrusters) {}

void SpeedController::do_configure(const ParamSet& p) {
  w_ = param_real(p, "bandwidth_rps", w_);
  ti_s_ = param_real(p, "integral_time_s", ti_s_);
  max_accel_ = param_real(p, "max_accel_mps2", max_accel_);
  brake_decel_ = param_real(p, "brake_decel_mps2", brake_decel_);
  int_limit_n_ = param_real(p, "integral_limit_n", int_limit_n_);
  stem_ = param_bool(p, "stem_current_in_turns", stem_);
  turn_gain_ = param_real(p, "turn_limit_gain_per_s", turn_gain_);
}

double SpeedController::turn_limited_speed_mps(double heading_error_rad) const noexcept {
  // A turn sharper than the hull makes at any speed is made in place: a capture wants the least
  // ground covered while it turns, not the fastest turn.
  return turn_curve_.turn_limited_speed(turn_gain_, heading_error_rad, TurnRateCurve::Beyond::InPlace);
}

void SpeedController::do_start(math::Time now) noexcept {
  integral_ = 0.0;
  ref_init_ = false;
  u_ref_ = 0.0;
  saturated_ = false;
  out_ = {now, 0.0, 0.0};
}

void SpeedController::do_update(math::Time now, math::Duration dt) noexcept {
  out_ = {now, 0.0, 0.0};
  saturated_ = false;
  const bool setpoint = cmd_.mode == GuidanceCommand::Mode::Setpoint;
  if (!setpoint || !nav_.valid) {
    integral_ = 0.0;
    ref_init_ = false;
    set_health(setpoint ? HealthLevel::Degraded : HealthLevel::Ok, setpoint ? "control.nav_invalid" : "", now);
    return;
  }
  set_health(HealthLevel::Ok, "", now);
  const double dt_s = math::to_seconds(dt);
  const double u = nav_.vel_water_body_mps.x();
  if (!ref_init_) {
    u_ref_ = u;  // bumpless start from the present speed
    ref_init_ = true;
  }
  double demand = cmd_.speed_mps;
  if (cmd_.turn_first) {
    const double e = math::angle_difference(cmd_.heading_rad, nav_.heading_rad);
    const double f = std::clamp(std::cos(e), 0.0, 1.0);
    // No faster than the hull can make the turn still asked: on a hull that is directionally
    // unstable at speed the sustainable turn rate falls with speed (Morvarid 0.15 rad/s up to
    // 1.2 m/s, 0.082 at 1.5), and a leg captured at speed with the turn unfinished drifts off
    // while it finishes it.
    demand = std::min(cmd_.speed_mps * f, turn_limited_speed_mps(e));
    // A turn in place drifts with the current for as long as it lasts (c Δ / r whatever the
    // speed): where the factor holds the speed back, the surge through the water that cancels
    // the current's component along the bow takes its place, so the vehicle turns over the
    // ground, not the water (docs/validation.md, "Track: turning at low speed").
    if (stem_ && nav_.current_valid && cmd_.speed_mps > 0.0) {
      const double along = nav_.current_ned_mps.dot(math::Vec2{std::cos(nav_.heading_rad), std::sin(nav_.heading_rad)});
      demand += (1.0 - f) * std::clamp(-along, -cmd_.speed_mps, cmd_.speed_mps);
    }
  }
  const double decel = cmd_.brake ? brake_decel_mps2() : max_accel_;
  const double step = std::clamp(demand - u_ref_, -decel * dt_s, max_accel_ * dt_s);
  u_ref_ += step;
  const double accel_ref = dt_s > 0.0 ? step / dt_s : 0.0;
  const double kp = std::max(0.0, hull_.m11_kg * w_ - hull_.du);
  const double ki = kp / ti_s_;
  const double e = u_ref_ - u;
  const double x_ff = math::axis_damping(hull_.du, hull_.du2, hull_.du3, u_ref_) + hull_.m11_kg * accel_ref;
  const double x_max = 2.0 * thrusters_.max_forward_n;
  const double x_min = -2.0 * thrusters_.max_reverse_n;
  const double x_unsat = x_ff + kp * e + ki * integral_;
  const bool pushing_limit = (x_unsat >= x_max && e > 0.0) || (x_unsat <= x_min && e < 0.0);
  if (!pushing_limit && dt_s > 0.0 && ki > 0.0) {
    integral_ = std::clamp(integral_ + e * dt_s, -int_limit_n_ / ki, int_limit_n_ / ki);
  }
  const double x = x_ff + kp * e + ki * integral_;
  out_.surge_n = std::clamp(x, x_min, x_max);
  saturated_ = out_.surge_n != x;
}

void SpeedController::do_snapshot(StateWriter& out) const {
  out.put(u_ref_), out.put(ref_init_), out.put(integral_), out.put(saturated_);
}

RestoreResult SpeedController::do_restore(StateReader& in) noexcept {
  const double ref = in.real();
  const bool ref_init = in.flag();
  const double integral = in.real();
  const bool saturated = in.flag();
  if (!std::isfinite(ref) || !std::isfinite(integral)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  u_ref_ = ref, ref_init_ = ref_init, integral_ = integral, saturated_ = saturated;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
