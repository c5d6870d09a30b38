#include "gannet/tasks/los_guidance.hpp"

#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

const ParamSchema& LosGuidance::static_schema() {
  static const ParamSchema schema{
      switch_distance_spec(),
      arrival_radius_spec(),
      corner_radius_spec(),
      corner_turn_rate_spec(),
      corner_decel_spec(),
      stop_decel_spec(),
      speed_spec(),
      {"lookahead_m", ParamType::Real, "m", 8.0, 0.5, 500.0, "look-ahead distance Delta (the least, with lookahead_time_s)"},
      {"lookahead_time_s", ParamType::Real, "s", 8.0, 0.0, 600.0,
       "Delta grows with the speed commanded: Delta = max(lookahead_m, U * lookahead_time_s); 0 = fixed lookahead_m"},
      {"cross_track_filter_time_s", ParamType::Real, "s", 0.0, 0.0, 600.0,
       "complementary filter of the cross-track error: the estimated ground velocity across the path, corrected "
       "towards the estimated position with this time constant; 0 = the position as estimated"},
      {"integral_gain", ParamType::Real, "1", 0.25, 0.0, 5.0, "sigma: weight of the integral state (0 = plain LOS)"},
      {"integral_limit_m", ParamType::Real, "m", 20.0, 0.0, 500.0, "bound on sigma * y_int"},
      {"freeze_cross_track_m", ParamType::Real, "m", 15.0, 0.1, 1e4, "the integral holds beyond this cross-track error"},
      {"curvature_feedforward", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "feed the path curvature times speed forward as a yaw rate"},
      {"current_feedforward", ParamType::Boolean, "1", false, std::nullopt, std::nullopt,
       "crab into the navigation's estimated current (when it has one) so that the course over the ground, "
       "not the heading, is the line of sight; the integral keeps only what is left"},
      {"current_crab_limit_rad", ParamType::Real, "rad", 0.6, 0.0, 1.5,
       "largest crab angle the current feedforward asks for"},
      {"seed_integral_sigma_mps", ParamType::Real, "m/s", 0.05, 0.0, 1.0,
       "at the step's start, if the estimated current's 1 sigma is at most this, the integral starts at the crab "
       "angle the current across the path needs at the commanded speed instead of zero; 0 = off"},
  };
  return schema;
}

void LosGuidance::configure_law(const ParamSet& p) {
  lookahead_m_ = param_real(p, "lookahead_m", lookahead_m_);
  lookahead_time_s_ = param_real(p, "lookahead_time_s", lookahead_time_s_);
  filter_time_s_ = param_real(p, "cross_track_filter_time_s", filter_time_s_);
  sigma_ = param_real(p, "integral_gain", sigma_);
  limit_m_ = param_real(p, "integral_limit_m", limit_m_);
  freeze_m_ = param_real(p, "freeze_cross_track_m", freeze_m_);
  curvature_ff_ = param_bool(p, "curvature_feedforward", curvature_ff_);
  current_ff_ = param_bool(p, "current_feedforward", current_ff_);
  crab_limit_rad_ = param_real(p, "current_crab_limit_rad", crab_limit_rad_);
  seed_sigma_mps_ = param_real(p, "seed_integral_sigma_mps", seed_sigma_mps_);
}

void LosGuidance::start_law(math::Time) noexcept {
  integral_ned_.setZero();
  integral_offset_ = 0.0;
  xt_valid_ = false;
  seed_pending_ = seed_sigma_mps_ > 0.0;
}

