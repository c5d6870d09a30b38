#pragma once
// Extended Kalman filter on the manoeuvring model of REFERENCE.md §2.2 extended with the water
// current: x = [north, east, ψ, u, v, r, c_north, c_east] (math/frames.hpp), (u, v, r) relative
// to the water, the current a random walk, so that ṅ = R(ψ)(u, v) + c. Input = the two
// thrusters' demands. Predict: Euler sub-steps x ← x + T f(x, τ) with F = I + T ∂f/∂x
// (analytic Jacobian), P ← F P Fᵀ + Q T. Updates: GPS position (ground), Doppler log (water
// velocity, body axes), compass heading + yaw rate, IMU yaw rate + body accelerations, each at
// its own rate, Joseph-form covariance update, χ² innovation gate. Measurements older than the
// filter time are compensated to first order (h(x(t − Δ)) ≈ h(x) − Δ ∂h/∂x f(x)): the GPS's
// latency is what makes the current observable without bias at speed.
//
// With `estimate_current` false the current states stay at zero with zero variance: the
// original 6-state §2.2 filter (which drifts in a current).
// Every member after construction is noexcept and allocation-free.

#include <cstdint>
#include <type_traits>

#include "gannet/tasks/task_state.hpp"
#include "gannet/math/maneuvering_model.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/math/types.hpp"

namespace gannet::tasks {

/// Noise model and options. Process noise is white, continuous-time, per state.
struct NavEkfConfig {
  // Defaults tuned for Morvarid in the test sea state (≤ 15 N, 15 N, 10 N·m waves) by NEES.
  double q_position_m2_per_s = 1e-5;      ///< unmodelled position motion
  double q_heading_rad2_per_s = 1e-7;
  double q_surge_m2_per_s3 = 1e-4;        ///< unmodelled surge acceleration (waves, wind)
  double q_sway_m2_per_s3 = 4e-5;
  double q_yaw_rad2_per_s3 = 3e-6;
  /// Current states (random walk of this intensity); false: no current states (6-state §2.2).
  bool estimate_current = true;
  /// Current random walk, (m/s)²/s (NavEkf::set_current_intensity changes the filter's copy).
  double q_current_m2_per_s3 = 1e-5;
  double current_sigma0_mps = 0.5;        ///< initial 1-σ of each current component
  double gps_sigma_m = 1.5;               ///< used when a fix carries no sigma
  double doppler_sigma_mps = 0.02;        ///< Doppler log 1-σ per body axis
  bool use_doppler = true;
  double heading_sigma_rad = 0.0087;
  double compass_rate_sigma_rps = 0.002;
  double gyro_sigma_rps = 0.002;
  double accel_sigma_mps2 = 0.045;        ///< sensor noise plus unmodelled forces
  bool use_accelerometers = true;
  double gate_probability = 0.999;        ///< χ² gate: reject if NIS above this quantile
  double max_predict_step_s = 0.02;
  double max_measurement_age_s = 1.0;     ///< older samples are rejected as stale
};

enum class MeasurementResult : std::uint8_t { Accepted, Rejected, Stale, NotInitialised };

/// The EKF core (no scheduling, no sensor intake: see EkfNavigationTask).
class NavEkf {
 public:
  static constexpr int kStates = 8;
  using State = math::Vec<kStates>;
  using Covariance = math::Mat<kStates, kStates>;
  static constexpr int kPosN = 0, kPosE = 1, kPsi = 2, kU = 3, kV = 4, kR = 5, kCurN = 6, kCurE = 7;

  /// Configuration is copied; gates are computed here (the only non-trivial cost).
  NavEkf(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters,
         const NavEkfConfig& config = {}) noexcept;

  void initialise(math::Time t, const State& x0, const Covariance& p0) noexcept;
  bool initialised() const noexcept { return initialised_; }
  /// Its state for a checkpoint (task_state.hpp): initialised, time, state, covariance, the
  /// thrust model's lag states and the last NIS figures; 2 + 8 + 64 + 8 values.
  void save(StateWriter& out) const;
  /// Reads what save() wrote into this filter; false (and the filter may be partly written:
  /// load into a copy) when the values do not fit — a covariance that is not symmetric
  /// positive semi-definite on its diagonal, a non-finite state.
  bool load(StateReader& in) noexcept;

