#include "gannet/tasks/ekf_navigation_task.hpp"

#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& EkfNavigationTask::static_schema() {
  const NavEkfConfig d;  // the defaults live in one place
  const CurrentIntensityConfig a;
  static const ParamSchema schema{
      {"gps_sigma_m", ParamType::Real, "m", d.gps_sigma_m, 0.01, 100.0, "GPS 1-sigma per axis, used when a fix reports none"},
      {"heading_sigma_rad", ParamType::Real, "rad", d.heading_sigma_rad, 1e-5, 0.5, "compass heading 1-sigma"},
      {"compass_rate_sigma_rps", ParamType::Real, "rad/s", d.compass_rate_sigma_rps, 1e-6, 1.0, "attitude reference yaw-rate 1-sigma"},
      {"gyro_sigma_rps", ParamType::Real, "rad/s", d.gyro_sigma_rps, 1e-6, 1.0, "IMU gyro 1-sigma"},
      {"accel_sigma_mps2", ParamType::Real, "m/s^2", d.accel_sigma_mps2, 1e-4, 10.0,
       "IMU acceleration 1-sigma including unmodelled forces"},
      {"use_accelerometers", ParamType::Boolean, "1", d.use_accelerometers, std::nullopt, std::nullopt,
       "fuse IMU accelerations through the model (else gyro only)"},
      {"estimate_current", ParamType::Boolean, "1", d.estimate_current, std::nullopt, std::nullopt,
       "estimate the water current as a random walk (false: the 6-state filter of REFERENCE.md 2.2)"},
      {"q_current_m2_per_s3", ParamType::Real, "m^2/s^3", d.q_current_m2_per_s3, 0.0, 1.0,
       "water-current random-walk intensity: fixed, or the adaptive estimate's ceiling and starting value"},
      {"adaptive_current_noise", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "estimate the current's random-walk intensity from the filter's own current estimate (covariance "
       "matching over current_noise_window_s), between q_current_floor_m2_per_s3 and q_current_m2_per_s3"},
      {"q_current_floor_m2_per_s3", ParamType::Real, "m^2/s^3", a.floor_m2_per_s3, 0.0, 1.0,
       "adaptive current noise: the least intensity allowed for (a steady stream's residual change)"},
      {"current_noise_window_s", ParamType::Real, "s", a.window_s, 30.0, 3600.0,
       "adaptive current noise: the long window over which the estimate's change is measured (the short one is a third)"},
      {"current_noise_rise_s", ParamType::Real, "s", a.rise_s, 1.0, 3600.0,
       "adaptive current noise: time constant towards a larger intensity"},
      {"current_noise_release_s", ParamType::Real, "s", a.release_s, 1.0, 36000.0,
       "adaptive current noise: time constant towards a smaller intensity"},
      {"current_sigma0_mps", ParamType::Real, "m/s", d.current_sigma0_mps, 0.0, 10.0,
       "initial 1-sigma of each current component"},
      {"use_doppler", ParamType::Boolean, "1", d.use_doppler, std::nullopt, std::nullopt,
       "fuse the Doppler log's water-relative velocity"},
      {"doppler_sigma_mps", ParamType::Real, "m/s", d.doppler_sigma_mps, 1e-4, 10.0, "Doppler log 1-sigma per body axis"},
      {"q_position_m2_per_s", ParamType::Real, "m^2/s", d.q_position_m2_per_s, 0.0, 100.0, "position process noise intensity"},
      {"q_heading_rad2_per_s", ParamType::Real, "rad^2/s", d.q_heading_rad2_per_s, 0.0, 1.0, "heading process noise intensity"},
      {"q_surge_m2_per_s3", ParamType::Real, "m^2/s^3", d.q_surge_m2_per_s3, 0.0, 10.0, "surge acceleration noise intensity"},
      {"q_sway_m2_per_s3", ParamType::Real, "m^2/s^3", d.q_sway_m2_per_s3, 0.0, 10.0, "sway acceleration noise intensity"},
      {"q_yaw_rad2_per_s3", ParamType::Real, "rad^2/s^3", d.q_yaw_rad2_per_s3, 0.0, 10.0, "yaw acceleration noise intensity"},
      {"gate_probability", ParamType::Real, "1", d.gate_probability, 0.5, 0.9999999,
       "innovation gate: reject samples whose NIS exceeds this chi-square quantile"},
      {"gps_reacquire_after", ParamType::Integer, "1", std::int64_t{20}, 1.0, 10000.0,
       "consecutive rejected fixes after which the position is reset to the GPS"},
      {"max_position_sigma_m", ParamType::Real, "m", 10.0, 0.1, 1e4,
       "position 1-sigma above which health is Degraded"},
      {"max_predict_step_s", ParamType::Real, "s", d.max_predict_step_s, 1e-3, 0.5, "Euler prediction sub-step bound"},
      {"output_smoothing_s", ParamType::Real, "s", 1.0, 0.0, 10.0,
       "time constant over which the published position takes up the filter's corrections (0: as they come)"},
  };
  return schema;
}

