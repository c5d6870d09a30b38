#include "gannet/tasks/fading_filter_task.hpp"

#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& FadingFilterTask::static_schema() {
  static const ParamSchema schema{
      {"mode", ParamType::Text, "", std::string("single"), std::nullopt, std::nullopt,
       "fading: \"none\" (standard KF), \"single\" or \"multiple\" factors"},
      {"window", ParamType::Integer, "1", std::int64_t{16}, 1.0, 64.0,
       "innovations in the sample covariance and the detector sum (Doppler steps)"},
      {"false_alarm_probability", ParamType::Real, "1", 1e-6, 1e-12, 0.1, "detector false-alarm rate per update"},
      {"latch_fault", ParamType::Boolean, "1", true, std::nullopt, std::nullopt, "keep the fault until restarted"},
      {"q_surge_m2_per_s3", ParamType::Real, "m^2/s^3", 1e-4, 0.0, 10.0, "surge acceleration noise intensity"},
      {"q_sway_m2_per_s3", ParamType::Real, "m^2/s^3", 4e-5, 0.0, 10.0, "sway acceleration noise intensity"},
      {"q_yaw_rad2_per_s3", ParamType::Real, "rad^2/s^3", 3e-6, 0.0, 10.0, "yaw acceleration noise intensity"},
      {"q_heading_rad2_per_s", ParamType::Real, "rad^2/s", 1e-7, 0.0, 1.0, "heading process noise intensity"},
      {"doppler_sigma_mps", ParamType::Real, "m/s", 0.02, 1e-5, 1.0, "Doppler velocity sigma per axis"},
      {"heading_sigma_rad", ParamType::Real, "rad", 0.0087, 1e-5, 0.5, "compass heading sigma"},
      {"yaw_rate_sigma_rps", ParamType::Real, "rad/s", 0.002, 1e-6, 1.0, "attitude reference yaw-rate sigma"},
      {"max_predict_step_s", ParamType::Real, "s", 0.05, 1e-3, 1.0, "Euler prediction sub-step bound"},
  };
  return schema;
}

const ParamSchema& FadingFilterTask::schema() const noexcept { return static_schema(); }

FadingFilterTask::FadingFilterTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters)
    : hull_(hull), thrusters_(thrusters) {}

math::Diagnostics FadingFilterTask::do_validate(const ParamSet& p) const {
  const std::string mode = param_text(p, "mode", "single");
  if (mode == "none" || mode == "single" || mode == "multiple") return {};
  return {{"fkf.mode", "/mode", "mode must be \"none\", \"single\" or \"multiple\", got \"" + mode + "\"", {}}};
}

void FadingFilterTask::do_configure(const ParamSet& p) {
  FadingConfig c;
  const std::string mode = param_text(p, "mode", "single");
  c.mode = mode == "none" ? FadingMode::None : (mode == "multiple" ? FadingMode::Multiple : FadingMode::Single);
  c.window = static_cast<int>(param_integer(p, "window", 16));
  c.false_alarm_probability = param_real(p, "false_alarm_probability", 1e-6);
  kf_.configure(c);
  latch_ = param_bool(p, "latch_fault", true);
  q_ << param_real(p, "q_surge_m2_per_s3", 1e-4), param_real(p, "q_sway_m2_per_s3", 4e-5),
      param_real(p, "q_yaw_rad2_per_s3", 3e-6), param_real(p, "q_heading_rad2_per_s", 1e-7);
  const double sd = param_real(p, "doppler_sigma_mps", 0.02);
  const double sr = param_real(p, "yaw_rate_sigma_rps", 0.002);
  const double sh = param_real(p, "heading_sigma_rad", 0.0087);
  r_ << sd * sd, sd * sd, sr * sr, sh * sh;
  max_step_s_ = param_real(p, "max_predict_step_s", 0.05);
}

