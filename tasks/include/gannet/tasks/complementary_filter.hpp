#pragma once
// DELFIM's multi-rate complementary Kalman filter (REFERENCE.md §1.1), per horizontal axis:
//   x(k+1) = A x(k) + B u(k),  x = [position, water current],  A = [[1, h], [0, 1]],
//   B = [h, 0]ᵀ,  u(k) = R(ψ) v_r (Doppler water-relative velocity rotated to NED),
//   y(k) = [1 0] x(k) on the steps with a GPS fix (every other step: GPS 2 Hz, Doppler 4 Hz).
// The gain is the steady-state *periodic* Kalman gain of this model for design noise
// intensities chosen to meet DELFIM's settling targets (REFERENCE.md §1.1 *choice*, instead
// of the original LMI design). The error covariance is propagated separately with the same
// fixed gain and the sensors' actual noise (Joseph form holds for any gain), so it is the true
// covariance of this suboptimal filter and can gate outliers and be checked by NEES.
// Both axes share the gain; x is stored as [p_n, p_e, c_n, c_e].

#include "gannet/tasks/task_state.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/math/types.hpp"
#include "gannet/tasks/nav_ekf.hpp"

namespace gannet::tasks {

struct ComplementaryFilterConfig {
  double doppler_period_s = 0.25;                 ///< h (REFERENCE.md §1.1: Doppler at 4 Hz)
  int steps_per_fix = 2;                          ///< GPS every other step
  // Design (gain) intensities: *tuning* parameters, not the sensor noise.
  double design_gps_sigma_m = 1.5;
  double design_position_psd_m2_per_s = 6.0;
  double design_current_psd_m2_per_s3 = 0.04;
  // Actual noise, for the covariance and the gate.
  double gps_sigma_m = 1.5;
  double doppler_sigma_mps = 0.02;
  double heading_sigma_rad = 0.0087;
  double current_walk_psd_m2_per_s3 = 0.0;        ///< how fast the real current may change
  double gate_probability = 0.999;
};

/// Settling times of the designed error dynamics: time after which the error of a unit step
/// stays within `tolerance` (5 %) of the step. Position: step in position error; current:
/// step in current error.
struct SettlingTimes {
  double position_s = 0.0;
  double current_s = 0.0;
};

class ComplementaryFilter {
 public:
  using State = math::Vec<4>;
  using Covariance = math::Mat<4, 4>;

  /// Computes the periodic steady-state gain (configuration time, no allocation).
  explicit ComplementaryFilter(const ComplementaryFilterConfig& config = {}) noexcept;

  /// Steady-state periodic Kalman gain [k_position, k_current] applied at fix steps.
  static math::Vec2 periodic_gain(const ComplementaryFilterConfig& c) noexcept;
  /// Settling times of the noise-free error recursion with gain k (simulated for 600 s).
  static SettlingTimes settling_times(const ComplementaryFilterConfig& c, const math::Vec2& k,
                                      double tolerance = 0.05) noexcept;

  void initialise(math::Time t, const math::Vec2& pos_ned_m, double pos_var_m2, double current_var) noexcept;
  bool initialised() const noexcept { return initialised_; }
  /// Its state for a checkpoint (task_state.hpp); load() reads it back, false when it does not
  /// fit (non-finite, a negative variance): load into a copy.
  void save(StateWriter& out) const;
  bool load(StateReader& in) noexcept;

  /// One Doppler step: propagate to `doppler.stamp` with the previous input, then take
  /// u = R(ψ) v_r of this sample as the input for the next interval.
  void step(const math::DopplerSample& doppler, double heading_rad) noexcept;

  /// GPS correction with the fixed gain; the fix may be older or newer than the last step
  /// (first-order extrapolation with the estimated ground velocity).
  MeasurementResult update_gps(const math::GpsFix& fix) noexcept;

  math::Vec2 position() const noexcept { return x_.head<2>(); }
  math::Vec2 current() const noexcept { return x_.tail<2>(); }
  /// Ground velocity over the last interval: u + current.
  math::Vec2 velocity_ned() const noexcept { return u_ned_ + x_.tail<2>(); }
  const State& state() const noexcept { return x_; }
  const Covariance& covariance() const noexcept { return p_; }
  math::Time time() const noexcept { return t_; }
  const math::Vec2& gain() const noexcept { return k_; }
  double last_gps_nis() const noexcept { return last_nis_; }

 private:
  ComplementaryFilterConfig config_;
  math::Vec2 k_ = math::Vec2::Zero();
  double gate_ = 0.0;
  bool initialised_ = false;
  bool have_input_ = false;
  math::Time t_{};
  State x_ = State::Zero();
  Covariance p_ = Covariance::Identity();
  math::Vec2 u_ned_ = math::Vec2::Zero();
  math::Mat2 u_cov_ = math::Mat2::Zero();
  double last_nis_ = 0.0;
};

}  // namespace gannet::tasks
