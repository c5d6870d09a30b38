#pragma once
// The turn rate a hull sustains against its speed through the water, and its inverse: the
// fastest speed at which it still makes a given turn. Sampled once, at configure time, from the
// heading loop (HeadingController::max_turn_rate_at); read in the cycle by the laws that must
// not ask for more speed than the hull can turn at (control.speed's turn first, guidance.dock).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>

namespace gannet::tasks {

class TurnRateCurve {
 public:
  static constexpr std::size_t kSamples = 41;

  /// rates_rps[i]: the sustainable turn rate at i × speed_step_mps (the first kSamples kept).
  /// A step ≤ 0 or fewer than two samples leave the curve unknown.
  void set(std::span<const double> rates_rps, double speed_step_mps) noexcept {
    count_ = speed_step_mps > 0.0 ? std::min(rates_rps.size(), kSamples) : 0;
    std::copy_n(rates_rps.begin(), count_, rates_.begin());
    step_mps_ = speed_step_mps;
  }
  [[nodiscard]] bool known() const noexcept { return count_ >= 2; }

  /// What to ask for when no speed on the curve sustains the turn.
  enum class Beyond {
    FastestTurn,  ///< the speed of the curve's fastest turn (a chase: turn as fast as possible)
    InPlace,      ///< 0: turn in place (a capture: the least ground covered while turning)
  };
  /// The fastest speed through the water, m/s, at which the hull sustains |rate_rps|: +infinity
  /// when the curve is unknown or its top speed still turns that fast; for a turn faster than
  /// any on the curve, as `beyond` says. The curve need not be monotone (it may rise from rest
  /// and it falls once the hull is directionally unstable): the fastest sample that sustains the
  /// rate, interpolated to the crossing with the next one up. noexcept, no allocation.
  [[nodiscard]] double fastest_speed_sustaining(double rate_rps, Beyond beyond = Beyond::FastestTurn) const noexcept {
    constexpr double kNoLimit = std::numeric_limits<double>::infinity();
    if (!known()) return kNoLimit;
    const auto rates = std::span(rates_).first(count_);
    const double fastest = *std::max_element(rates.begin(), rates.end());
    if (std::abs(rate_rps) > fastest && beyond == Beyond::InPlace) return 0.0;
    const double need = std::min(std::abs(rate_rps), fastest);
    std::size_t i = rates.size() - 1;
    while (i > 0 && rates[i] < need) --i;
    if (i + 1 == rates.size()) return kNoLimit;
    const double drop = rates[i] - rates[i + 1];
    const double f = drop > 0.0 ? std::clamp((rates[i] - need) / drop, 0.0, 1.0) : 0.0;
    return (static_cast<double>(i) + f) * step_mps_;
  }

  /// The fastest speed at which the hull turns a heading error away at gain_per_s × |error|:
  /// what a law that must not outrun its turn asks at most. +infinity with no gain (≤ 0) or no
  /// curve. noexcept, no allocation.
  [[nodiscard]] double turn_limited_speed(double gain_per_s, double heading_error_rad, Beyond beyond) const noexcept {
    if (gain_per_s <= 0.0) return std::numeric_limits<double>::infinity();
    return fastest_speed_sustaining(gain_per_s * heading_error_rad, beyond);
  }

 private:
  std::array<double, kSamples> rates_{};
  std::size_t count_ = 0;
  double step_mps_ = 0.0;
};

}  // namespace gannet::tasks
