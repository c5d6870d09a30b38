#include "gannet/tasks/fading_filter_task.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

namespace {

math::Duration seconds(double s) { return std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

/// Correlation time of the unmodelled force behind the derived process noise (choice: the
/// scale of wave groups and gusts on these hulls; a white force of the same variance would be
/// q = 2 τ_c σ_a², the low-frequency density of a first-order Gauss–Markov process).
constexpr double kForceCorrelation_s = 1.0;

}  // namespace

const ParamSchema& FadingFilterTask::static_schema() {
  // REFERENCE.md §4: the fault is flagged when the normalised innovations exceed a χ²
  // threshold. Two statistics over the last `window` updates, each at half of
  // false_alarm_probability per update (FadingKalmanFilter): the bias one is χ²(Nz = 4) —
  // threshold χ²₁₋₅ₑ₋₇(4) = 34.8 — and the spread one χ²(4·window) — χ²₁₋₅ₑ₋₇(128) = 222.1 at
  // the default 32. The window is 8 s at 4 Hz: a fault's bias adds up over it (the bias
  // statistic grows with the window for a persistent mean, and stays χ²(4) without one), so a
  // 30 % loss on Morvarid's 2 × 60 N is found on the transect (over 4 s, only in the next
  // turn). At the Doppler log's 4 Hz that is 14 400 updates an hour, so with a
  // consistent filter at most 14 400 × 1e-6 = 0.014 updates an hour exceed either threshold
  // (a union bound: the overlapping windows are correlated, which only lowers the rate), i.e.
  // one every 70 h or more; persistence_s (8 consecutive flagged updates at the default) then
  // asks the exceedance to last, which a fault's persistent bias does and a single unlucky
  // window does not. Measured healthy runs: mean NIS 2.7–3.9 for 4 (docs/validation.md).
  static const ParamSchema schema{
      {"mode", ParamType::Text, "", std::string("single"), std::nullopt, std::nullopt,
       "fading: \"none\" (standard KF), \"single\" or \"multiple\" factors"},
      {"window", ParamType::Integer, "1", std::int64_t{32}, 1.0, 64.0,
       "innovations in the sample covariance and the detector sums (Doppler steps)"},
      {"false_alarm_probability", ParamType::Real, "1", 1e-6, 1e-12, 0.1, "detector false-alarm probability per update"},
      {"latch_fault", ParamType::Boolean, "1", true, std::nullopt, std::nullopt, "keep the fault until restarted"},
      {"arming_s", ParamType::Real, "s", 10.0, 0.0, 600.0,
       "the detector does not judge for this long after the filter (re)initialised"},
      {"persistence_s", ParamType::Real, "s", 2.0, 0.0, 60.0,
       "the detector must flag every update for this long before the fault is raised"},
      {"max_gap_s", ParamType::Real, "s", 1.0, 0.05, 60.0,
       "a Doppler or compass gap longer than this re-initialises the filter (and re-arms the detector)"},
      {"model_uncertainty", ParamType::Real, "1", 0.005, 1e-6, 0.5,
       "unmodelled force as a fraction of the thrusters' authority in each axis (derives the q_* left at 0)"},
      {"q_surge_m2_per_s3", ParamType::Real, "m^2/s^3", 0.0, 0.0, 10.0, "surge acceleration noise intensity; 0: derived"},
      {"q_sway_m2_per_s3", ParamType::Real, "m^2/s^3", 0.0, 0.0, 10.0, "sway acceleration noise intensity; 0: derived"},
      {"q_yaw_rad2_per_s3", ParamType::Real, "rad^2/s^3", 0.0, 0.0, 10.0, "yaw acceleration noise intensity; 0: derived"},
      {"q_heading_rad2_per_s", ParamType::Real, "rad^2/s", 1e-7, 0.0, 1.0, "heading process noise intensity"},
      {"doppler_sigma_mps", ParamType::Real, "m/s", 0.02, 1e-5, 1.0, "Doppler velocity sigma per axis"},
      {"heading_sigma_rad", ParamType::Real, "rad", 0.0087, 1e-5, 0.5, "compass heading sigma"},
      {"yaw_rate_sigma_rps", ParamType::Real, "rad/s", 0.002, 1e-6, 1.0, "attitude reference yaw-rate sigma"},
      {"max_predict_step_s", ParamType::Real, "s", 0.05, 1e-3, 1.0, "prediction sub-step bound"},
  };
  return schema;
}

const ParamSchema& FadingFilterTask::schema() const noexcept { return static_schema(); }

FadingFilterTask::FadingFilterTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters)
    : hull_(hull), thrusters_(thrusters) {}

