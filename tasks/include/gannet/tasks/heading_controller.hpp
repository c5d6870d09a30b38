#pragma once
// Heading controller of a differential-thrust craft (issue 4, "Controllers and allocation").

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// System task "control.heading": PID on the heading error with rate feedback, model
/// feedforward, conditional-integration anti-windup and gains scheduled on surge speed.
///
/// Gains are placed on the linearised sway–yaw model of REFERENCE.md §2.1 at the present surge
/// speed u: the closed loop (v, r, ψ) gets a dominant pair at natural frequency ω(u), damping
/// ζ, and a third real pole that the design computes (see gains_at). The sway–yaw coupling of
/// a hull with m22 > m11 grows with u² and destabilises the yaw axis (Morvarid at 1 m/s is
/// open-loop unstable, and a yaw-only PD at 0.4 rad/s does not stabilise it), so the gains
/// are scheduled on speed through the model itself; ω is also interpolated from
/// `bandwidth_low_rps` at rest to `bandwidth_high_rps` at `schedule_speed_mps`.
///
/// A reference model turns the setpoint into ψ_r: it moves at the command's yaw-rate
/// feedforward plus reference_bandwidth × wrap(ψ_d − ψ_r), limited to ±max_turn_rate_rps, and
/// starts from the measured heading (bumpless). Then
/// N = kp e + ki ∫e − kd (r − r_r) + N_ff, e = wrap(ψ_r − ψ), r_r = ψ̇_r, N_ff = dr(r_r) the
/// moment a steady turn at the reference rate needs (yaw damping less the Munk moment of the
/// turn's steady sway). |N| ≤ max yaw moment; the integrator holds
/// while the output is saturated in the direction of the error or |e| ≥ integral_zone_rad, and
/// |ki ∫e| ≤ integral_limit_nm.
///
/// Inputs (call before update): set_nav() and set_command(); output: wrench().yaw_nm.
/// Commands other than Setpoint, or an invalid NavState, give N = 0 and reset the integrator.
/// update() is noexcept and allocation-free.
class HeadingController final : public SystemTask {
 public:
  HeadingController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept;

  std::string_view name() const noexcept override { return "control.heading"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  void set_command(const GuidanceCommand& cmd) noexcept { cmd_ = cmd; }
  /// Output of the last update: yaw moment (surge_n is always 0).
  const WrenchCommand& wrench() const noexcept { return out_; }
  /// True if the last output was clipped to the yaw-moment limit.
  bool saturated() const noexcept { return saturated_; }
  /// The reference heading of the last update.
  double reference_heading_rad() const noexcept { return ref_heading_; }

  /// Proportional, integral and derivative gains at surge speed u (exposed for tests).
  struct Gains {
    double kp = 0.0;
    double ki = 0.0;
    double kd = 0.0;
  };
  Gains gains_at(double surge_mps) const noexcept;
  double max_yaw_moment_nm() const noexcept { return max_yaw_nm_; }

 private:
  void do_configure(const ParamSet& p) override;
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  double w_low_ = 0.25;
  double w_high_ = 0.45;
  double sched_speed_ = 1.5;
  double zeta_ = 0.9;
  double ti_s_ = 30.0;
  double max_rate_ = 0.15;
  double ref_bw_ = 0.25;
  double ref_heading_ = 0.0;
  bool ref_valid_ = false;
  double int_limit_nm_ = 100.0;
  double zone_rad_ = 0.1;
  double max_yaw_nm_ = 0.0;
  math::NavState nav_{};
  GuidanceCommand cmd_{};
  WrenchCommand out_{};
  double integral_ = 0.0;  // ∫e dt, rad·s
  bool saturated_ = false;
};

}  // namespace gannet::tasks
