#include "gannet/tasks/complementary_navigation_task.hpp"

#include <cmath>
#include <sstream>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& ComplementaryNavigationTask::static_schema() {
  const ComplementaryFilterConfig d;
  static const ParamSchema schema{
      {"doppler_period_s", ParamType::Real, "s", d.doppler_period_s, 0.01, 5.0, "nominal Doppler sample period h"},
      {"steps_per_fix", ParamType::Integer, "1", std::int64_t{d.steps_per_fix}, 1.0, 100.0,
       "Doppler steps per GPS fix in the periodic design (REFERENCE 1.1: 2)"},
      {"design_gps_sigma_m", ParamType::Real, "m", d.design_gps_sigma_m, 0.01, 100.0, "gain design: GPS sigma"},
      {"design_position_psd_m2_per_s", ParamType::Real, "m^2/s", d.design_position_psd_m2_per_s, 1e-9, 1e3,
       "gain design: position process intensity (larger = faster position settling)"},
      {"design_current_psd_m2_per_s3", ParamType::Real, "m^2/s^3", d.design_current_psd_m2_per_s3, 1e-12, 10.0,
       "gain design: current process intensity (larger = faster current settling)"},
      {"gps_sigma_m", ParamType::Real, "m", d.gps_sigma_m, 0.01, 100.0, "actual GPS sigma when a fix reports none"},
      {"doppler_sigma_mps", ParamType::Real, "m/s", d.doppler_sigma_mps, 1e-5, 1.0, "Doppler velocity sigma per axis"},
      {"heading_sigma_rad", ParamType::Real, "rad", d.heading_sigma_rad, 0.0, 0.5, "heading sigma"},
      {"current_walk_psd_m2_per_s3", ParamType::Real, "m^2/s^3", d.current_walk_psd_m2_per_s3, 0.0, 1.0,
       "how fast the real current may change (covariance only)"},
      {"gate_probability", ParamType::Real, "1", d.gate_probability, 0.5, 0.9999999, "GPS innovation gate quantile"},
      {"position_settling_target_s", ParamType::Real, "s", 5.0, 0.1, 1e4, "REFERENCE 1.1 target (5 % criterion)"},
      {"current_settling_target_s", ParamType::Real, "s", 40.0, 0.1, 1e4, "REFERENCE 1.1 target (5 % criterion)"},
      {"gps_reacquire_after", ParamType::Integer, "1", std::int64_t{20}, 1.0, 10000.0,
       "consecutive rejected fixes after which the position is reset to the GPS"},
  };
  return schema;
}

const ParamSchema& ComplementaryNavigationTask::schema() const noexcept { return static_schema(); }

ComplementaryFilterConfig ComplementaryNavigationTask::config_from(const ParamSet& p) noexcept {
  ComplementaryFilterConfig c;
  c.doppler_period_s = param_real(p, "doppler_period_s", c.doppler_period_s);
  c.steps_per_fix = static_cast<int>(param_integer(p, "steps_per_fix", c.steps_per_fix));
  c.design_gps_sigma_m = param_real(p, "design_gps_sigma_m", c.design_gps_sigma_m);
  c.design_position_psd_m2_per_s = param_real(p, "design_position_psd_m2_per_s", c.design_position_psd_m2_per_s);
  c.design_current_psd_m2_per_s3 = param_real(p, "design_current_psd_m2_per_s3", c.design_current_psd_m2_per_s3);
  c.gps_sigma_m = param_real(p, "gps_sigma_m", c.gps_sigma_m);
  c.doppler_sigma_mps = param_real(p, "doppler_sigma_mps", c.doppler_sigma_mps);
  c.heading_sigma_rad = param_real(p, "heading_sigma_rad", c.heading_sigma_rad);
  c.current_walk_psd_m2_per_s3 = param_real(p, "current_walk_psd_m2_per_s3", c.current_walk_psd_m2_per_s3);
  c.gate_probability = param_real(p, "gate_probability", c.gate_probability);
  return c;
}

math::Diagnostics ComplementaryNavigationTask::do_validate(const ParamSet& p) const {
  const auto c = config_from(p);
  const auto st = ComplementaryFilter::settling_times(c, ComplementaryFilter::periodic_gain(c));
  math::Diagnostics out;
  auto text = [](double x) {
    std::ostringstream os;
    os << x;
    return os.str();
  };
  const double pos_target = param_real(p, "position_settling_target_s", 5.0);
  const double cur_target = param_real(p, "current_settling_target_s", 40.0);
  if (st.position_s > pos_target) {
    out.push_back({"cf.settling", "/design_position_psd_m2_per_s",
                   "designed gain settles the position in " + text(st.position_s) + " s, above the target " +
                       text(pos_target) + " s",
                   {}});
  }
  if (st.current_s > cur_target) {
    out.push_back({"cf.settling", "/design_current_psd_m2_per_s3",
                   "designed gain settles the current in " + text(st.current_s) + " s, above the target " +
                       text(cur_target) + " s",
                   {}});
  }
  return out;
}

void ComplementaryNavigationTask::do_configure(const ParamSet& p) {
  config_ = config_from(p);
  cf_.emplace(config_);
  settling_ = ComplementaryFilter::settling_times(config_, cf_->gain());
  reacquire_after_ = param_integer(p, "gps_reacquire_after", reacquire_after_);
}

void ComplementaryNavigationTask::on_start(math::Time /*now*/) noexcept {
  cf_.emplace(config_);
  have_heading_ = have_doppler_ = false;
  consecutive_rejections_ = 0;
  gps_rejections_ = 0;
}