math::Vec3 FadingFilterTask::process_noise_for(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters,
                                               double model_uncertainty) noexcept {
  // The thrusters are sized for the hull's drag at its top speed and for the sea it works in,
  // so their authority is the hull's own force scale: what the model leaves out (waves, wind,
  // a fouled hull, coefficients a few per cent off) is a fraction of it, in N and N·m, and
  // the same force is a larger acceleration on a light hull (the Otter's 80 kg) than on a
  // heavy one (Morvarid's 700 kg).
  const double force_n = model_uncertainty * 2.0 * thrusters.max_forward_n;
  const double moment_nm = model_uncertainty * thrusters.max_forward_n * hull.thruster_separation_m;
  auto q = [](double accel) { return 2.0 * kForceCorrelation_s * accel * accel; };
  return {q(force_n / hull.m11_kg), q(force_n / hull.m22_kg), q(moment_nm / hull.m33_kgm2)};
}

math::Diagnostics FadingFilterTask::do_validate(const ParamSet& p) const {
  const std::string mode = param_text(p, "mode", "single");
  if (mode == "none" || mode == "single" || mode == "multiple") return {};
  return {{"fkf.mode", "/mode", "mode must be \"none\", \"single\" or \"multiple\", got \"" + mode + "\"", {}}};
}

