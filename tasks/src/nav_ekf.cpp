#include "gannet/tasks/nav_ekf.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/math/statistics.hpp"

namespace gannet::tasks {

NavEkf::NavEkf(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters,
               const NavEkfConfig& config) noexcept
    : hull_(hull), thrusters_(thrusters), config_(config) {
  gate1_ = math::chi_square_quantile(config_.gate_probability, 1.0);
  gate2_ = math::chi_square_quantile(config_.gate_probability, 2.0);
  gate3_ = math::chi_square_quantile(config_.gate_probability, 3.0);
}

void NavEkf::initialise(math::Time t, const State& x0, const Covariance& p0) noexcept {
  t_ = t;
  x_ = x0;
  x_[kPsi] = math::wrap_pi(x_[kPsi]);
  p_ = p0;
  if (!config_.estimate_current) {
    x_.tail<2>().setZero();
    p_.bottomRows<2>().setZero();
    p_.rightCols<2>().setZero();
  }
  initialised_ = true;
}

void NavEkf::set_command(const math::ThrusterCommand& cmd) noexcept {
  if (initialised_ && cmd.stamp > t_) predict_to(cmd.stamp);
  demand_n_ = {cmd.port_n, cmd.stbd_n};
}

math::Vec3 NavEkf::wrench() const noexcept {
  return math::thrust_to_wrench(thrust_n_.x(), thrust_n_.y(), hull_.thruster_separation_m);
}

NavEkf::State NavEkf::dynamics(const State& x, const math::Vec3& tau) const noexcept {
  State f;
  f.head<2>() = math::body_to_ned(x.segment<2>(kU), x[kPsi]) + x.segment<2>(kCurN);
  f[kPsi] = x[kR];
  f.segment<3>(kU) = math::body_acceleration(hull_, x.segment<3>(kU), tau);
  f.segment<2>(kCurN).setZero();  // random walk
  return f;
}

NavEkf::Covariance NavEkf::jacobian(const State& x) const noexcept {
  const double c = std::cos(x[kPsi]);
  const double s = std::sin(x[kPsi]);
  const double u = x[kU];
  const double v = x[kV];
  Covariance j = Covariance::Zero();
  j(kPosN, kPsi) = -u * s - v * c;
  j(kPosN, kU) = c;
  j(kPosN, kV) = -s;
  j(kPosE, kPsi) = u * c - v * s;
  j(kPosE, kU) = s;
  j(kPosE, kV) = c;
  j(kPosN, kCurN) = 1.0;
  j(kPosE, kCurE) = 1.0;
  j(kPsi, kR) = 1.0;
  j.block<3, 3>(kU, kU) = math::body_acceleration_jacobian(hull_, x.segment<3>(kU));
  return j;
}

void NavEkf::propagate(double dt_s) noexcept {
  // The filter's thruster model advances with the state: thrust at the start of each
  // sub-step drives it (REFERENCE.md §2.2, Euler).
  const State f = dynamics(x_, wrench());
  const Covariance j = jacobian(x_);
  x_ += dt_s * f;
  x_[kPsi] = math::wrap_pi(x_[kPsi]);
  // P ← F P Fᵀ with F = I + dt J, as P + dt (A + Aᵀ) + dt² A Jᵀ with A = J P, using the
  // fixed sparsity of J (kinematics rows: heading, surge, sway and one current; heading row:
  // yaw rate; the 3 × 3 dynamics block; nothing for the current's random walk): about a
  // quarter of the multiplications of the dense product, the same result to rounding.
  static constexpr int kNone = -1;
  static constexpr int kCols[kStates][4] = {{kPsi, kU, kV, kCurN}, {kPsi, kU, kV, kCurE},
                                            {kR, kNone, kNone, kNone},  {kU, kV, kR, kNone},
                                            {kU, kV, kR, kNone},        {kU, kV, kR, kNone},
                                            {kNone, kNone, kNone, kNone}, {kNone, kNone, kNone, kNone}};
  Covariance a = Covariance::Zero();  // J P
  for (int i = 0; i < kStates; ++i)
    for (int c : kCols[i])
      if (c != kNone) a.row(i) += j(i, c) * p_.row(c);
  Covariance ajt = Covariance::Zero();  // A Jᵀ = J P Jᵀ
  for (int col = 0; col < kStates; ++col)
    for (int c : kCols[col])
      if (c != kNone) ajt.col(col) += j(col, c) * a.col(c);
  p_ += dt_s * (a + a.transpose()) + (dt_s * dt_s) * ajt;
  const double qc = config_.estimate_current ? config_.q_current_m2_per_s3 : 0.0;
  const double q[kStates] = {config_.q_position_m2_per_s, config_.q_position_m2_per_s, config_.q_heading_rad2_per_s,
                             config_.q_surge_m2_per_s3,   config_.q_sway_m2_per_s3,    config_.q_yaw_rad2_per_s3,
                             qc,                          qc};
  for (int i = 0; i < kStates; ++i) p_(i, i) += q[i] * dt_s;
  thrust_n_ = {thrusters_.respond(thrust_n_.x(), demand_n_.x(), dt_s),
               thrusters_.respond(thrust_n_.y(), demand_n_.y(), dt_s)};
}

void NavEkf::predict_to(math::Time t) noexcept {
  if (!initialised_ || t <= t_) return;
  double remaining = math::to_seconds(t - t_);
  const double max_step = std::max(config_.max_predict_step_s, 1e-4);
  const int n = static_cast<int>(std::ceil(remaining / max_step - 1e-9));
  const double h = remaining / std::max(n, 1);
  for (int i = 0; i < n; ++i) propagate(h);
  t_ = t;
}

double NavEkf::age_s(math::Time stamp) const noexcept { return math::to_seconds(t_ - stamp); }

template <int M>
MeasurementResult NavEkf::apply(const math::Vec<M>& innovation, const math::Mat<M, kStates>& h,
                                const math::Mat<M, M>& r, double gate, double& nis_out) noexcept {
  const math::Mat<M, kStates> hp = h * p_;
  const math::Mat<M, M> s = hp * h.transpose() + r;
  // S is at most 3 × 3 and symmetric positive definite (R > 0): its closed-form inverse is
  // cheaper than a factorisation, whose solve with an M × 8 right-hand side takes Eigen's
  // general blocked path. A singular S gives a non-finite NIS, which the gate rejects.
  static_assert(M <= 3);
  const math::Mat<M, M> s_inv = s.inverse();
  nis_out = innovation.dot(s_inv * innovation);
  if (!(nis_out <= gate)) return MeasurementResult::Rejected;
  const math::Mat<kStates, M> k = hp.transpose() * s_inv;
  x_ += k * innovation;
  x_[kPsi] = math::wrap_pi(x_[kPsi]);
  // Joseph form (I − KH) P (I − KH)ᵀ + K R Kᵀ, expanded so that every product is 8 × M × 8:
  // P − K HP − (K HP)ᵀ + K (HPHᵀ + R) Kᵀ = P − K HP − (K HP)ᵀ + K S Kᵀ (the same expression,
  // still valid for a suboptimal gain, at an eighth of the two dense 8 × 8 × 8 products).
  const Covariance khp = k * hp;
  p_ += k * s * k.transpose() - khp - khp.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
  return MeasurementResult::Accepted;
}

MeasurementResult NavEkf::update_gps(const math::GpsFix& fix) noexcept {
  if (!initialised_) return MeasurementResult::NotInitialised;
  if (fix.stamp > t_) predict_to(fix.stamp);
  const double age = std::max(0.0, age_s(fix.stamp));
  if (age > config_.max_measurement_age_s) return MeasurementResult::Stale;
  const double c = std::cos(x_[kPsi]);
  const double s = std::sin(x_[kPsi]);
  const double u = x_[kU];
  const double v = x_[kV];
  // Velocity over ground: through the water plus the current (REFERENCE.md §1.1's model).
  const math::Vec2 vel_ned = math::Vec2{c * u - s * v, s * u + c * v} + x_.segment<2>(kCurN);
  const math::Vec2 predicted = x_.head<2>() - age * vel_ned;
  math::Mat<2, kStates> h = math::Mat<2, kStates>::Zero();
  h(0, kPosN) = 1.0;
  h(1, kPosE) = 1.0;
  h(0, kPsi) = -age * (-s * u - c * v);
  h(1, kPsi) = -age * (c * u - s * v);
  h(0, kU) = -age * c;
  h(1, kU) = -age * s;
  h(0, kV) = age * s;
  h(1, kV) = -age * c;
  h(0, kCurN) = -age;
  h(1, kCurE) = -age;
  const double sigma = std::isfinite(fix.sigma_m) && fix.sigma_m > 0.0 ? fix.sigma_m : config_.gps_sigma_m;
  const math::Mat2 r = math::Mat2::Identity() * (sigma * sigma);
  return apply<2>(fix.pos_ned_m - predicted, h, r, gate2_, last_gps_nis_);
}

MeasurementResult NavEkf::update_heading(const math::HeadingSample& sample) noexcept {
  if (!initialised_) return MeasurementResult::NotInitialised;
  if (sample.stamp > t_) predict_to(sample.stamp);
  const double age = std::max(0.0, age_s(sample.stamp));
  if (age > config_.max_measurement_age_s) return MeasurementResult::Stale;
  if (!sample.yaw_rate_valid) {  // a compass without a rate of turn (HDT alone): heading only
    math::Vec<1> innovation{math::angle_difference(sample.heading_rad, x_[kPsi] - age * x_[kR])};
    math::Mat<1, kStates> h = math::Mat<1, kStates>::Zero();
    h(0, kPsi) = 1.0;
    h(0, kR) = -age;
    math::Mat<1, 1> r;
    r(0, 0) = config_.heading_sigma_rad * config_.heading_sigma_rad;
    return apply<1>(innovation, h, r, gate1_, last_heading_nis_);
  }
  math::Vec2 innovation{math::angle_difference(sample.heading_rad, x_[kPsi] - age * x_[kR]),
                        sample.yaw_rate_rps - x_[kR]};
  math::Mat<2, kStates> h = math::Mat<2, kStates>::Zero();
  h(0, kPsi) = 1.0;
  h(0, kR) = -age;
  h(1, kR) = 1.0;
  math::Mat2 r = math::Mat2::Zero();
  r(0, 0) = config_.heading_sigma_rad * config_.heading_sigma_rad;
  r(1, 1) = config_.compass_rate_sigma_rps * config_.compass_rate_sigma_rps;
  return apply<2>(innovation, h, r, gate2_, last_heading_nis_);
}

MeasurementResult NavEkf::update_imu(const math::ImuSample& sample) noexcept {
  if (!initialised_) return MeasurementResult::NotInitialised;
  if (sample.stamp > t_) predict_to(sample.stamp);
  const double age = std::max(0.0, age_s(sample.stamp));
  if (age > config_.max_measurement_age_s) return MeasurementResult::Stale;
  const double u = x_[kU];
  const double v = x_[kV];
  const double r = x_[kR];
  if (!config_.use_accelerometers) {
    math::Vec<1> innovation{sample.yaw_rate_rps - r};
    math::Mat<1, kStates> h = math::Mat<1, kStates>::Zero();
    h(0, kR) = 1.0;
    math::Mat<1, 1> rr{config_.gyro_sigma_rps * config_.gyro_sigma_rps};
    return apply<1>(innovation, h, rr, gate1_, last_imu_nis_);
  }
  // Earth-relative acceleration in body axes: (u̇ − r v, v̇ + r u) with ν̇ from the model.
  const math::Vec3 nu_dot = math::body_acceleration(hull_, x_.segment<3>(kU), wrench());
  const math::Mat3 jn = math::body_acceleration_jacobian(hull_, x_.segment<3>(kU));
  math::Vec3 innovation{sample.yaw_rate_rps - r, sample.accel_body_mps2.x() - (nu_dot.x() - r * v),
                        sample.accel_body_mps2.y() - (nu_dot.y() + r * u)};
  math::Mat<3, kStates> h = math::Mat<3, kStates>::Zero();
  h(0, kR) = 1.0;
  h.block<1, 3>(1, kU) = jn.row(0);
  h(1, kV) -= r;
  h(1, kR) -= v;
  h.block<1, 3>(2, kU) = jn.row(1);
  h(2, kU) += r;
  h(2, kR) += u;
  math::Mat3 rr = math::Mat3::Zero();
  rr(0, 0) = config_.gyro_sigma_rps * config_.gyro_sigma_rps;
  rr(1, 1) = rr(2, 2) = config_.accel_sigma_mps2 * config_.accel_sigma_mps2;
  return apply<3>(innovation, h, rr, gate3_, last_imu_nis_);
}

MeasurementResult NavEkf::update_doppler(const math::DopplerSample& sample) noexcept {
  if (!initialised_) return MeasurementResult::NotInitialised;
  if (sample.stamp > t_) predict_to(sample.stamp);
  const double age = std::max(0.0, age_s(sample.stamp));
  if (age > config_.max_measurement_age_s) return MeasurementResult::Stale;
  // The log measures (u, v) through the water; back-dated along the model's acceleration.
  const math::Vec3 nu_dot = math::body_acceleration(hull_, x_.segment<3>(kU), wrench());
  const math::Vec2 predicted = x_.segment<2>(kU) - age * nu_dot.head<2>();
  math::Mat<2, kStates> h = math::Mat<2, kStates>::Zero();
  h(0, kU) = 1.0;
  h(1, kV) = 1.0;
  const math::Mat2 r = math::Mat2::Identity() * (config_.doppler_sigma_mps * config_.doppler_sigma_mps);
  return apply<2>(sample.vel_water_body_mps - predicted, h, r, gate2_, last_doppler_nis_);
}

void NavEkf::reset_heading(double heading_rad, double var_rad2, double yaw_rate_var) noexcept {
  x_[kPsi] = math::wrap_pi(heading_rad);
  p_.row(kPsi).setZero();
  p_.col(kPsi).setZero();
  p_(kPsi, kPsi) = var_rad2;
  p_(kR, kR) = std::max(p_(kR, kR), yaw_rate_var);
}

void NavEkf::reset_position(const math::Vec2& pos, double var_m2) noexcept {
  x_.head<2>() = pos;
  p_.topRows<2>().setZero();
  p_.leftCols<2>().setZero();
  p_(0, 0) = p_(1, 1) = var_m2;
}

void NavEkf::save(StateWriter& out) const {
  out.put(initialised_);
  out.put(t_);
  out.put_matrix(x_);
  out.put_matrix(p_);
  out.put_matrix(demand_n_);
  out.put_matrix(thrust_n_);
  out.put(last_gps_nis_), out.put(last_heading_nis_), out.put(last_imu_nis_), out.put(last_doppler_nis_);
}

bool NavEkf::load(StateReader& in) noexcept {
  initialised_ = in.flag();
  t_ = in.time();
  in.matrix(x_);
  in.matrix(p_);
  in.matrix(demand_n_);
  in.matrix(thrust_n_);
  last_gps_nis_ = in.real(), last_heading_nis_ = in.real(), last_imu_nis_ = in.real(), last_doppler_nis_ = in.real();
  bool fits = x_.allFinite() && p_.allFinite() && demand_n_.allFinite() && thrust_n_.allFinite();
  for (int i = 0; i < kStates; ++i) fits = fits && p_(i, i) >= 0.0;
  fits = fits && (p_ - p_.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + p_.cwiseAbs().maxCoeff());
  if (!fits) in.reject();
  return fits;
}

}  // namespace gannet::tasks
