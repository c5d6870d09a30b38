#pragma once
// Intercept guidance: pursuit, proportional navigation and LQR (REFERENCE.md §3, seed 002 ch. III).

#include "gannet/math/kinematic_vehicle_3d.hpp"
#include "gannet/tasks/system_task.hpp"
#include "gannet/tasks/turn_rate_curve.hpp"

namespace gannet::tasks {

/// Turn-rate demand for the kinematic 3-D vehicle (math/kinematic_vehicle_3d.hpp): pitch rate
/// (nose up positive), yaw rate (to starboard positive), speed demand.
struct TurnRateCommand {
  math::Time stamp{};
  bool valid = false;
  double pitch_rate_rps = 0.0;
  double yaw_rate_rps = 0.0;
  double speed_mps = 0.0;
  /// A velocity law (dock's constant-bearing law) asks for a velocity over the ground instead
  /// of turn rates: fly `velocity_ned_mps` (turn rates 0, speed_mps its norm).
  bool has_velocity = false;
  math::Vec3 velocity_ned_mps = math::Vec3::Zero();
};

/// The three laws as pure functions of the body-frame relative target position rb and
/// velocity vb (target − own, body axes x forward, y starboard, z down). Each returns the
/// body-frame turn vector (lateral y, vertical z) in rad/s, scaled so |·| ≤ max_rate
/// (seed 002 eq. 3.7); yaw rate = y, pitch rate = −z.
namespace intercept {
/// Pursuit: k_p × the line-of-sight angles (eqs. 3.4–3.6).
math::Vec2 pursuit(const math::Vec3& rb, double kp, double max_rate) noexcept;
/// Proportional navigation: ω = rb × vb / |rb|², along (ω × e_x)/|ω × e_x| with magnitude
/// k_pn |vb| |ω| / |v_own| (eqs. 3.8–3.10; the appendix's extra 1/Ts is not in the text and
/// is left out).
math::Vec2 proportional_navigation(const math::Vec3& rb, const math::Vec3& vb, double own_speed_mps, double kpn,
                                   double max_rate) noexcept;
/// LQR: accelerations a = K [rb; vb] (eq. 3.14 with the thesis's sign: x is target − own),
/// turn rates a_y / v, a_z / v; a_x is returned in `surge_accel` (unused at constant speed).
math::Vec2 lqr(const math::Mat<3, 6>& k, const math::Vec3& rb, const math::Vec3& vb, double own_speed_mps,
               double max_rate, double* surge_accel = nullptr) noexcept;
/// Scales a turn vector down to |·| ≤ max_rate.
math::Vec2 saturate(const math::Vec2& u, double max_rate) noexcept;
}  // namespace intercept

/// System task "guidance.intercept" (law = pursuit | pn | lqr). Each period: set_own() with
/// the own state, then set_target() with the relative target position and velocity in NED
/// (from the tracker or true), or set_target_angles() with the angle-only filter's
/// [α, β, α̇, β̇]; update(); read command(). Angle-only: pursuit steers on the line of sight,
/// PN commands k_pn (α̇, β̇) (seed 002 appendix C); LQR needs range and reports Fault
/// "intercept.lqr_needs_range" (the thesis did not run it either).
/// Raises Done "intercept.passed" once the range opens (by pass_margin_m beyond the closest
/// approach) after closing within capture_radius_m.
/// noexcept and allocation-free after configure() (the LQR gain is solved there).
class InterceptGuidance final : public SystemTask {
 public:
  enum class Law : std::uint8_t { Pursuit, ProportionalNavigation, Lqr };

  std::string_view name() const noexcept override { return "guidance.intercept"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();
  /// The thesis's 0.1 s control period.
  TaskTiming timing() const noexcept override { return {std::chrono::milliseconds(100), std::chrono::microseconds(20)}; }

  void set_own(const math::KinematicState3D& own) noexcept { own_ = own; }
  void set_target(const math::Vec3& rel_pos_ned_m, const math::Vec3& rel_vel_ned_mps) noexcept {
    rel_pos_ = rel_pos_ned_m;
    rel_vel_ = rel_vel_ned_mps;
    angle_only_ = false;
    have_target_ = true;
  }
  void set_target_angles(const math::Vec4& bearing_elevation_rates) noexcept {
    angles_ = bearing_elevation_rates;
    angle_only_ = true;
    have_target_ = true;
  }
  const TurnRateCommand& command() const noexcept { return cmd_; }
  /// The hull's sustainable turn rate against speed (the heading loop's); configure time, after
  /// configure(). Without it (or with turn_gain_per_s 0) turn_limited_speed_mps() sets no limit.
  void set_turn_rate_curve(const TurnRateCurve& curve) noexcept { turn_curve_ = curve; }
  /// The fastest speed through the water, m/s, at which the hull sustains turn_gain_per_s ×
  /// |heading_error_rad| (the speed of its fastest turn when no speed does: a chase turns as
  /// fast as it can); +infinity when there is no limit. noexcept, no allocation.
  double turn_limited_speed_mps(double heading_error_rad) const noexcept {
    return turn_curve_.turn_limited_speed(turn_gain_, heading_error_rad, TurnRateCurve::Beyond::FastestTurn);
  }
  Law law() const noexcept { return law_; }
  const math::Mat<3, 6>& lqr_gain() const noexcept { return k_; }

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  /// The law's latches: closed in, passed, and the closest range so far.
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  Law law_ = Law::ProportionalNavigation;
  double kp_ = 3.0;
  double kpn_ = 4.0;
  double max_rate_ = 0.5;
  double capture_m_ = 20.0;
  double pass_margin_m_ = 1.0;
  double turn_gain_ = 0.0;
  TurnRateCurve turn_curve_;
  double closest_m_ = 0.0;
  math::Mat<3, 6> k_ = math::Mat<3, 6>::Zero();
  math::KinematicState3D own_{};
  math::Vec3 rel_pos_ = math::Vec3::Zero();
  math::Vec3 rel_vel_ = math::Vec3::Zero();
  math::Vec4 angles_ = math::Vec4::Zero();
  bool angle_only_ = false;
  bool have_target_ = false;
  bool closed_in_ = false;
  bool passed_ = false;
  TurnRateCommand cmd_{};
};

/// "pursuit", "pn", "lqr" → Law; false if unknown.
bool parse_intercept_law(std::string_view text, InterceptGuidance::Law& out) noexcept;

}  // namespace gannet::tasks
