#pragma once
// Covariance matching for the water current's random-walk intensity, on the navigation
// filter's own current estimate (nav_ekf.hpp's current states).

#include <array>
#include <cstdint>

#include "gannet/math/time.hpp"
#include "gannet/math/types.hpp"

namespace gannet::tasks {

/// Bounds and time scales of CurrentIntensityEstimator (nav.ekf's parameters of the same names).
struct CurrentIntensityConfig {
  double floor_m2_per_s3 = 1e-7;    ///< least intensity allowed for (a steady stream's residual change)
  double ceiling_m2_per_s3 = 1e-5;  ///< most intensity allowed for, and the value until a window has filled
  double window_s = 300.0;          ///< long window W; the short one is W / 3
  /// Time constant towards a larger estimate: below the 40 s settling time of the current
  /// estimate (REFERENCE.md §1.1), so the filter widens before a change has settled into position.
  double rise_s = 30.0;
  /// Time constant towards a smaller one: the long window, as the estimate cannot say "no
  /// change" faster than the window it measures over.
  double release_s = 300.0;
};

/// The intensity q ((m/s)²/s per axis) of the current's random walk that the filter's own
/// current estimate shows. A random walk of intensity q moves by a variance q W per axis over W
/// seconds; the estimate's increments over W carry its own error on top, at most P(t) + P(t − W)
/// (the filter's variance of the current at both ends; less when the errors are correlated), so
///   q̂_W = Σ_axes [(ĉ(t) − ĉ(t − W))² − P(t) − P(t − W)] / (2 W),
/// taken over W and W / 3 (a change that has just begun shows in the short window first) and the
/// larger kept. The intensity moves towards q̂ with time constant rise_s when q̂ is larger and
/// release_s when it is smaller (fast attack, slow release: it errs towards allowing too much
/// change), clamped to [floor, ceiling]. It starts at the ceiling and stays there until the short
/// window has filled, so a filter converging from its initial uncertainty is as before.
///
/// Sampled every W / kSamplesPerWindow; fixed-size ring, noexcept, no allocation.
class CurrentIntensityEstimator {
 public:
  static constexpr int kSamplesPerWindow = 30;

  explicit CurrentIntensityEstimator(const CurrentIntensityConfig& config = {}) noexcept;

  /// Back to the ceiling with no samples (a start, a restore: the conservative value).
  void reset() noexcept;
  /// Feeds the filter's current estimate (NED, m/s) and its per-axis variance ((m/s)²) at t;
  /// returns the intensity to use from t on. Calls between samples only return it.
  double update(math::Time t, const math::Vec2& current_ned_mps, const math::Vec2& variance_m2_per_s2) noexcept;
  double intensity() const noexcept { return q_; }
  const CurrentIntensityConfig& config() const noexcept { return config_; }

 private:
  struct Sample {
    math::Vec2 current = math::Vec2::Zero();
    math::Vec2 variance = math::Vec2::Zero();
  };
  double estimate_over(int samples_back, const Sample& now) const noexcept;

  CurrentIntensityConfig config_;
  double period_s_ = 10.0;
  double q_ = 0.0;
  std::array<Sample, kSamplesPerWindow + 1> ring_{};
  int head_ = 0;   ///< next slot to write
  int count_ = 0;  ///< samples held, at most ring_.size()
  bool have_time_ = false;
  math::Time next_sample_{};
};

}  // namespace gannet::tasks
