#pragma once
// The adaptive fading Kalman filter (REFERENCE.md §4) as a system task that monitors the
// actuators: a surge/sway/yaw filter on x = [u, v, r, ψ] driven by the thruster commands
// through the REFERENCE.md §2.1 model (linearised at the estimate every step, Euler
// sub-steps), measured by the Doppler log (u_r, v_r) and the attitude reference (r, ψ) at the
// Doppler rate. A thruster that loses effectiveness changes the control distribution the
// model assumes; the innovations then exceed their covariance and the detector flags it.

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/tasks/fading_kalman_filter.hpp"
#include "gannet/tasks/navigation_filter.hpp"

namespace gannet::tasks {

/// System task "nav.fading_kf". Raises Fault "fkf.actuator_fault" when the windowed NIS
/// exceeds its χ² threshold; the fault is latched (health stays Fault) unless latch_fault is
/// false, in which case it clears after the detector has been quiet for one window.
/// It estimates velocities and heading, not position: nav_state().valid stays false; read
/// estimate() instead.
class FadingFilterTask final : public NavigationFilter {
 public:
  using Filter = FadingKalmanFilter<4, 4>;
  static constexpr int kU = 0, kV = 1, kR = 2, kPsi = 3;

  FadingFilterTask(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters);

  std::string_view name() const noexcept override { return "nav.fading_kf"; }
  const ParamSchema& schema() const noexcept override;
  static const ParamSchema& static_schema();

  const Filter& filter() const noexcept { return kf_; }
  bool initialised() const noexcept { return initialised_; }
  const FadingUpdate<4>& last_update() const noexcept { return last_; }
  /// Mission time of the first alarm since start (Time::max() if none).
  math::Time first_alarm() const noexcept { return first_alarm_; }

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_configure(const ParamSet& p) override;
  void on_start(math::Time now) noexcept override;
  void on_heading(const math::HeadingSample& s) noexcept override;
  void on_doppler(const math::DopplerSample& s) noexcept override;
  void on_thrust(const math::ThrusterCommand& s) noexcept override;
  void on_advance(math::Time now) noexcept override;
  void predict_to(math::Time t) noexcept;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  Filter kf_;
  math::Vec4 q_ = math::Vec4::Zero();      // continuous intensities of u̇, v̇, ṙ, ψ̇
  math::Vec4 r_ = math::Vec4::Zero();      // variances of u_r, v_r, r, ψ
  double max_step_s_ = 0.05;
  bool latch_ = true;
  bool initialised_ = false;
  bool have_heading_ = false;
  math::HeadingSample heading_{};
  math::Time t_{};
  math::Vec2 demand_n_ = math::Vec2::Zero();
  math::Vec2 thrust_n_ = math::Vec2::Zero();
  FadingUpdate<4> last_{};
  math::Time first_alarm_ = math::Time::max();
  int quiet_updates_ = 0;
};

}  // namespace gannet::tasks