const ParamSchema& EkfNavigationTask::schema() const noexcept { return static_schema(); }

EkfNavigationTask::EkfNavigationTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters)
    : hull_(hull), thrusters_(thrusters) {}

void EkfNavigationTask::do_configure(const ParamSet& p) {
  NavEkfConfig c;
  c.gps_sigma_m = param_real(p, "gps_sigma_m", c.gps_sigma_m);
  c.heading_sigma_rad = param_real(p, "heading_sigma_rad", c.heading_sigma_rad);
  c.compass_rate_sigma_rps = param_real(p, "compass_rate_sigma_rps", c.compass_rate_sigma_rps);
  c.gyro_sigma_rps = param_real(p, "gyro_sigma_rps", c.gyro_sigma_rps);
  c.accel_sigma_mps2 = param_real(p, "accel_sigma_mps2", c.accel_sigma_mps2);
  c.use_accelerometers = param_bool(p, "use_accelerometers", c.use_accelerometers);
  c.estimate_current = param_bool(p, "estimate_current", c.estimate_current);
  c.q_current_m2_per_s3 = param_real(p, "q_current_m2_per_s3", c.q_current_m2_per_s3);
  c.current_sigma0_mps = param_real(p, "current_sigma0_mps", c.current_sigma0_mps);
  c.use_doppler = param_bool(p, "use_doppler", c.use_doppler);
  c.doppler_sigma_mps = param_real(p, "doppler_sigma_mps", c.doppler_sigma_mps);
  c.q_position_m2_per_s = param_real(p, "q_position_m2_per_s", c.q_position_m2_per_s);
  c.q_heading_rad2_per_s = param_real(p, "q_heading_rad2_per_s", c.q_heading_rad2_per_s);
  c.q_surge_m2_per_s3 = param_real(p, "q_surge_m2_per_s3", c.q_surge_m2_per_s3);
  c.q_sway_m2_per_s3 = param_real(p, "q_sway_m2_per_s3", c.q_sway_m2_per_s3);
  c.q_yaw_rad2_per_s3 = param_real(p, "q_yaw_rad2_per_s3", c.q_yaw_rad2_per_s3);
  c.gate_probability = param_real(p, "gate_probability", c.gate_probability);
  c.max_predict_step_s = param_real(p, "max_predict_step_s", c.max_predict_step_s);
  reacquire_after_ = param_integer(p, "gps_reacquire_after", reacquire_after_);
  max_position_sigma_m_ = param_real(p, "max_position_sigma_m", max_position_sigma_m_);
  smoothing_s_ = param_real(p, "output_smoothing_s", smoothing_s_);
  adaptive_current_ = param_bool(p, "adaptive_current_noise", adaptive_current_);
  CurrentIntensityConfig a;
  a.ceiling_m2_per_s3 = c.q_current_m2_per_s3;
  a.floor_m2_per_s3 = param_real(p, "q_current_floor_m2_per_s3", a.floor_m2_per_s3);
  a.window_s = param_real(p, "current_noise_window_s", a.window_s);
  a.rise_s = param_real(p, "current_noise_rise_s", a.rise_s);
  a.release_s = param_real(p, "current_noise_release_s", a.release_s);
  current_intensity_ = CurrentIntensityEstimator(a);
  ekf_.emplace(hull_, thrusters_, c);
}

void EkfNavigationTask::on_start(math::Time now) noexcept {
  ekf_.emplace(hull_, thrusters_, ekf_->config());
  current_intensity_.reset();  // and the filter back at its ceiling, the configured intensity
  ekf_->set_current_intensity(current_intensity_.intensity());
  have_fix_ = have_heading_ = false;
  last_command_ = math::ThrusterCommand{now, 0.0, 0.0};
  consecutive_rejections_ = 0;
  heading_rejections_ = 0;
  gps_rejections_ = gps_reacquisitions_ = 0;
  out_valid_ = false;
}