void ComplementaryNavigationTask::on_heading(const math::HeadingSample& s) noexcept {
  // A compass without a rate of turn (yaw_rate_valid false): the rate from consecutive
  // headings when they are less than a second apart, else none.
  math::HeadingSample h = s;
  if (!h.yaw_rate_valid) {
    const double gap = have_heading_ ? math::to_seconds(s.stamp - heading_.stamp) : 0.0;
    h.yaw_rate_rps = gap > 0.0 && gap <= 1.0 ? math::angle_difference(s.heading_rad, heading_.heading_rad) / gap : 0.0;
  }
  heading_ = h;
  have_heading_ = true;
}

void ComplementaryNavigationTask::on_doppler(const math::DopplerSample& s) noexcept {
  doppler_ = s;
  have_doppler_ = true;
  if (!cf_->initialised() || !have_heading_) return;
  // Heading at the Doppler instant, extrapolated with the attitude reference's yaw rate.
  const double psi = heading_.heading_rad + heading_.yaw_rate_rps * math::to_seconds(s.stamp - heading_.stamp);
  cf_->step(s, psi);
}

void ComplementaryNavigationTask::on_gps(const math::GpsFix& s) noexcept {
  const double sigma = std::isfinite(s.sigma_m) && s.sigma_m > 0.0 ? s.sigma_m : config_.gps_sigma_m;
  if (!cf_->initialised()) {
    // Start the filter clock at the last Doppler instant if there is one, so the next step
    // propagates over a real interval.
    cf_->initialise(s.stamp, s.pos_ned_m, sigma * sigma, 0.25);
    return;
  }
  const MeasurementResult r = cf_->update_gps(s);
  if (r == MeasurementResult::Rejected) {
    ++gps_rejections_;
    if (++consecutive_rejections_ >= reacquire_after_) {
      cf_->initialise(cf_->time(), s.pos_ned_m, sigma * sigma, cf_->covariance()(2, 2));
      consecutive_rejections_ = 0;
      raise(TaskEventKind::Degraded, s.stamp, "cf.gps_reacquired");
    } else {
      set_health(HealthLevel::Degraded, "cf.gps_rejected", s.stamp);
    }
  } else if (r == MeasurementResult::Accepted) {
    consecutive_rejections_ = 0;
  }
}

void ComplementaryNavigationTask::on_advance(math::Time now) noexcept {
  if (!cf_->initialised()) return;
  const double ahead = math::to_seconds(now - cf_->time());
  const auto& p = cf_->covariance();
  nav_.stamp = now;
  nav_.valid = true;
  nav_.vel_ned_mps = cf_->velocity_ned();
  nav_.pos_ned_m = cf_->position() + std::max(ahead, 0.0) * nav_.vel_ned_mps;
  if (have_heading_) {
    nav_.heading_rad = math::wrap_pi(heading_.heading_rad + heading_.yaw_rate_rps * math::to_seconds(now - heading_.stamp));
    nav_.yaw_rate_rps = heading_.yaw_rate_rps;
    nav_.heading_sigma_rad = config_.heading_sigma_rad;
  }
  if (have_doppler_) nav_.vel_water_body_mps = doppler_.vel_water_body_mps;
  nav_.current_ned_mps = cf_->current();
  nav_.current_sigma_mps = {std::sqrt(p(2, 2)), std::sqrt(p(3, 3))};
  nav_.current_valid = nav_.current_sigma_mps.maxCoeff() < 0.1;
  nav_.pos_sigma_m = {std::sqrt(p(0, 0)), std::sqrt(p(1, 1))};

  const math::Duration stale = math::from_seconds(4.0 * config_.doppler_period_s);
  if (consecutive_rejections_ > 0) return;
  if (!have_doppler_ || now - doppler_.stamp > stale) {
    set_health(HealthLevel::Degraded, "cf.no_doppler", now);
  } else if (!have_heading_ || now - heading_.stamp > stale) {
    set_health(HealthLevel::Degraded, "cf.no_heading", now);
  } else {
    set_health(HealthLevel::Ok, {}, now);
  }
}

void ComplementaryNavigationTask::do_snapshot(StateWriter& out) const {
  cf_->save(out);
  out.put(have_heading_), out.put(heading_.stamp), out.put(heading_.heading_rad), out.put(heading_.yaw_rate_rps);
  out.put(heading_.yaw_rate_valid);
  out.put(have_doppler_), out.put(doppler_.stamp), out.put_matrix(doppler_.vel_water_body_mps);
  out.put(consecutive_rejections_), out.put(gps_rejections_);
}

RestoreResult ComplementaryNavigationTask::do_restore(StateReader& in) noexcept {
  ComplementaryFilter cf = *cf_;
  cf.load(in);
  const bool have_heading = in.flag();
  math::HeadingSample heading;
  heading.stamp = in.time();
  heading.heading_rad = in.real();
  heading.yaw_rate_rps = in.real();
  heading.yaw_rate_valid = in.flag();
  const bool have_doppler = in.flag();
  math::DopplerSample doppler;
  doppler.stamp = in.time();
  in.matrix(doppler.vel_water_body_mps);
  constexpr std::int64_t kMax = std::int64_t{1} << 52;
  const std::int64_t rejections = in.integer(0, kMax), gps_rejections = in.integer(0, kMax);
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  *cf_ = cf;
  have_heading_ = have_heading, heading_ = heading;
  have_doppler_ = have_doppler, doppler_ = doppler;
  consecutive_rejections_ = rejections;
  gps_rejections_ = static_cast<std::uint64_t>(gps_rejections);
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
