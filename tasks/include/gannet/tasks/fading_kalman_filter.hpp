#pragma once
// Adaptive fading Kalman filter with fault detection (REFERENCE.md §4), for a discretised
// linear (or linearised) model supplied by the caller at each step.
//
// When the windowed sample covariance of the innovations Ĉ_ν exceeds the theoretical
// H P⁻ Hᵀ + R, the predicted covariance is inflated:
//   single factor:    λ = max(1, tr(Ĉ_ν − R) / tr(H P⁻ Hᵀ)),  P⁻ ← λ P⁻;
//   multiple factors: λ_j = max(1, (Ĉ_ν − R)_jj / (H P⁻ Hᵀ)_jj) per measurement channel, each
//                     state takes the largest λ_j of the channels that observe it (exact when
//                     H selects states), P⁻ ← Λ^½ P⁻ Λ^½.
// Fault detection, both statistics against the *un-faded* innovation covariance S₀ over the
// last M updates, each at half the configured false-alarm probability per update:
//   spread: Σ νᵀ S₀⁻¹ ν ~ χ²(M·Nz)  (innovations larger than they should be);
//   bias:   (Σ ν)ᵀ (Σ S₀)⁻¹ (Σ ν) ~ χ²(Nz)  (innovations with a persistent mean — what a wrong
//           control distribution produces, and what fading alone would hide by following the
//           measurements more closely). Mode None is the standard Kalman filter (same
// detector), the reference the fading variants are compared with.
// Every member is noexcept and allocation-free (fixed-size Eigen, fixed window storage).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "gannet/math/statistics.hpp"
#include "gannet/math/types.hpp"

namespace gannet::tasks {

enum class FadingMode : std::uint8_t { None, Single, Multiple };

struct FadingConfig {
  FadingMode mode = FadingMode::Single;
  int window = 8;                        ///< innovations in Ĉ_ν and in the detector sum
  double false_alarm_probability = 1e-4; ///< per update, for the detector threshold
  double max_factor = 1e4;               ///< bound on each fading factor
};

/// Outcome of one update.
template <int Nx>
struct FadingUpdate {
  double nis = 0.0;            ///< νᵀ S⁻¹ ν with the un-faded S
  double windowed_nis = 0.0;   ///< sum of the last `window` nis values (spread statistic)
  double bias_statistic = 0.0; ///< (Σν)ᵀ(ΣS₀)⁻¹(Σν) over the window
  bool alarm = false;          ///< either statistic above its threshold
  math::Vec<Nx> factors = math::Vec<Nx>::Ones();  ///< fading factor applied to each state
};

template <int Nx, int Nz, int MaxWindow = 64>
class FadingKalmanFilter {
 public:
  using State = math::Vec<Nx>;
  using Covariance = math::Mat<Nx, Nx>;
  using Meas = math::Vec<Nz>;
  using MeasCovariance = math::Mat<Nz, Nz>;
  static constexpr int kMaxWindow = MaxWindow;

  explicit FadingKalmanFilter(const FadingConfig& config = {}) noexcept { configure(config); }

  /// Sets mode, window (clamped to [1, MaxWindow]) and the detector threshold.
  void configure(const FadingConfig& config) noexcept {
    config_ = config;
    config_.window = std::clamp(config.window, 1, MaxWindow);
    const double p = 1.0 - 0.5 * config_.false_alarm_probability;
    threshold_ = math::chi_square_quantile(p, static_cast<double>(config_.window * Nz));
    bias_threshold_ = math::chi_square_quantile(p, static_cast<double>(Nz));
    reset_window();
  }

  void initialise(const State& x0, const Covariance& p0) noexcept {
    x_ = x0;
    p_ = p0;
    reset_window();
  }

  /// Prediction: the caller gives the predicted state and the transition matrix F (the
  /// linear model's, or the Jacobian of a nonlinear one) with the discrete process noise.
  void predict(const State& x_pred, const Covariance& f, const Covariance& q) noexcept {
    x_ = x_pred;
    p_ = f * p_ * f.transpose() + q;
  }

