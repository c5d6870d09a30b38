#pragma once
// Target tracking for intercept and docking (REFERENCE.md §3; seed 002 §II.E).

#include <limits>

#include "gannet/math/static_ring.hpp"
#include "gannet/math/types.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// One sonar observation of the target from the own vehicle, in NED: bearing α from north
/// clockwise, elevation β above the horizontal (positive up), range (NaN for a passive,
/// angle-only sensor). `own_pos_ned_m` is the own position at the measurement time.
struct TargetObservation {
  math::Time stamp{};
  double range_m = std::numeric_limits<double>::quiet_NaN();
  double bearing_rad = 0.0;
  double elevation_rad = 0.0;
  math::Vec3 own_pos_ned_m = math::Vec3::Zero();
};

/// Line-of-sight direction (unit, NED) for bearing α and elevation β (positive up).
math::Vec3 line_of_sight(double bearing_rad, double elevation_rad) noexcept;

/// The observation of a target at `target_ned` from `own_ned` (exact, no noise).
TargetObservation observe(const math::Vec3& own_ned, const math::Vec3& target_ned, math::Time stamp) noexcept;

/// System task "track.target": the thesis's two target filters.
///
/// mode "range-angle": a 6-state constant-velocity Kalman filter x = [p; v] (NED, absolute)
/// on pseudo-measurements p = own + r·los(α, β), R_k = G R* Gᵀ with G = ∂p/∂(r, α, β) and
/// R* = diag(σr², σα², σβ²) (seed 002 eqs. 2.4–2.19); discrete process noise per axis
/// q²[T³/3, T²/2; T²/2, T]; Joseph-form update. The range σ used is min(σr, f·r̂): the
/// simulated sensor's error is bounded by 10 % of the range (seed 002 §IV.B), f defaults to
/// 0.1/√3, the σ of an error spread evenly inside that bound.
/// mode "angle": the 4-state filter x = [α, β, α̇, β̇] with the angles and their numerical
/// derivatives as measurements (seed 002 eq. 2.20 and appendix C, R = diag(σα², σβ², 5, 5)).
///
/// With turn_rate_time_s > 0 the prediction turns the horizontal velocity at the estimated turn
/// rate (the filtered course's rate, low-passed), a coordinated-turn model with the rate as a
/// slow input: a constant-velocity filter with the small q that a steady velocity estimate
/// needs lags a turning vessel by a / ω_n² (4 m for a mothership turning 1.5°/s at 1 m/s).
/// Initialised from the first observation (velocity 0, P0 = p0·I). observe() queues an
/// observation (up to 16 per period); update(now) processes them in order and predicts to now.
/// noexcept and allocation-free after configure().
class TargetTracker final : public SystemTask {
 public:
  enum class Mode : std::uint8_t { RangeAngle, AngleOnly };

  std::string_view name() const noexcept override { return "track.target"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();
  /// The thesis's 0.1 s control period.
  TaskTiming timing() const noexcept override { return {std::chrono::milliseconds(100), std::chrono::microseconds(20)}; }

  bool push(const TargetObservation& obs) noexcept { return queue_.push(obs); }

  Mode mode() const noexcept { return mode_; }
  bool initialised() const noexcept { return initialised_; }
  /// Range-angle mode: target position and velocity (NED) at the last update time.
  math::Vec3 position_ned_m() const noexcept { return x_.head<3>(); }
  math::Vec3 velocity_ned_mps() const noexcept { return x_.tail<3>(); }
  const math::Mat<6, 6>& covariance() const noexcept { return p_; }
  /// Angle-only mode: [α, β, α̇, β̇].
  const math::Vec4& angles() const noexcept { return a_; }
  math::Time time() const noexcept { return t_; }
  /// Range-angle mode with turn_rate_time_s > 0: the estimated turn rate (rad/s, positive
  /// clockwise from above, NED); 0 otherwise.
  double turn_rate_rps() const noexcept { return turn_rate_; }

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  void predict_to(math::Time t) noexcept;
  void update_cartesian(const TargetObservation& o) noexcept;
  void update_angles(const TargetObservation& o) noexcept;
  void update_turn_rate(math::Time now) noexcept;
  static constexpr double kTurnMinSpeed_mps = 0.3;
  static constexpr double kMaxTurnRate_rps = 0.1;
  std::uint32_t do_state_version() const noexcept override { return 2; }
  /// The filter's state and covariance (and the angles filter's), its time and the last
  /// observation; observations still queued are not kept (the next ones come from the sensor).
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  Mode mode_ = Mode::RangeAngle;
  double sigma_r_ = 10.0;
  double sigma_a_ = 0.0174533;
  double range_fraction_ = 0.0577;
  double q_ = 1.0;
  double p0_ = 1e5;
  double rate_var_ = 5.0;
  double turn_tau_s_ = 0.0;
  double turn_rate_ = 0.0;
  bool have_turn_course_ = false;
  double turn_course_ = 0.0;
  math::Time turn_time_{};
  math::StaticRing<TargetObservation, 16> queue_;
  bool initialised_ = false;
  math::Time t_{};
  math::Vec<6> x_ = math::Vec<6>::Zero();
  math::Mat<6, 6> p_ = math::Mat<6, 6>::Identity();
  math::Vec4 a_ = math::Vec4::Zero();
  math::Mat4 pa_ = math::Mat4::Identity();
  bool have_last_angles_ = false;
  TargetObservation last_obs_{};
};

}  // namespace gannet::tasks
