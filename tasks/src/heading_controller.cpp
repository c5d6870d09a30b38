#include "gannet/tasks/heading_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "gannet/math/angles.hpp"
#include "gannet/tasks/dlqr.hpp"

namespace gannet::tasks {
namespace {

// Design state: [ṽ, r̃, ẽ, ∫ẽ, Ñ, Ñ_c], input Ṅ_c.
constexpr int kStates = 6;
using DesignMat = math::Mat<kStates, kStates>;
using DesignVec = math::Mat<kStates, 1>;
using AugmentedMat = math::Mat<kStates + 1, kStates + 1>;

// exp(M) by scaling and squaring of a Taylor series; configure time only.
AugmentedMat matrix_exponential(const AugmentedMat& m) noexcept {
  int squarings = 0;
  double norm = m.lpNorm<Eigen::Infinity>();
  while (norm > 0.5) norm *= 0.5, ++squarings;
  const AugmentedMat a = m / std::ldexp(1.0, squarings);
  AugmentedMat sum = AugmentedMat::Identity();
  AugmentedMat term = AugmentedMat::Identity();
  for (int k = 1; k <= 14; ++k) {
    term = term * a / static_cast<double>(k);
    sum += term;
  }
  for (int i = 0; i < squarings; ++i) sum = sum * sum;
  return sum;
}

}  // namespace

const ParamSchema& HeadingController::static_schema() {
  static const ParamSchema schema{
      {"heading_error_scale_rad", ParamType::Real, "rad", 0.1, 1e-3, 1.0,
       "design weight (Bryson): the heading error accepted against the full moment rate"},
      {"yaw_rate_scale_rps", ParamType::Real, "rad/s", 0.02, 1e-3, 5.0,
       "design weight (Bryson): the yaw-rate deviation accepted"},
      {"sway_scale_mps", ParamType::Real, "m/s", 0.2, 1e-3, 10.0, "design weight (Bryson): the sway deviation accepted"},
      {"turn_moment_fraction", ParamType::Real, "1", 0.5, 0.05, 1.0,
       "share of the full yaw moment a steady reference turn may need; the rest is for regulation"},
      {"max_turn_rate_rps", ParamType::Real, "rad/s", 0.15, 0.01, 5.0,
       "rate limit of the heading reference (large steps become constant-rate turns)"},
      {"low_speed_turn_rate_rps", ParamType::Real, "rad/s", 0.3, 0.01, 5.0,
       "rate limit of the heading reference at rest, falling linearly to max_turn_rate_rps at low_speed_mps "
       "(turning in place costs no lateral acceleration; the sustainable rate still bounds it)"},
      {"low_speed_mps", ParamType::Real, "m/s", 0.5, 0.01, 20.0,
       "surge speed from which the reference's rate limit is max_turn_rate_rps"},
      {"reference_bandwidth_rps", ParamType::Real, "rad/s", 0.25, 0.01, 10.0,
       "the heading reference approaches the setpoint at this rate inside the rate limit"},
      {"integral_time_s", ParamType::Real, "s", 30.0, 1.0, 1e4,
       "design weight of the integral state: the heading scale over this time"},
      {"integral_zone_rad", ParamType::Real, "rad", 0.1, 0.0, 3.2, "the integrator runs only while |error| is below this"},
      {"integral_limit_nm", ParamType::Real, "N*m", 100.0, 0.0, 1e5, "bound on the integral term's moment"},
      {"max_yaw_moment_nm", ParamType::Real, "N*m", 0.0, 0.0, 1e6,
       "output limit; 0 = full differential thrust, (max ahead + max astern) * B / 2"},
  };
  return schema;
}

HeadingController::HeadingController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept
    : hull_(hull), thrusters_(thrusters) {}

math::Diagnostics HeadingController::do_validate(const ParamSet&) const { return {}; }

void HeadingController::do_configure(const ParamSet& p) {
  heading_scale_ = param_real(p, "heading_error_scale_rad", heading_scale_);
  rate_scale_ = param_real(p, "yaw_rate_scale_rps", rate_scale_);
  sway_scale_ = param_real(p, "sway_scale_mps", sway_scale_);
  turn_fraction_ = param_real(p, "turn_moment_fraction", turn_fraction_);
  ti_s_ = param_real(p, "integral_time_s", ti_s_);
  max_rate_ = param_real(p, "max_turn_rate_rps", max_rate_);
  low_rate_ = param_real(p, "low_speed_turn_rate_rps", low_rate_);
  low_speed_ = param_real(p, "low_speed_mps", low_speed_);
  ref_bw_ = param_real(p, "reference_bandwidth_rps", ref_bw_);
  int_limit_nm_ = param_real(p, "integral_limit_nm", int_limit_nm_);
  zone_rad_ = param_real(p, "integral_zone_rad", zone_rad_);
  const double limit = param_real(p, "max_yaw_moment_nm", 0.0);
  const double b_half = 0.5 * hull_.thruster_separation_m;
  max_yaw_nm_ = limit > 0.0 ? limit : (thrusters_.max_forward_n + thrusters_.max_reverse_n) * b_half;
  // Both thrusters slewing oppositely at the declared rate change the moment at rate · B.
  rate_limited_ = thrusters_.max_rate_nps > 0.0;
  max_rate_nmps_ = rate_limited_ ? thrusters_.max_rate_nps * hull_.thruster_separation_m
                                 : max_yaw_nm_ / std::max(thrusters_.time_constant_s, 0.1);
  // The schedule spans the model's own top speed: full thrust ahead, steady surge.
  const double top = math::equilibrium_surge_speed(hull_, 2.0 * thrusters_.max_forward_n);
  speed_step_ = std::max(top, 0.1) / static_cast<double>(kScheduleSize - 1);
  const double period_s = math::to_seconds(timing().period);
  for (std::size_t i = 0; i < kScheduleSize; ++i) schedule_[i] = design_at(schedule_speed_mps(i), period_s);
}

double HeadingController::steady_sway_mps(double surge_mps, double yaw_rate_rps) const noexcept {
  // The sway equation in a steady turn: d_v(v) = −m11 u r (Newton on the monotone cubic).
  const double side_force = -hull_.m11_kg * surge_mps * yaw_rate_rps;
  double v = side_force / hull_.dv;
  for (int i = 0; i < 8; ++i) {
    const double step = (math::axis_damping(hull_.dv, hull_.dv2, hull_.dv3, v) - side_force) /
                        math::axis_damping_slope(hull_.dv, hull_.dv2, hull_.dv3, v);
    v -= step;
    if (std::abs(step) <= 1e-15 * std::abs(v)) break;  // converged to rounding (Newton: quadratically)
  }
  return v;
}

double HeadingController::steady_turn_moment_nm(double surge_mps, double yaw_rate_rps) const noexcept {
  return steady_turn_moment_nm(surge_mps, yaw_rate_rps, steady_sway_mps(surge_mps, yaw_rate_rps));
}

double HeadingController::steady_turn_moment_nm(double surge_mps, double yaw_rate_rps, double sway_mps) const noexcept {
  // REFERENCE.md §2.1 yaw equation at ṙ = 0: yaw damping less the Munk moment of the steady sway.
  return math::axis_damping(hull_.dr, hull_.dr2, hull_.dr3, yaw_rate_rps) -
         (hull_.m11_kg - hull_.m22_kg) * surge_mps * sway_mps;
}

HeadingController::Point HeadingController::design_at(double u, double period_s) const noexcept {
  Point pt;
  // The fastest steady turn within turn_moment_fraction of the full moment (scanned from 0:
  // at speed the moment grows with the rate, first in the counter-steering direction).
  const double budget = turn_fraction_ * max_yaw_nm_;
  constexpr double kRateStep = 0.0005;
  double r = 0.0;
  const double cap = nominal_turn_rate(u);
  while (r < cap && std::abs(steady_turn_moment_nm(u, r + kRateStep)) <= budget) r += kRateStep;
  pt.max_turn_rate_rps = std::max(r, kRateStep);

  const auto& h = hull_;
  DesignMat a = DesignMat::Zero();
  DesignVec b = DesignVec::Zero();
  a(0, 0) = -h.dv / h.m22_kg;
  a(0, 1) = -h.m11_kg * u / h.m22_kg;
  a(1, 0) = (h.m11_kg - h.m22_kg) * u / h.m33_kgm2;
  a(1, 1) = -h.dr / h.m33_kgm2;
  a(2, 1) = 1.0;
  a(3, 2) = 1.0;
  const double tau = thrusters_.time_constant_s;
  if (tau > 0.0) {
    a(1, 4) = 1.0 / h.m33_kgm2;
    a(4, 4) = -1.0 / tau;
    a(4, 5) = 1.0 / tau;
  } else {
    a(1, 5) = 1.0 / h.m33_kgm2;  // no lag: the moment is the command (its state stays idle)
    a(4, 4) = -1.0;
  }
  b(5) = 1.0;
  AugmentedMat m = AugmentedMat::Zero();
  m.topLeftCorner<kStates, kStates>() = a * period_s;
  m.topRightCorner<kStates, 1>() = b * period_s;
  const AugmentedMat e = matrix_exponential(m);
  const DesignMat ad = e.topLeftCorner<kStates, kStates>();
  const DesignVec bd = e.topRightCorner<kStates, 1>();
  // Bryson: each state over its acceptable excursion, the input over the moment rate; Q and R
  // per second so the design does not depend on the period.
  DesignMat q = DesignMat::Zero();
  q(0, 0) = 1.0 / (sway_scale_ * sway_scale_);
  q(1, 1) = 1.0 / (rate_scale_ * rate_scale_);
  q(2, 2) = 1.0 / (heading_scale_ * heading_scale_);
  const double z_scale = heading_scale_ * ti_s_;
  q(3, 3) = 1.0 / (z_scale * z_scale);
  q(5, 5) = 1.0 / (max_yaw_nm_ * max_yaw_nm_);
  math::Mat<1, 1> rw;
  rw(0, 0) = 1.0 / (max_rate_nmps_ * max_rate_nmps_);
  const auto res = solve_dlqr<kStates, 1>(ad, bd, q * period_s, rw * period_s);
  if (!res.converged) return pt;  // zero gains, spectral radius 0: the schedule test flags it
  const auto& k = res.gain;
  pt.gains = {k(0), k(1), k(2), k(3), k(4), k(5)};
  const DesignMat closed = ad - bd * k;
  pt.spectral_radius = closed.eigenvalues().cwiseAbs().maxCoeff();
  return pt;
}

HeadingController::Gains HeadingController::gains_at(double surge_mps) const noexcept {
  const double x = std::clamp(std::abs(surge_mps) / speed_step_, 0.0, static_cast<double>(kScheduleSize - 1));
  const auto i = std::min(static_cast<std::size_t>(x), kScheduleSize - 2);
  const double f = x - static_cast<double>(i);
  const Gains& lo = schedule_[i].gains;
  const Gains& hi = schedule_[i + 1].gains;
  auto mix = [f](double a, double b) { return a + f * (b - a); };
  Gains g{mix(lo.k_sway, hi.k_sway),       mix(lo.k_yaw_rate, hi.k_yaw_rate), mix(lo.k_heading, hi.k_heading),
          mix(lo.k_integral, hi.k_integral), mix(lo.k_moment, hi.k_moment),   mix(lo.k_command, hi.k_command)};
  // Astern the sway–yaw coupling changes sign, and so does the sway gain (v → −v symmetry).
  if (surge_mps < 0.0) g.k_sway = -g.k_sway;
  return g;
}

double HeadingController::nominal_turn_rate(double surge_mps) const noexcept {
  // At cruise the limit keeps the turn's lateral acceleration U r and the counter-moment of its
  // sway small; near rest neither exists, and a turn in place at the cruise rate only gives a
  // current longer to set the vehicle off its track (docs/validation.md, "Navigation and
  // control quality": 130° at 0.15 rad/s, 15 s, 3 m in 0.2 m/s).
  const double f = std::clamp(std::abs(surge_mps) / low_speed_, 0.0, 1.0);
  const double at_rest = std::max(low_rate_, max_rate_);
  return at_rest + f * (max_rate_ - at_rest);
}

double HeadingController::max_turn_rate_at(double surge_mps) const noexcept {
  const double x = std::clamp(std::abs(surge_mps) / speed_step_, 0.0, static_cast<double>(kScheduleSize - 1));
  const auto i = std::min(static_cast<std::size_t>(x), kScheduleSize - 2);
  const double f = x - static_cast<double>(i);
  return schedule_[i].max_turn_rate_rps + f * (schedule_[i + 1].max_turn_rate_rps - schedule_[i].max_turn_rate_rps);
}

void HeadingController::reset_loop() noexcept {
  integral_ = 0.0;
  command_nm_ = 0.0;
  moment_nm_ = 0.0;
  ref_valid_ = false;
  turn_dir_ = 0;
}

void HeadingController::do_start(math::Time now) noexcept {
  reset_loop();
  saturated_ = false;
  out_ = {now, 0.0, 0.0};
}

void HeadingController::do_update(math::Time now, math::Duration dt) noexcept {
  out_ = {now, 0.0, 0.0};
  saturated_ = false;
  if (cmd_.mode != GuidanceCommand::Mode::Setpoint || !nav_.valid) {
    reset_loop();
    const bool starved = cmd_.mode == GuidanceCommand::Mode::Setpoint;  // a setpoint but no navigation
    set_health(starved ? HealthLevel::Degraded : HealthLevel::Ok, starved ? "control.nav_invalid" : "", now);
    return;
  }
  set_health(HealthLevel::Ok, "", now);
  const double dt_s = math::to_seconds(dt);
  const double u = nav_.vel_water_body_mps.x();
  const Gains g = gains_at(u);
  // Reference model: the setpoint moving at r_ff, approached at ref_bw inside the turn-rate
  // limit, so a large step becomes a constant-rate turn the hull can hold at this speed.
  if (!ref_valid_) {
    ref_heading_ = nav_.heading_rad;  // bumpless start
    ref_valid_ = true;
  }
  const double rate_limit = std::min(nominal_turn_rate(u), max_turn_rate_at(u));
  double ref_err = math::angle_difference(cmd_.heading_rad, ref_heading_);
  // A setpoint near the opposite heading is as near one way round as the other: a noisy one
  // (bow into an estimated current, say) flips the shortest way from cycle to cycle and the
  // hull, thrown from full port to full starboard, never turns. A turn once begun goes on the
  // way it began while the setpoint stays within kFlipBand_rad of dead astern of the reference.
  constexpr double kFlipBand_rad = 0.5, kSettled_rad = 0.35;
  if (turn_dir_ != 0 && std::abs(ref_err) > std::numbers::pi - kFlipBand_rad && (ref_err > 0.0) != (turn_dir_ > 0)) {
    ref_err += 2.0 * std::numbers::pi * turn_dir_;
  }
  turn_dir_ = std::abs(ref_err) > kSettled_rad ? (ref_err > 0.0 ? 1 : -1) : 0;
  double ref_rate = std::clamp(cmd_.yaw_rate_ff_rps + ref_bw_ * ref_err, -rate_limit, rate_limit);
  // A long period must not step the reference past the setpoint.
  const double approach = (ref_rate - cmd_.yaw_rate_ff_rps) * dt_s;
  if (dt_s > 0.0 && approach * ref_err > 0.0 && std::abs(approach) > std::abs(ref_err)) {
    ref_rate = cmd_.yaw_rate_ff_rps + ref_err / dt_s;
  }
  ref_heading_ = math::wrap_pi(ref_heading_ + ref_rate * dt_s);
  // The steady turn at the reference rate: its sway and moment are the design's operating point.
  const double v_ref = steady_sway_mps(u, ref_rate);
  const double n_ff = std::clamp(steady_turn_moment_nm(u, ref_rate, v_ref), -max_yaw_nm_, max_yaw_nm_);
  const double e = math::angle_difference(nav_.heading_rad, ref_heading_);  // ψ − ψ_r
  const double v_err = nav_.vel_water_body_mps.y() - v_ref;
  const double r_err = nav_.yaw_rate_rps - ref_rate;
  // The gains are for the design period: a longer dt is integrated in steps of at most that.
  const double period_s = math::to_seconds(timing().period);
  const int steps = dt_s > period_s ? static_cast<int>(std::min(std::ceil(dt_s / period_s), 1000.0)) : 1;
  const double h = dt_s / steps;
  const double tau = thrusters_.time_constant_s;
  const double lag = tau > 0.0 ? 1.0 - std::exp(-h / tau) : 1.0;
  for (int k = 0; k < steps; ++k) {
    const double rate_cmd = -(g.k_sway * v_err + g.k_yaw_rate * r_err + g.k_heading * e + g.k_integral * integral_ +
                              g.k_moment * (moment_nm_ - n_ff) + g.k_command * (command_nm_ - n_ff));
    const double rate = rate_limited_ ? std::clamp(rate_cmd, -max_rate_nmps_, max_rate_nmps_) : rate_cmd;
    const double unclamped = command_nm_ + rate * h;
    command_nm_ = std::clamp(unclamped, -max_yaw_nm_, max_yaw_nm_);
    saturated_ = std::abs(command_nm_) >= max_yaw_nm_ && unclamped != command_nm_;
    // Conditional integration: hold while the output is pinned in the direction the error asks
    // (e < 0 asks for a positive moment), and far from the reference (transients, not steady moments).
    const bool pushing_limit = std::abs(command_nm_) >= max_yaw_nm_ && (command_nm_ > 0.0) == (e < 0.0);
    if (!pushing_limit && std::abs(e) < zone_rad_ && h > 0.0 && g.k_integral > 0.0) {
      integral_ += e * h;
      // In steady state Ṅ_c = 0 and the integral's moment is k_integral ∫ẽ / (k_moment + k_command).
      const double bound = int_limit_nm_ * std::abs(g.k_moment + g.k_command) / g.k_integral;
      integral_ = std::clamp(integral_, -bound, bound);
    }
    moment_nm_ += (command_nm_ - moment_nm_) * (h > 0.0 ? lag : 0.0);
  }
  out_.yaw_nm = command_nm_;
}

// Version 3: the LQR loop's output integrator and its model of the thrusters' lagged moment
// (the commanded moment is continuous, so a restore must not step it), and the way a large
// turn has begun.
void HeadingController::do_snapshot(StateWriter& out) const {
  out.put(ref_heading_), out.put(ref_valid_), out.put(integral_), out.put(saturated_);
  out.put(command_nm_), out.put(moment_nm_), out.put(static_cast<double>(turn_dir_));
}

RestoreResult HeadingController::do_restore(StateReader& in) noexcept {
  const double ref = in.real();
  const bool ref_valid = in.flag();
  const double integral = in.real();
  const bool saturated = in.flag();
  const double command = in.real();
  const double moment = in.real();
  const double turn_dir = in.real();
  if (turn_dir != -1.0 && turn_dir != 0.0 && turn_dir != 1.0) in.reject();
  if (!std::isfinite(ref) || !std::isfinite(integral) || !std::isfinite(command) || !std::isfinite(moment)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  ref_heading_ = ref, ref_valid_ = ref_valid, integral_ = integral, saturated_ = saturated;
  command_nm_ = command, moment_nm_ = moment, turn_dir_ = static_cast<int>(turn_dir);
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