void FadingFilterTask::on_start(math::Time now) noexcept {
  kf_.configure(kf_.config());
  initialised_ = have_heading_ = false;
  t_ = now;
  demand_n_.setZero();
  thrust_n_.setZero();
  last_ = {};
  first_alarm_ = math::Time::max();
  quiet_updates_ = 0;
}

void FadingFilterTask::on_heading(const math::HeadingSample& s) noexcept {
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

void FadingFilterTask::on_thrust(const math::ThrusterCommand& s) noexcept {
  if (initialised_) predict_to(s.stamp);
  demand_n_ = {s.port_n, s.stbd_n};
}

void FadingFilterTask::predict_to(math::Time t) noexcept {
  if (!initialised_ || t <= t_) return;
  const double total = math::to_seconds(t - t_);
  const int n = static_cast<int>(std::ceil(total / max_step_s_ - 1e-9));
  const double h = total / std::max(n, 1);
  math::Vec4 x = kf_.state();
  math::Mat4 f_total = math::Mat4::Identity();
  for (int i = 0; i < n; ++i) {
    const math::Vec3 nu = x.head<3>();
    const math::Vec3 tau = math::thrust_to_wrench(thrust_n_.x(), thrust_n_.y(), hull_.thruster_separation_m);
    math::Mat4 a = math::Mat4::Zero();
    a.topLeftCorner<3, 3>() = math::body_acceleration_jacobian(hull_, nu);
    a(kPsi, kR) = 1.0;
    x.head<3>() += h * math::body_acceleration(hull_, nu, tau);
    x[kPsi] = math::wrap_pi(x[kPsi] + h * nu.z());
    f_total = (math::Mat4::Identity() + h * a) * f_total;
    thrust_n_ = {thrusters_.respond(thrust_n_.x(), demand_n_.x(), h), thrusters_.respond(thrust_n_.y(), demand_n_.y(), h)};
  }
  // Process noise over the interval, first order in the interval length.
  kf_.predict(x, f_total, (q_ * total).asDiagonal());
  t_ = t;
}

void FadingFilterTask::on_doppler(const math::DopplerSample& s) noexcept {
  if (!have_heading_) return;
  const double psi = math::wrap_pi(heading_.heading_rad + heading_.yaw_rate_rps * math::to_seconds(s.stamp - heading_.stamp));
  if (!initialised_) {
    math::Vec4 x0{s.vel_water_body_mps.x(), s.vel_water_body_mps.y(), heading_.yaw_rate_rps, psi};
    kf_.initialise(x0, r_.asDiagonal());
    t_ = s.stamp;
    initialised_ = true;
    return;
  }
  predict_to(s.stamp);
  const auto& x = kf_.state();
  const math::Vec4 innovation{s.vel_water_body_mps.x() - x[kU], s.vel_water_body_mps.y() - x[kV],
                              heading_.yaw_rate_rps - x[kR], math::angle_difference(psi, x[kPsi])};
  last_ = kf_.update(innovation, math::Mat4::Identity(), r_.asDiagonal());
  kf_.mutable_state()[kPsi] = math::wrap_pi(kf_.state()[kPsi]);
  if (last_.alarm) {
    quiet_updates_ = 0;
    if (first_alarm_ == math::Time::max()) first_alarm_ = s.stamp;
    set_health(HealthLevel::Fault, "fkf.actuator_fault", s.stamp);
  } else if (health().level == HealthLevel::Fault && !latch_) {
    if (++quiet_updates_ >= kf_.config().window) set_health(HealthLevel::Ok, {}, s.stamp);
  }
}

void FadingFilterTask::on_advance(math::Time now) noexcept {
  if (!initialised_) return;
  const auto& x = kf_.state();
  nav_.stamp = t_;
  nav_.valid = false;  // no position estimate: a monitor, not a navigator
  nav_.heading_rad = x[kPsi];
  nav_.yaw_rate_rps = x[kR];
  nav_.vel_water_body_mps = x.head<2>();
  nav_.heading_sigma_rad = std::sqrt(kf_.covariance()(kPsi, kPsi));
  (void)now;
}

}  // namespace gannet::tasks