void FadingFilterTask::do_configure(const ParamSet& p) {
  FadingConfig c;
  const std::string mode = param_text(p, "mode", "single");
  c.mode = mode == "none" ? FadingMode::None : (mode == "multiple" ? FadingMode::Multiple : FadingMode::Single);
  c.window = static_cast<int>(param_integer(p, "window", 32));
  c.false_alarm_probability = param_real(p, "false_alarm_probability", 1e-6);
  kf_.configure(c);
  latch_ = param_bool(p, "latch_fault", true);
  arming_ = seconds(param_real(p, "arming_s", 10.0));
  persistence_ = seconds(param_real(p, "persistence_s", 2.0));
  max_gap_ = seconds(param_real(p, "max_gap_s", 1.0));
  const math::Vec3 derived = process_noise_for(hull_, thrusters_, param_real(p, "model_uncertainty", 0.005));
  auto pick = [](double given, double fallback) { return given > 0.0 ? given : fallback; };
  q_ << pick(param_real(p, "q_surge_m2_per_s3", 0.0), derived[0]), pick(param_real(p, "q_sway_m2_per_s3", 0.0), derived[1]),
      pick(param_real(p, "q_yaw_rad2_per_s3", 0.0), derived[2]), param_real(p, "q_heading_rad2_per_s", 1e-7);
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
  last_doppler_ = now;
  armed_at_ = math::Time::max();
  alarm_since_ = math::Time::max();
  demand_n_.setZero();
  thrust_n_.setZero();
  last_ = {};
  first_alarm_ = math::Time::max();
  quiet_updates_ = 0;
  reinits_ = 0;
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
  // The mean by RK4 on (u, v, r, ψ, T_port, T_stbd), as the plant integrates it: with Euler
  // on a hull that turns up to speed in a second, or with the thrust held over a sub-step
  // while it responds in 0.1 s, the prediction's own error is many σ of the sensors in hard
  // manoeuvres (Morvarid spinning at full differential thrust, the Otter starting).
  using State = math::Vec<6>;
  const math::Vec2 demand{thrusters_.saturate(demand_n_.x()), thrusters_.saturate(demand_n_.y())};
  const double tc = thrusters_.time_constant_s;
  auto derivative = [&](const State& s) {
    const math::Vec2 thrust = tc > 0.0 ? math::Vec2(s.segment<2>(4)) : demand;
    const math::Vec3 tau = math::thrust_to_wrench(thrust.x(), thrust.y(), hull_.thruster_separation_m);
    State d;
    d.head<3>() = math::body_acceleration(hull_, s.head<3>(), tau);
    d[3] = s[2];
    if (tc > 0.0) {
      d.segment<2>(4) = (demand - thrust) / tc;
    } else {
      d.segment<2>(4).setZero();
    }
    return d;
  };
  State x;
  x << kf_.state(), tc > 0.0 ? thrust_n_ : demand;
  math::Mat4 f_total = math::Mat4::Identity();
  for (int i = 0; i < n; ++i) {
    math::Mat4 a = math::Mat4::Zero();
    a.topLeftCorner<3, 3>() = math::body_acceleration_jacobian(hull_, x.head<3>());
    a(kPsi, kR) = 1.0;
    f_total = (math::Mat4::Identity() + h * a) * f_total;
    const State k1 = derivative(x);
    const State k2 = derivative(x + 0.5 * h * k1);
    const State k3 = derivative(x + 0.5 * h * k2);
    const State k4 = derivative(x + h * k3);
    x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  x[kPsi] = math::wrap_pi(x[kPsi]);
  thrust_n_ = x.segment<2>(4);
  // Process noise over the interval, first order in the interval length.
  kf_.predict(x.head<4>(), f_total, (q_ * total).asDiagonal());
  t_ = t;
}

void FadingFilterTask::on_doppler(const math::DopplerSample& s) noexcept {
  if (!have_heading_) return;
  // A gap in either sensor: the prediction across it has nothing to check it, and a filter
  // that starts again must converge before it is judged (arming_s).
  const bool gap = initialised_ && (s.stamp - last_doppler_ > max_gap_ || s.stamp - heading_.stamp > max_gap_);
  last_doppler_ = s.stamp;
  if (s.stamp - heading_.stamp > max_gap_) {
    if (gap) initialised_ = false, ++reinits_;
    return;  // no heading to go with it
  }
  if (gap) initialised_ = false, ++reinits_;
  if (!initialised_) {
    const double psi = math::wrap_pi(heading_.heading_rad + heading_.yaw_rate_rps * math::to_seconds(s.stamp - heading_.stamp));
    math::Vec4 x0{s.vel_water_body_mps.x(), s.vel_water_body_mps.y(), heading_.yaw_rate_rps, psi};
    kf_.initialise(x0, r_.asDiagonal());
    t_ = s.stamp;
    armed_at_ = s.stamp + arming_;
    alarm_since_ = math::Time::max();
    initialised_ = true;
    return;
  }
  predict_to(s.stamp);
  const auto& x = kf_.state();
  // The compass sample is up to one compass period older than the Doppler's: bring its rate
  // and heading to the Doppler's instant with the model's yaw acceleration at the estimate
  // (a hull that turns up to speed in a second, like the Otter, changes its rate by many σ of
  // the rate sensor in 0.1 s). What the model gets wrong over that time goes into R as the
  // yaw process noise over it.
  const double age_s = std::max(0.0, math::to_seconds(s.stamp - heading_.stamp));
  const math::Vec3 tau = math::thrust_to_wrench(thrust_n_.x(), thrust_n_.y(), hull_.thruster_separation_m);
  const double yaw_accel = math::body_acceleration(hull_, x.head<3>(), tau).z();
  const double rate = heading_.yaw_rate_rps + yaw_accel * age_s;
  const double psi = math::wrap_pi(heading_.heading_rad + (heading_.yaw_rate_rps + 0.5 * yaw_accel * age_s) * age_s);
  const math::Vec4 innovation{s.vel_water_body_mps.x() - x[kU], s.vel_water_body_mps.y() - x[kV], rate - x[kR],
                              math::angle_difference(psi, x[kPsi])};
  math::Vec4 r = r_;
  r[kR] += q_[kR] * age_s;
  last_ = kf_.update(innovation, math::Mat4::Identity(), r.asDiagonal());
  kf_.mutable_state()[kPsi] = math::wrap_pi(kf_.state()[kPsi]);
  judge(last_.alarm, s.stamp);
}

void FadingFilterTask::judge(bool alarm, math::Time stamp) noexcept {
  if (!alarm || stamp < armed_at_) {
    alarm_since_ = math::Time::max();
    if (health().level == HealthLevel::Fault && !latch_ && ++quiet_updates_ >= kf_.config().window)
      set_health(HealthLevel::Ok, {}, stamp);
    return;
  }
  quiet_updates_ = 0;
  if (alarm_since_ == math::Time::max()) alarm_since_ = stamp;
  if (stamp - alarm_since_ < persistence_ || health().level == HealthLevel::Fault) return;
  if (first_alarm_ == math::Time::max()) first_alarm_ = stamp;
  set_health(HealthLevel::Fault, "fkf.actuator_fault", stamp);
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

void FadingFilterTask::do_snapshot(StateWriter& out) const {
  out.put(initialised_), out.put(have_heading_);
  out.put(heading_.stamp), out.put(heading_.heading_rad), out.put(heading_.yaw_rate_rps), out.put(heading_.yaw_rate_valid);
  out.put(t_), out.put(armed_at_), out.put(last_doppler_), out.put(alarm_since_), out.put(first_alarm_);
  out.put_matrix(demand_n_), out.put_matrix(thrust_n_);
  out.put(quiet_updates_), out.put(reinits_);
  out.put_matrix(kf_.state()), out.put_matrix(kf_.covariance());
  // The innovation window as stored (version 2): the detector's statistics go on over the
  // same innovations instead of waiting `window` updates to refill.
  out.put(kf_.window_count()), out.put(kf_.window_next());
  for (int i = 0; i < kf_.window_count(); ++i)
    out.put_matrix(kf_.window_innovation(i)), out.put_matrix(kf_.window_s0(i)), out.put(kf_.window_nis(i));
}

RestoreResult FadingFilterTask::do_restore(StateReader& in) noexcept {
  const bool initialised = in.flag(), have_heading = in.flag();
  math::HeadingSample heading;
  heading.stamp = in.time();
  heading.heading_rad = in.real();
  heading.yaw_rate_rps = in.real();
  heading.yaw_rate_valid = in.flag();
  const math::Time t = in.time(), armed_at = in.time(), last_doppler = in.time(), alarm_since = in.time(), first_alarm = in.time();
  math::Vec2 demand, thrust;
  in.matrix(demand), in.matrix(thrust);
  const int quiet = static_cast<int>(in.integer(0, 1 << 30));
  const auto reinits = static_cast<std::uint32_t>(in.integer(0, 1 << 30));
  Filter::State x;
  Filter::Covariance p;
  in.matrix(x), in.matrix(p);
  const int count = static_cast<int>(in.integer(0, kf_.config().window));
  const int next = static_cast<int>(in.integer(0, kf_.config().window - 1));
  std::array<Filter::Meas, Filter::kMaxWindow> innovations{};
  std::array<Filter::MeasCovariance, Filter::kMaxWindow> s0{};
  std::array<double, Filter::kMaxWindow> nis{};
  bool fits = x.allFinite() && p.allFinite() && demand.allFinite() && thrust.allFinite();
  for (int i = 0; i < count && i < Filter::kMaxWindow; ++i) {
    const auto k = static_cast<std::size_t>(i);
    in.matrix(innovations[k]), in.matrix(s0[k]);
    nis[k] = in.real();
    fits = fits && innovations[k].allFinite() && s0[k].allFinite() && std::isfinite(nis[k]) && nis[k] >= 0.0;
  }
  for (int i = 0; i < 4; ++i) fits = fits && p(i, i) >= 0.0;
  if (!fits) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  initialised_ = initialised, have_heading_ = have_heading, heading_ = heading;
  t_ = t, armed_at_ = armed_at, last_doppler_ = last_doppler, alarm_since_ = alarm_since, first_alarm_ = first_alarm;
  demand_n_ = demand, thrust_n_ = thrust;
  quiet_updates_ = quiet, reinits_ = reinits;
  kf_.initialise(x, p);
  if (!kf_.restore_window(count, next, [&](int i, Filter::Meas& v, Filter::MeasCovariance& s, double& n) {
        const auto k = static_cast<std::size_t>(i);
        v = innovations[k], s = s0[k], n = nis[k];
      }))
    return RestoreResult::BadValue;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
