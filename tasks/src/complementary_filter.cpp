#include "gannet/tasks/complementary_filter.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "gannet/math/frames.hpp"
#include "gannet/math/statistics.hpp"

namespace gannet::tasks {

ComplementaryFilter::ComplementaryFilter(const ComplementaryFilterConfig& config) noexcept
    : config_(config), k_(periodic_gain(config)),
      gate_(math::chi_square_quantile(config.gate_probability, 2.0)) {}

math::Vec2 ComplementaryFilter::periodic_gain(const ComplementaryFilterConfig& c) noexcept {
  // Iterate the periodic Riccati recursion of one axis until the gain at the fix step settles.
  const double h = c.doppler_period_s;
  math::Mat2 a;
  a << 1.0, h, 0.0, 1.0;
  math::Mat2 q = math::Mat2::Zero();
  q(0, 0) = c.design_position_psd_m2_per_s * h;
  q(1, 1) = c.design_current_psd_m2_per_s3 * h;
  const double r = c.design_gps_sigma_m * c.design_gps_sigma_m;
  math::Mat2 p = math::Mat2::Identity() * 100.0;
  math::Vec2 k = math::Vec2::Zero();
  const int period = std::max(c.steps_per_fix, 1);
  for (int iter = 0; iter < 20000; ++iter) {
    for (int s = 0; s < period; ++s) p = a * p * a.transpose() + q;
    const math::Vec2 k_new = p.col(0) / (p(0, 0) + r);
    p = p - k_new * p.row(0);
    if ((k_new - k).norm() < 1e-14) return k_new;
    k = k_new;
  }
  return k;
}

SettlingTimes ComplementaryFilter::settling_times(const ComplementaryFilterConfig& c, const math::Vec2& k,
                                                  double tolerance) noexcept {
  const double h = c.doppler_period_s;
  const int period = std::max(c.steps_per_fix, 1);
  auto settle = [&](math::Vec2 e, int index) {
    double last_outside = 0.0;
    double t = 0.0;
    for (int step = 1; step <= static_cast<int>(600.0 / h); ++step) {
      e.x() += h * e.y();
      t += h;
      // Checked before and after the correction: a real fix arrives with latency, so the
      // propagated (uncorrected) estimate is also an output for a while.
      if (std::abs(e[index]) > tolerance) last_outside = t;
      if (step % period == 0) e -= k * e.x();
      if (std::abs(e[index]) > tolerance) last_outside = t;
    }
    return last_outside;
  };
  return {settle({1.0, 0.0}, 0), settle({0.0, 1.0}, 1)};
}

void ComplementaryFilter::initialise(math::Time t, const math::Vec2& pos_ned_m, double pos_var_m2,
                                     double current_var) noexcept {
  t_ = t;
  x_ << pos_ned_m, 0.0, 0.0;
  p_.setZero();
  p_(0, 0) = p_(1, 1) = pos_var_m2;
  p_(2, 2) = p_(3, 3) = current_var;
  have_input_ = false;
  u_ned_.setZero();
  u_cov_.setZero();
  initialised_ = true;
}

void ComplementaryFilter::step(const math::DopplerSample& doppler, double heading_rad) noexcept {
  if (!initialised_) return;
  const double h = math::to_seconds(doppler.stamp - t_);
  if (h > 0.0 && have_input_) {
    x_.head<2>() += h * (u_ned_ + x_.tail<2>());
    // P ← A P Aᵀ + Q with A = [[I, hI], [0, I]]; the input noise enters the position only.
    math::Mat<4, 4> a = math::Mat<4, 4>::Identity();
    a.topRightCorner<2, 2>() = math::Mat2::Identity() * h;
    p_ = a * p_ * a.transpose();
    p_.topLeftCorner<2, 2>() += h * h * u_cov_;
    p_.bottomRightCorner<2, 2>() += math::Mat2::Identity() * (config_.current_walk_psd_m2_per_s3 * h);
  }
  if (h >= 0.0) t_ = doppler.stamp;
  // Input for the next interval; its covariance: Doppler noise (isotropic after rotation)
  // plus the heading error rotating the velocity, ∂(R v)/∂ψ σ_ψ.
  u_ned_ = math::body_to_ned(doppler.vel_water_body_mps, heading_rad);
  const math::Vec2 g{-u_ned_.y(), u_ned_.x()};
  u_cov_ = math::Mat2::Identity() * (config_.doppler_sigma_mps * config_.doppler_sigma_mps) +
           g * g.transpose() * (config_.heading_sigma_rad * config_.heading_sigma_rad);
  have_input_ = true;
}

MeasurementResult ComplementaryFilter::update_gps(const math::GpsFix& fix) noexcept {
  if (!initialised_) return MeasurementResult::NotInitialised;
  const double dt = math::to_seconds(fix.stamp - t_);
  if (std::abs(dt) > 1.0) return MeasurementResult::Stale;
  math::Mat<2, 4> hm = math::Mat<2, 4>::Zero();
  hm.leftCols<2>().setIdentity();
  hm.rightCols<2>() = math::Mat2::Identity() * dt;
  const math::Vec2 predicted = x_.head<2>() + dt * (u_ned_ + x_.tail<2>());
  const math::Vec2 innovation = fix.pos_ned_m - predicted;
  const double sigma = std::isfinite(fix.sigma_m) && fix.sigma_m > 0.0 ? fix.sigma_m : config_.gps_sigma_m;
  const math::Mat2 r = math::Mat2::Identity() * (sigma * sigma);
  const math::Mat2 s = hm * p_ * hm.transpose() + r;
  last_nis_ = innovation.dot(s.ldlt().solve(innovation));
  if (!(last_nis_ <= gate_)) return MeasurementResult::Rejected;
  math::Mat<4, 2> k = math::Mat<4, 2>::Zero();
  k.topRows<2>() = math::Mat2::Identity() * k_.x();
  k.bottomRows<2>() = math::Mat2::Identity() * k_.y();
  x_ += k * innovation;
  const math::Mat<4, 4> ikh = math::Mat<4, 4>::Identity() - k * hm;
  p_ = ikh * p_ * ikh.transpose() + k * r * k.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
  return MeasurementResult::Accepted;
}

void ComplementaryFilter::save(StateWriter& out) const {
  out.put(initialised_), out.put(have_input_), out.put(t_);
  out.put_matrix(x_), out.put_matrix(p_), out.put_matrix(u_ned_), out.put_matrix(u_cov_);
  out.put(last_nis_);
}

bool ComplementaryFilter::load(StateReader& in) noexcept {
  initialised_ = in.flag(), have_input_ = in.flag(), t_ = in.time();
  in.matrix(x_), in.matrix(p_), in.matrix(u_ned_), in.matrix(u_cov_);
  last_nis_ = in.real();
  bool fits = x_.allFinite() && p_.allFinite() && u_ned_.allFinite() && u_cov_.allFinite();
  for (int i = 0; i < 4; ++i) fits = fits && p_(i, i) >= 0.0;
  if (!fits) in.reject();
  return fits;
}

}  // namespace gannet::tasks