GuidanceCommand LosGuidance::guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept {
  const math::Vec2 normal{-std::sin(p.path_angle_rad), std::cos(p.path_angle_rad)};  // starboard of the path
  // The estimate's position steps at every GPS fix, and 1/Δ turns each step into heading
  // demand that only costs differential thrust. Complementary filter: the cross-track follows
  // the estimated ground velocity across the path (smooth: Doppler and the model), and the
  // estimated position only below 1 / filter_time_s, above the path loop's U / Δ. A new
  // segment starts from the position as estimated.
  if (!xt_valid_ || p.segment != xt_segment_ || filter_time_s_ <= 0.0 || !(dt_s > 0.0)) {
    xt_filtered_m_ = p.cross_track_m;
    xt_valid_ = true;
    xt_segment_ = p.segment;
  } else {
    xt_filtered_m_ += (nav.vel_ned_mps.dot(normal) + (p.cross_track_m - xt_filtered_m_) / filter_time_s_) * dt_s;
  }
  const double e = xt_filtered_m_;
  // The path loop's time constant is Δ / U (Fossen 2011 §10.3.2: Δ from a look-ahead time).
  // Behind a heading loop that lags by τ_h it is a second-order loop with ζ = ½ √(Δ / (U τ_h)):
  // Δ = U · 2 τ_h keeps ζ ≈ 0.7 at every speed. τ_h = 1 / 0.25 rad/s, the heading reference's
  // bandwidth, gives 8 s (8 m at 1 m/s, the former fixed Δ; 12 m at 1.5 m/s). The commanded
  // speed (the path's, before the capture law), not the measured one: no sensor noise in Δ.
  const double delta = std::max(lookahead_m_, speed_ref(p) * lookahead_time_s_);
  if (seed_pending_) {
    // Once, at the step's first guidance: with the current known (the start gate waits for
    // it), the integral starts where it would settle on a straight line, σ y = Δ tan(crab),
    // crab = asin(c⊥ / U), instead of learning it from the cross-track the current makes.
    seed_pending_ = false;
    if (sigma_ > 0.0 && nav.current_valid && nav.current_sigma_mps.maxCoeff() <= seed_sigma_mps_ && speed_ref(p) > 0.05) {
      const double across = nav.current_ned_mps.dot(normal);
      const double crab = std::clamp(std::asin(std::clamp(across / speed_ref(p), -1.0, 1.0)), -crab_limit_rad_, crab_limit_rad_);
      const double bound = limit_m_ / sigma_;
      integral_ned_ = std::clamp(delta * std::tan(crab) / sigma_, -bound, bound) * normal;
    }
  }
  double y_int = normal.dot(integral_ned_);
  double e_eff = e + sigma_ * y_int;
  if (sigma_ > 0.0 && dt_s > 0.0 && std::abs(e) <= freeze_m_) {
    const double y_dot = delta * e / (delta * delta + e_eff * e_eff);
    double y_new = y_int + y_dot * dt_s;
    const double bound = limit_m_ / sigma_;
    y_new = y_new > bound ? bound : (y_new < -bound ? -bound : y_new);
    integral_ned_ += (y_new - y_int) * normal;
    y_int = y_new;
    e_eff = e + sigma_ * y_int;
  }
  integral_offset_ = sigma_ * y_int;
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Setpoint;
  // The line of sight is the course to make good over the ground. Through a current c the
  // heading that makes it is χ − asin(c⊥ / U), U the speed through the water (the one
  // commanded: no sensor noise in it) and c⊥ the current across the course, positive to
  // starboard (math/frames.hpp). Without it the integral has to learn the crab angle on every
  // new leg and in every capture (it starts from zero each step), and while it does the
  // current sets the vehicle across the leg.
  const double course = p.path_angle_rad - std::atan(e_eff / delta);
  double crab = 0.0;
  if (current_ff_ && nav.current_valid && speed_ref(p) > 0.05) {
    const double across = nav.current_ned_mps.dot(math::Vec2{-std::sin(course), std::cos(course)});
    crab = std::clamp(std::asin(std::clamp(across / speed_ref(p), -1.0, 1.0)), -crab_limit_rad_, crab_limit_rad_);
  }
  c.heading_rad = math::wrap_pi(course - crab);
  c.speed_mps = speed_ref(p);
  const double ground_speed = nav.vel_ned_mps.norm() > 0.05 ? nav.vel_ned_mps.norm() : c.speed_mps;
  c.yaw_rate_ff_rps = curvature_ff_ ? p.curvature_1pm * ground_speed : 0.0;
  return c;
}

void LosGuidance::save_law(StateWriter& out) const {
  out.put_matrix(integral_ned_);
  out.put(integral_offset_);
}

void LosGuidance::load_law(StateReader& in) noexcept {
  math::Vec2 integral = math::Vec2::Zero();
  in.matrix(integral);
  const double offset = in.real();
  if (!integral.allFinite() || !std::isfinite(offset)) in.reject();
  if (in.result() != RestoreResult::Ok) return;
  integral_ned_ = integral;
  integral_offset_ = offset;
  seed_pending_ = false;  // the restored integral has already been learnt
}

}  // namespace gannet::tasks
