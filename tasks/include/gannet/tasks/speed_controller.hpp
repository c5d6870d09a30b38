#pragma once
// Surge-speed controller of a differential-thrust craft (issue 4, "Controllers and allocation").

#include <algorithm>

#include "gannet/math/maneuvering_model.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"
#include "gannet/tasks/turn_rate_curve.hpp"

namespace gannet::tasks {

/// System task "control.speed": surge force from model feedforward plus PI feedback.
///
/// The reference u_r follows the commanded speed with a slew limit (max_accel_mps2), then
/// X = d(u_r) + m11 u̇_r + kp (u_r − u) + ki ∫(u_r − u), d(·) the surge damping of
/// REFERENCE.md §2.1, so the feedback only corrects model error and disturbance. Gains place
/// the linearised loop m11 ė = −(du + kp) e at `bandwidth_rps`: kp = m11 ω − du (≥ 0),
/// ki = kp / Ti. |X| is limited to what the two thrusters can give; the integrator holds
/// while saturated in the error's direction (anti-windup).
///
/// Turn first (GuidanceCommand::turn_first): the commanded speed is scaled by f = max(0,
/// cos e), e the heading error; with `stem_current_in_turns` and a valid estimated current c,
/// (1 − f) times the surge −c·ĥ that stems the current along the bow (ĥ the heading's unit
/// vector, bounded by the commanded speed) is added, so that a turn in place holds its ground;
/// and the speed is at most the fastest at which the hull sustains turn_limit_gain_per_s × |e|
/// (set_turn_rate_curve: the heading loop's sustainable turn rate against speed).
/// u is the NavState's surge through the water. Inputs set_nav(), set_command(); output
/// wrench().surge_n. Non-Setpoint commands or invalid navigation give X = 0 and reset.
/// update() is noexcept and allocation-free.
class SpeedController final : public SystemTask {
 public:
  SpeedController(const math::HullCoefficients& hull, const math::ThrusterSpec& thrusters) noexcept;

  std::string_view name() const noexcept override { return "control.speed"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  void set_command(const GuidanceCommand& cmd) noexcept { cmd_ = cmd; }
  const WrenchCommand& wrench() const noexcept { return out_; }
  bool saturated() const noexcept { return saturated_; }
  /// How fast the speed reference may fall when the guidance brakes (GuidanceCommand::brake):
  /// the fastest deceleration a braking profile can ask of this loop, m/s².
  double brake_decel_mps2() const noexcept { return std::max(brake_decel_, max_accel_); }
  /// The slew-limited reference speed of the last update.
  double reference_mps() const noexcept { return u_ref_; }
  /// The hull's sustainable turn rate against speed (HeadingController::max_turn_rate_at);
  /// configure time. Without it, turn first sets no turn limit.
  void set_turn_rate_curve(const TurnRateCurve& curve) noexcept { turn_curve_ = curve; }
  /// The fastest speed through the water at which the curve sustains turn_limit_gain_per_s ×
  /// |heading_error_rad| (TurnRateCurve::fastest_speed_sustaining; infinity: no limit; 0 for a
  /// turn sharper than the hull makes at any speed: it turns in place).
  double turn_limited_speed_mps(double heading_error_rad) const noexcept;

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::HullCoefficients hull_;
  math::ThrusterSpec thrusters_;
  double w_ = 0.3;
  double ti_s_ = 20.0;
  double max_accel_ = 0.2;
  double brake_decel_ = 0.5;
  double int_limit_n_ = 100.0;
  bool stem_ = true;
  double turn_gain_ = 0.25;
  TurnRateCurve turn_curve_;
  math::NavState nav_{};
  GuidanceCommand cmd_{};
  WrenchCommand out_{};
  double u_ref_ = 0.0;
  bool ref_init_ = false;
  double integral_ = 0.0;
  bool saturated_ = false;
};

}  // namespace gannet::tasks
