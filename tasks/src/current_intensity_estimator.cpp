#include "gannet/tasks/current_intensity_estimator.hpp"

#include <algorithm>

#include "gannet/math/time.hpp"

namespace gannet::tasks {

CurrentIntensityEstimator::CurrentIntensityEstimator(const CurrentIntensityConfig& config) noexcept
    : config_(config) {
  config_.ceiling_m2_per_s3 = std::max(config_.ceiling_m2_per_s3, 0.0);
  config_.floor_m2_per_s3 = std::clamp(config_.floor_m2_per_s3, 0.0, config_.ceiling_m2_per_s3);
  period_s_ = std::max(config_.window_s, 1e-3) / kSamplesPerWindow;
  reset();
}

void CurrentIntensityEstimator::reset() noexcept {
  q_ = config_.ceiling_m2_per_s3;
  head_ = count_ = 0;
  have_time_ = false;
}

double CurrentIntensityEstimator::estimate_over(int samples_back, const Sample& now) const noexcept {
  const int size = static_cast<int>(ring_.size());
  const Sample& then = ring_[static_cast<std::size_t>((head_ - 1 - samples_back + 2 * size) % size)];
  const math::Vec2 moved = now.current - then.current;
  // A variance is not negative: an estimate that moved less than its own error allows says the
  // current has not changed, not that it changed "negatively" (which would drop the intensity
  // at once instead of over release_s).
  const double excess = std::max(0.0, moved.squaredNorm() - (now.variance + then.variance).sum());
  return excess / (2.0 * samples_back * period_s_);
}

double CurrentIntensityEstimator::update(math::Time t, const math::Vec2& current_ned_mps,
                                         const math::Vec2& variance_m2_per_s2) noexcept {
  if (have_time_ && t < next_sample_) return q_;
  const math::Duration period = math::from_seconds(period_s_);
  next_sample_ = have_time_ ? std::max(next_sample_ + period, t) : t + period;
  have_time_ = true;
  const Sample now{current_ned_mps, variance_m2_per_s2};
  ring_[static_cast<std::size_t>(head_)] = now;
  head_ = (head_ + 1) % static_cast<int>(ring_.size());
  count_ = std::min(count_ + 1, static_cast<int>(ring_.size()));
  constexpr int kShort = kSamplesPerWindow / 3;
  if (count_ <= kShort) return q_;
  double raw = estimate_over(kShort, now);
  if (count_ > kSamplesPerWindow) raw = std::max(raw, estimate_over(kSamplesPerWindow, now));
  const double tau = raw > q_ ? config_.rise_s : config_.release_s;
  q_ += (raw - q_) * std::min(1.0, period_s_ / std::max(tau, 1e-9));
  q_ = std::clamp(q_, config_.floor_m2_per_s3, config_.ceiling_m2_per_s3);
  return q_;
}

}  // namespace gannet::tasks
