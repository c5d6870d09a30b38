#pragma once
// The adaptive fading Kalman filter (REFERENCE.md §4) as a system task that monitors the
// actuators: a surge/sway/yaw filter on x = [u, v, r, ψ] driven by the thruster commands
// through the REFERENCE.md §2.1 model (RK4 on the model and the thrusters' first-order
// response, the covariance through the model's Jacobian), measured by the Doppler log
// (u_r, v_r) and the attitude reference (r, ψ) at the Doppler rate. A thruster that loses
// effectiveness changes the control distribution the model assumes; the innovations then
// exceed their covariance and the detector flags it.

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/tasks/fading_kalman_filter.hpp"
#include "gannet/tasks/navigation_filter.hpp"

namespace gannet::tasks {

/// System task "nav.fading_kf", the actuator monitor. Raises Fault "fkf.actuator_fault" when
/// the detector of FadingKalmanFilter has flagged every update for persistence_s, and only once
/// armed: arming_s after the filter (re)initialised — at start, and after a gap of more than
/// max_gap_s in the Doppler or compass samples. The fault is latched (health stays Fault)
/// unless latch_fault is false, in which case it clears after the detector has been quiet for
/// one window.
///
/// Process noise: each q_* left at 0 is derived from the hull (math::HullCoefficients) as an
/// unmodelled force of `model_uncertainty` times the thrusters' authority in that axis
/// (process_noise_for()). It estimates velocities and heading, not position: nav_state().valid
/// stays false; read filter().state() instead.
class FadingFilterTask final : public NavigationFilter {
 public:
  using Filter = FadingKalmanFilter<4, 4>;
  static constexpr int kU = 0, kV = 1, kR = 2, kPsi = 3;

  FadingFilterTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters);

  std::string_view name() const noexcept override { return "nav.fading_kf"; }
  const ParamSchema& schema() const noexcept override;
  static const ParamSchema& static_schema();

  /// Continuous process-noise intensities of (u̇, v̇, ṙ) for a hull: an unmodelled force
  /// (waves, wind, coefficient errors) of `model_uncertainty` × the thrusters' authority in each
  /// axis (surge and sway 2 T_max, yaw T_max·B), as a Gauss–Markov force of correlation time
  /// 1 s: q = 2 τ_c (ε F / m)². Units m²/s³, m²/s³, rad²/s³.
  static math::Vec3 process_noise_for(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters,
                                      double model_uncertainty) noexcept;

  const Filter& filter() const noexcept { return kf_; }
  bool initialised() const noexcept { return initialised_; }
  /// The detector may raise the fault (the filter has been running arming_s since it last
  /// (re)initialised).
  bool armed() const noexcept { return initialised_ && t_ >= armed_at_; }
  const FadingUpdate<4>& last_update() const noexcept { return last_; }
  /// The process noise in use (q_u, q_v, q_r, q_ψ), after derivation.
  const math::Vec4& process_noise() const noexcept { return q_; }
  /// Mission time the fault was raised (Time::max() if never since start).
  math::Time first_alarm() const noexcept { return first_alarm_; }
  /// Times the filter re-initialised after a sensor gap since start.
  std::uint32_t reinitialisations() const noexcept { return reinits_; }

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_configure(const ParamSet& p) override;
  void on_start(math::Time now) noexcept override;
  void on_heading(const math::HeadingSample& s) noexcept override;
  void on_doppler(const math::DopplerSample& s) noexcept override;
  void on_thrust(const math::ThrusterCommand& s) noexcept override;
  void on_advance(math::Time now) noexcept override;
  void predict_to(math::Time t) noexcept;
  void judge(bool alarm, math::Time stamp) noexcept;
  std::uint32_t do_state_version() const noexcept override { return 2; }
  /// The filter's state and covariance, the detector's clocks and its innovation window (the
  /// window's statistics go on over the same innovations after a restore).
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  Filter kf_;
  math::Vec4 q_ = math::Vec4::Zero();      // continuous intensities of u̇, v̇, ṙ, ψ̇
  math::Vec4 r_ = math::Vec4::Zero();      // variances of u_r, v_r, r, ψ
  double max_step_s_ = 0.05;
  math::Duration arming_{};
  math::Duration persistence_{};
  math::Duration max_gap_{};
  bool latch_ = true;
  bool initialised_ = false;
  bool have_heading_ = false;
  math::HeadingSample heading_{};
  math::Time t_{};
  math::Time armed_at_{};
  math::Time last_doppler_{};  // the filter's own time t_ also moves with the thrust commands
  math::Time alarm_since_ = math::Time::max();  // first of the current run of flagged updates
  math::Vec2 demand_n_ = math::Vec2::Zero();
  math::Vec2 thrust_n_ = math::Vec2::Zero();
  FadingUpdate<4> last_{};
  math::Time first_alarm_ = math::Time::max();
  int quiet_updates_ = 0;
  std::uint32_t reinits_ = 0;
};

}  // namespace gannet::tasks