void EkfNavigationTask::try_initialise() noexcept {
  if (ekf_->initialised() || !have_fix_ || !have_heading_) return;
  const math::Time t0 = std::max(first_fix_.stamp, first_heading_.stamp);
  NavEkf::State x0;
  x0 << first_fix_.pos_ned_m, math::wrap_pi(first_heading_.heading_rad), 0.0, 0.0,
      first_heading_.yaw_rate_valid ? first_heading_.yaw_rate_rps : 0.0, 0.0, 0.0;
  const double gs = std::isfinite(first_fix_.sigma_m) ? first_fix_.sigma_m : ekf_->config().gps_sigma_m;
  const double hs = ekf_->config().heading_sigma_rad;
  NavEkf::Covariance p0 = NavEkf::Covariance::Zero();
  // Velocities are unknown at start: 2 m/s and 0.1 rad/s 1-sigma cover any of the vehicles.
  const double cs = ekf_->config().current_sigma0_mps;
  p0.diagonal() << gs * gs, gs * gs, hs * hs, 4.0, 4.0, 0.01, cs * cs, cs * cs;
  ekf_->initialise(t0, x0, p0);
  ekf_->set_command(last_command_);
}

void EkfNavigationTask::on_thrust(const math::ThrusterCommand& s) noexcept {
  last_command_ = s;
  if (ekf_->initialised()) ekf_->set_command(s);
}

void EkfNavigationTask::on_gps(const math::GpsFix& s) noexcept {
  if (!ekf_->initialised()) {
    first_fix_ = s;
    have_fix_ = true;
    try_initialise();
    return;
  }
  const MeasurementResult r = ekf_->update_gps(s);
  if (r == MeasurementResult::Rejected) {
    ++gps_rejections_;
    if (++consecutive_rejections_ >= reacquire_after_) {
      const double gs = std::isfinite(s.sigma_m) ? s.sigma_m : ekf_->config().gps_sigma_m;
      ekf_->reset_position(s.pos_ned_m, gs * gs);
      out_valid_ = false;  // the jump was real: published as it is
      consecutive_rejections_ = 0;
      ++gps_reacquisitions_;
      raise(TaskEventKind::Degraded, s.stamp, "ekf.gps_reacquired");
    } else {
      set_health(HealthLevel::Degraded, "ekf.gps_rejected", s.stamp);
    }
  } else if (r == MeasurementResult::Accepted) {
    consecutive_rejections_ = 0;
  }
}

void EkfNavigationTask::on_heading(const math::HeadingSample& s) noexcept {
  if (!ekf_->initialised()) {
    first_heading_ = s;
    have_heading_ = true;
    try_initialise();
    return;
  }
  // Heading reacquisition, as for GPS: a run of rejected headings means the filter lost the
  // heading (e.g. no gyro and the rate drifted), not that the compass is wrong for a second.
  const MeasurementResult r = ekf_->update_heading(s);
  if (r == MeasurementResult::Rejected) {
    if (++heading_rejections_ >= kHeadingReacquireAfter) {
      const double hs = ekf_->config().heading_sigma_rad;
      ekf_->reset_heading(s.heading_rad, hs * hs, 0.01);
      heading_rejections_ = 0;
      raise(TaskEventKind::Degraded, s.stamp, "ekf.heading_reacquired");
    }
  } else if (r == MeasurementResult::Accepted) {
    heading_rejections_ = 0;
  }
}

void EkfNavigationTask::on_imu(const math::ImuSample& s) noexcept {
  if (ekf_->initialised()) ekf_->update_imu(s);
}

void EkfNavigationTask::on_doppler(const math::DopplerSample& s) noexcept {
  if (ekf_->initialised() && ekf_->config().use_doppler) ekf_->update_doppler(s);
}

void EkfNavigationTask::on_advance(math::Time now) noexcept {
  if (!ekf_->initialised()) return;
  ekf_->predict_to(now);
  const auto& x = ekf_->state();
  const auto& p = ekf_->covariance();
  if (adaptive_current_ && ekf_->config().estimate_current) {
    const math::Vec2 variance{p(NavEkf::kCurN, NavEkf::kCurN), p(NavEkf::kCurE, NavEkf::kCurE)};
    ekf_->set_current_intensity(current_intensity_.update(ekf_->time(), x.segment<2>(NavEkf::kCurN), variance));
  }
  nav_.stamp = ekf_->time();
  nav_.valid = true;
  nav_.heading_rad = x[NavEkf::kPsi];
  nav_.yaw_rate_rps = x[NavEkf::kR];
  nav_.vel_water_body_mps = x.segment<2>(NavEkf::kU);
  nav_.current_valid = ekf_->config().estimate_current;
  nav_.current_ned_mps = x.segment<2>(NavEkf::kCurN);
  nav_.vel_ned_mps = math::body_to_ned(nav_.vel_water_body_mps, nav_.heading_rad) + nav_.current_ned_mps;
  publish_position(x.head<2>());
  nav_.pos_sigma_m = {std::sqrt(p(0, 0)), std::sqrt(p(1, 1))};
  nav_.heading_sigma_rad = std::sqrt(p(2, 2));
  nav_.current_sigma_mps = nav_.current_valid
                               ? math::Vec2{std::sqrt(p(NavEkf::kCurN, NavEkf::kCurN)), std::sqrt(p(NavEkf::kCurE, NavEkf::kCurE))}
                               : math::Vec2::Constant(std::numeric_limits<double>::infinity());
  if (consecutive_rejections_ > 0) return;  // stays Degraded "ekf.gps_rejected"
  if (nav_.pos_sigma_m.maxCoeff() > max_position_sigma_m_) {
    set_health(HealthLevel::Degraded, "ekf.position_uncertain", now);
  } else {
    set_health(HealthLevel::Ok, {}, now);
  }
}