  /// Thruster demand from `cmd.stamp` on; the filter runs its own first-order thruster model.
  void set_command(const math::ThrusterCommand& cmd) noexcept;

  /// Propagates state and covariance to t (no effect if t ≤ time()).
  void predict_to(math::Time t) noexcept;

  MeasurementResult update_gps(const math::GpsFix& fix) noexcept;
  MeasurementResult update_heading(const math::HeadingSample& s) noexcept;
  MeasurementResult update_imu(const math::ImuSample& s) noexcept;
  /// Water-relative body velocity (u, v): with the GPS it separates water from ground velocity.
  MeasurementResult update_doppler(const math::DopplerSample& s) noexcept;

  /// Replaces the position by `pos` with variance `var_m2` and no correlation (re-acquisition
  /// after the gate rejected the GPS for too long).
  void reset_position(const math::Vec2& pos, double var_m2) noexcept;
  /// Sets the heading to a measurement (variance var_rad2, uncorrelated) and widens the
  /// yaw-rate variance to at least yaw_rate_var: reacquiring after a run of rejected headings.
  void reset_heading(double heading_rad, double var_rad2, double yaw_rate_var) noexcept;

  const State& state() const noexcept { return x_; }
  const Covariance& covariance() const noexcept { return p_; }
  math::Time time() const noexcept { return t_; }
  /// NIS of the last GPS / compass / IMU innovation (accepted or not).
  double last_gps_nis() const noexcept { return last_gps_nis_; }
  double last_heading_nis() const noexcept { return last_heading_nis_; }
  double last_imu_nis() const noexcept { return last_imu_nis_; }
  double last_doppler_nis() const noexcept { return last_doppler_nis_; }
  const NavEkfConfig& config() const noexcept { return config_; }
  /// The current's random-walk intensity used from now on ((m/s)²/s per axis, ≥ 0): it replaces
  /// config().q_current_m2_per_s3, which is the intensity in use. An adaptive estimate of it
  /// (current_intensity_estimator.hpp) is applied here. Not part of save(): the owner sets it
  /// again after a load.
  void set_current_intensity(double q_m2_per_s3) noexcept {
    config_.q_current_m2_per_s3 = q_m2_per_s3 > 0.0 ? q_m2_per_s3 : 0.0;
  }
  double current_intensity() const noexcept { return config_.q_current_m2_per_s3; }

  /// f(x, τ) of REFERENCE.md §2.1/§2.2 (the current drifts the position) and its Jacobian
  /// (exposed for tests and benchmarks).
  State dynamics(const State& x, const math::Vec3& tau) const noexcept;
  Covariance jacobian(const State& x) const noexcept;

 private:
  /// The update with H given over its non-zero columns `cols` (NZ of them; h is M × NZ).
  template <int M, int NZ>
  MeasurementResult apply(const std::type_identity_t<math::Vec<M>>& innovation, const math::Mat<M, NZ>& h, const int* cols,
                          const math::Mat<M, M>& r, double gate, double& nis_out) noexcept;
  double age_s(math::Time stamp) const noexcept;
  void propagate(double dt_s) noexcept;
  math::Vec3 wrench() const noexcept;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  NavEkfConfig config_;
  double gate1_ = 0.0;
  double gate2_ = 0.0;
  double gate3_ = 0.0;
  bool initialised_ = false;
  math::Time t_{};
  State x_ = State::Zero();
  Covariance p_ = Covariance::Identity();
  math::Vec2 demand_n_ = math::Vec2::Zero();
  math::Vec2 thrust_n_ = math::Vec2::Zero();
  double last_gps_nis_ = 0.0;
  double last_heading_nis_ = 0.0;
  double last_imu_nis_ = 0.0;
  double last_doppler_nis_ = 0.0;
};

}  // namespace gannet::tasks