  /// Measurement update with innovation ν = z − H x⁻ (angles already wrapped by the caller).
  FadingUpdate<Nx> update(const Meas& innovation, const math::Mat<Nz, Nx>& h, const math::Mat<Nz, Nz>& r) noexcept {
    FadingUpdate<Nx> out;
    const math::Mat<Nz, Nz> hph = h * p_ * h.transpose();
    const math::Mat<Nz, Nz> s0 = hph + r;
    out.nis = innovation.dot(s0.ldlt().solve(innovation));

    // Window of innovations and their NIS (fixed storage, overwrite oldest).
    const auto slot = static_cast<std::size_t>(next_);
    innovations_[slot] = innovation;
    s0_[slot] = s0;
    nis_[slot] = out.nis;
    next_ = (next_ + 1) % config_.window;
    count_ = std::min(count_ + 1, config_.window);
    math::Mat<Nz, Nz> c = math::Mat<Nz, Nz>::Zero();
    math::Mat<Nz, Nz> s_sum = math::Mat<Nz, Nz>::Zero();
    Meas v_sum = Meas::Zero();
    double nis_sum = 0.0;
    for (int i = 0; i < count_; ++i) {
      const auto& v = innovations_[static_cast<std::size_t>(i)];
      c += v * v.transpose();
      v_sum += v;
      s_sum += s0_[static_cast<std::size_t>(i)];
      nis_sum += nis_[static_cast<std::size_t>(i)];
    }
    c /= static_cast<double>(count_);
    out.windowed_nis = nis_sum;
    out.bias_statistic = v_sum.dot(s_sum.ldlt().solve(v_sum));
    out.alarm = count_ == config_.window && (nis_sum > threshold_ || out.bias_statistic > bias_threshold_);

    if (config_.mode == FadingMode::Single) {
      const double denom = hph.trace();
      const double lambda = denom > 0.0 ? std::clamp((c - r).trace() / denom, 1.0, config_.max_factor) : 1.0;
      out.factors.setConstant(lambda);
      p_ *= lambda;
    } else if (config_.mode == FadingMode::Multiple) {
      out.factors.setOnes();
      for (int j = 0; j < Nz; ++j) {
        const double denom = hph(j, j);
        const double lj = denom > 0.0 ? std::clamp((c(j, j) - r(j, j)) / denom, 1.0, config_.max_factor) : 1.0;
        for (int i = 0; i < Nx; ++i) {
          if (h(j, i) != 0.0) out.factors[i] = std::max(out.factors[i], lj);
        }
      }
      const State root = out.factors.cwiseSqrt();
      p_ = root.asDiagonal() * p_ * root.asDiagonal();
    }

    const math::Mat<Nz, Nz> s = h * p_ * h.transpose() + r;
    const Eigen::LDLT<math::Mat<Nz, Nz>> ldlt(s);
    const math::Mat<Nx, Nz> k = ldlt.solve(h * p_).transpose();
    x_ += k * innovation;
    const Covariance ikh = Covariance::Identity() - k * h;
    p_ = ikh * p_ * ikh.transpose() + k * r * k.transpose();
    p_ = 0.5 * (p_ + p_.transpose());
    return out;
  }

  const State& state() const noexcept { return x_; }
  State& mutable_state() noexcept { return x_; }
  const Covariance& covariance() const noexcept { return p_; }
  double threshold() const noexcept { return threshold_; }
  double bias_threshold() const noexcept { return bias_threshold_; }
  const FadingConfig& config() const noexcept { return config_; }

  /// The innovation window, for a checkpoint: how many entries it holds, where the next one
  /// goes, and entry i (0 ≤ i < window_count()) as it is stored.
  int window_count() const noexcept { return count_; }
  int window_next() const noexcept { return next_; }
  const Meas& window_innovation(int i) const noexcept { return innovations_[static_cast<std::size_t>(i)]; }
  const math::Mat<Nz, Nz>& window_s0(int i) const noexcept { return s0_[static_cast<std::size_t>(i)]; }
  double window_nis(int i) const noexcept { return nis_[static_cast<std::size_t>(i)]; }
  /// Refills the window from a checkpoint (after initialise(), which empties it). `entry(i, v,
  /// s0, nis)` gives entry i. False (window left empty) if count/next do not fit the window.
  template <class Entry>
  bool restore_window(int count, int next, Entry&& entry) noexcept {
    reset_window();
    if (count < 0 || count > config_.window || next < 0 || next >= config_.window || (count < config_.window && next != count))
      return false;
    for (int i = 0; i < count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      entry(i, innovations_[k], s0_[k], nis_[k]);
    }
    count_ = count;
    next_ = next;
    return true;
  }

 private:
  void reset_window() noexcept {
    next_ = 0;
    count_ = 0;
  }

  FadingConfig config_{};
  double threshold_ = 0.0;
  double bias_threshold_ = 0.0;
  State x_ = State::Zero();
  Covariance p_ = Covariance::Identity();
  std::array<Meas, static_cast<std::size_t>(MaxWindow)> innovations_{};
  std::array<math::Mat<Nz, Nz>, static_cast<std::size_t>(MaxWindow)> s0_{};
  std::array<double, static_cast<std::size_t>(MaxWindow)> nis_{};
  int next_ = 0;
  int count_ = 0;
};

}  // namespace gannet::tasks