void EkfNavigationTask::publish_position(const math::Vec2& filter_pos) noexcept {
  // Output smoothing (after the output predictor of ArduPilot's EKF): the published position
  // moves with the estimated velocity over ground and takes up the difference to the filter's
  // position at 1/τ, so a fix's correction arrives over τ instead of in one period (the
  // guidance would turn the step into heading demand through 1/Δ). A difference beyond
  // kSnapDistance_m (a reset, a long outage's return) is published at once.
  const double dt = out_valid_ ? math::to_seconds(nav_.stamp - out_stamp_) : 0.0;
  if (smoothing_s_ <= 0.0 || !out_valid_ || dt < 0.0 || dt > smoothing_s_) {
    out_pos_ = filter_pos;
  } else {
    out_pos_ += nav_.vel_ned_mps * dt;
    out_pos_ += (filter_pos - out_pos_) * (dt / smoothing_s_);
    if ((filter_pos - out_pos_).norm() > kSnapDistance_m) out_pos_ = filter_pos;
  }
  out_valid_ = true;
  out_stamp_ = nav_.stamp;
  nav_.pos_ned_m = out_pos_;
}

void EkfNavigationTask::do_snapshot(StateWriter& out) const {
  ekf_->save(out);
  out.put(have_fix_), out.put(have_heading_);
  out.put(first_fix_.stamp), out.put_matrix(first_fix_.pos_ned_m), out.put(first_fix_.sigma_m);
  out.put(first_heading_.stamp), out.put(first_heading_.heading_rad), out.put(first_heading_.yaw_rate_rps);
  out.put(first_heading_.yaw_rate_valid);
  out.put(last_command_.stamp), out.put(last_command_.port_n), out.put(last_command_.stbd_n);
  out.put(consecutive_rejections_), out.put(heading_rejections_), out.put(gps_rejections_), out.put(gps_reacquisitions_);
  out.put(out_valid_), out.put(out_stamp_), out.put_matrix(out_pos_);  // version 2
}

RestoreResult EkfNavigationTask::do_restore(StateReader& in) noexcept {
  NavEkf ekf = *ekf_;  // the configured filter; only its state is read
  ekf.load(in);
  const bool have_fix = in.flag(), have_heading = in.flag();
  math::GpsFix fix;
  fix.stamp = in.time();
  in.matrix(fix.pos_ned_m);
  fix.sigma_m = in.real();
  math::HeadingSample heading;
  heading.stamp = in.time();
  heading.heading_rad = in.real();
  heading.yaw_rate_rps = in.real();
  heading.yaw_rate_valid = in.flag();
  math::ThrusterCommand command;
  command.stamp = in.time();
  command.port_n = in.real();
  command.stbd_n = in.real();
  constexpr std::int64_t kMax = std::int64_t{1} << 52;
  const std::int64_t rejections = in.integer(0, kMax), heading_rejections = in.integer(0, kHeadingReacquireAfter);
  const std::int64_t gps_rejections = in.integer(0, kMax), reacquisitions = in.integer(0, kMax);
  const bool out_valid = in.flag();
  const math::Time out_stamp = in.time();
  math::Vec2 out_pos;
  in.matrix(out_pos);
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  *ekf_ = ekf;
  current_intensity_.reset();  // not checkpointed: the ceiling again, the conservative value
  ekf_->set_current_intensity(current_intensity_.intensity());
  out_valid_ = out_valid, out_stamp_ = out_stamp, out_pos_ = out_pos;
  have_fix_ = have_fix, have_heading_ = have_heading;
  first_fix_ = fix, first_heading_ = heading, last_command_ = command;
  consecutive_rejections_ = rejections;
  heading_rejections_ = static_cast<int>(heading_rejections);
  gps_rejections_ = static_cast<std::uint64_t>(gps_rejections);
  gps_reacquisitions_ = static_cast<std::uint64_t>(reacquisitions);
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
