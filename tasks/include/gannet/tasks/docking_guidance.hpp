#pragma once
// Three-stage LQR docking to a moving platform (REFERENCE.md §3, seed 002 ch. V).

#include <array>
#include <span>

#include "gannet/math/kinematic_vehicle_3d.hpp"
#include "gannet/tasks/intercept_guidance.hpp"
#include "gannet/tasks/system_task.hpp"
#include "gannet/tasks/turn_rate_curve.hpp"

namespace gannet::tasks {

/// System task "guidance.dock": brings the kinematic 3-D vehicle to the platform's docking
/// point and holds it there, with the stages and weights of seed 002 ch. V. Goal points are in
/// the platform's frame (its course from its estimated velocity); e = goal − own position,
/// ė = v_platform − v_own; accelerations a = K_stage [C e; C ė] in body axes (C: NED → body);
/// turn rates a_y / u, −a_z / u, saturated to |(q, r)| ≤ max_turn_rate_rps.
///
/// Stages and the explicit switching conditions (estimated quantities; thresholds are params):
///   1 Approach:  goal `astern_m` behind and `approach_lateral_m` to `side`; Q = 500·diag(1,1,1,1,1,1)
///                (position : velocity = 1 : 1); speed ≤ platform + 2 m/s.
///                → 2 when |e| < approach_switch_m (3 m, the thesis's code).
///   2 Alongside: goal abeam, `alongside_m` to the side; same weights; speed ≤ platform + 1 m/s.
///                → 3 when |e| < alongside_switch_m (1 m).
///   3 Final:     goal = the docking point; Q = diag(10·I, 500·I) (1 : 50); speed ≤ platform + 0.1.
///                → 4 when |e| < dock_radius_m (0.2 m) and |ė| < dock_relative_speed_mps; with
///                dock_dwell_s > 0, when |e| has stayed below the radius that long and e moved
///                by less than dock_relative_speed_mps × the time (ė from the measured geometry).
///   4 Docked:    Q = diag(1·I, 500·I) (1 : 500); event Done "dock.docked" (once);
///                back to 3 (health Degraded "dock.lost") if |e| > undock_distance_m.
///   From 3 back to 2 if |e| > final_fallback_m (default 0: never).
///   From 2 or 3 back to 1 (Degraded "dock.retry") if |e| > retry_distance_m: the platform
///   turned away or the estimate jumped.
/// R = control_weight·I, discrete design period lqr_period_s (seed 002: Ts = 1 s, R = 0.1 I).
///
/// law "constant_bearing" keeps the stages, goals and switching but replaces the LQR by
/// constant-bearing guidance (Fossen, Handbook of Marine Craft Hydrodynamics and Motion
/// Control, 2011, §10.1 target tracking; Breivik & Fossen 2008, "Guidance laws for planar motion
/// control": the rendezvous law, as for underway replenishment): a velocity over the
/// ground v_d = v_platform + U_a · e / √(|e|² + Δ²), U_a the stage's speed margin, Δ = U_a /
/// cb_bandwidth_per_s (so near the goal the error decays at that rate at every stage), |v_d|
/// capped at max_speed_mps. Two terms make it hold a goal it is already near: the goal's own
/// velocity includes the platform's turn (estimated course rate ω, v_goal = v_platform + ω × r
/// with r the goal's offset from the platform), and an integral of the goal error inside
/// cb_integral_zone_m (gain cb_integral_per_s2, bounded by cb_bias_limit_mps) takes out a steady
/// difference between the velocity asked and the one flown over the ground. It asks for no more turn than the hull's course loop gives: the
/// LQR's gains (designed for the thesis's 20 m/s vehicle turning at 0.5 rad/s) saturate a
/// surface vehicle's turn rate far from the goal and drive its heading loop into a limit cycle
/// (docs/validation.md, docking envelope).
///
/// Speed: speed_law "thesis" commands exactly the stage speed (platform + margin), steering
/// with the LQR's lateral and vertical accelerations only, as the thesis's code does; "lqr"
/// (default) also uses the LQR's surge acceleration, u_d = u + a_x / k (k the vehicle's speed
/// lag), clamped to [min_speed, platform + margin]: the stage speed becomes the approach
/// speed limit, and the vehicle can wait for the platform instead of overrunning the goal.
/// Turning at speed: a hull that is directionally unstable at speed (REFERENCE.md §2.1 with
/// m22 > m11, Morvarid) can hold only a slow steady turn there, and its heading loop, asked for
/// a turn near full speed, loses the heading into a limit cycle it does not leave while the
/// speed asked stays high (docs/validation.md, docking envelope). Given the hull's sustainable
/// turn rate against speed (set_turn_rate_curve: the heading loop's), turn_limited_speed_mps()
/// is the fastest speed through the water at which the hull can still turn at turn_gain_per_s ×
/// |heading error|; the vehicle's behaviour caps the law's speed at it, so the vehicle slows for
/// a turn and makes way once on course. The platform's steady turn is not added: the curve is
/// the heading loop's conservative one (half the moment), and a goal circling outside a turning
/// platform needs more speed than it allows at her rate; a turn the loop cannot follow shows
/// as heading error, which is limited. With approach_turn_limit, the approach goal's offset
/// from a turning platform is shortened (towards the alongside distance at most) so that the goal
/// moves, round her turn, no faster than the speed at which the hull sustains her turn rate: the
/// approach goal 20 m outside a tight turn otherwise circles faster than the hull can follow.
/// noexcept and allocation-free after configure().
class DockingGuidance final : public SystemTask {
 public:
  enum class Stage : std::uint8_t { Approach = 1, Alongside = 2, Final = 3, Docked = 4 };

  std::string_view name() const noexcept override { return "guidance.dock"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();
  /// The thesis's 0.1 s control period.
  TaskTiming timing() const noexcept override { return {std::chrono::milliseconds(100), std::chrono::microseconds(20)}; }

  void set_own(const math::KinematicState3D& own) noexcept { own_ = own; }
  /// Platform position and velocity (NED, absolute): true, or the tracker's estimate.
  void set_platform(const math::Vec3& pos_ned_m, const math::Vec3& vel_ned_mps) noexcept {
    platform_pos_ = pos_ned_m;
    platform_vel_ = vel_ned_mps;
    have_platform_ = true;
  }
  const TurnRateCommand& command() const noexcept { return cmd_; }
  /// The hull's sustainable turn rate against speed (the heading loop's); configure time, after
  /// configure(). Without it (or with turn_gain_per_s 0) turn_limited_speed_mps() sets no limit.
  void set_turn_rate_curve(const TurnRateCurve& curve) noexcept { turn_curve_ = curve; }
  /// The fastest speed through the water, m/s, at which the sustainable turn rate is at least
  /// turn_gain_per_s × |heading_error_rad| (the speed of the curve's fastest turn if no speed
  /// gives that, never below min_speed_mps); +infinity when there is no limit. noexcept, no
  /// allocation (the real-time path).
  double turn_limited_speed_mps(double heading_error_rad) const noexcept;
  Stage stage() const noexcept { return stage_; }
  /// The docking point for a platform state (for scoring against truth).
  math::Vec3 docking_point(const math::Vec3& platform_pos, const math::Vec3& platform_vel) const noexcept;
  /// Goal of the current stage minus own position, at the last update.
  const math::Vec3& goal_error() const noexcept { return err_; }
  int retries() const noexcept { return retries_; }

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override;
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  std::uint32_t do_state_version() const noexcept override { return 2; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;
  math::Vec3 goal_for(Stage s, const math::Vec3& pos, double course) const noexcept;
  double course_of(const math::Vec3& vel) const noexcept;
  void update_course_rate(double dt_s) noexcept;
  static constexpr double kMaxCourseRate_rps = 0.2;

  double side_ = 1.0;  // +1 starboard of the platform, −1 port
  double astern_m_ = 10.0;
  double lateral1_m_ = 20.0;
  double lateral2_m_ = 5.0;
  double contact_m_ = 0.0;
  double margin_[4] = {2.0, 1.0, 0.1, 0.1};
  double switch1_m_ = 3.0;
  double switch2_m_ = 1.0;
  double dock_radius_m_ = 0.2;
  double dock_speed_mps_ = 0.2;
  double dwell_s_ = 0.0;
  double fallback_m_ = 0.0;
  double held_s_ = 0.0;
  math::Vec3 held_err_ = math::Vec3::Zero();
  double undock_m_ = 2.0;
  double retry_m_ = 40.0;
  double max_rate_ = 0.5;
  double max_speed_ = 5.0;
  double min_speed_ = 0.3;
  double lag_ = 0.5;
  bool thesis_speed_ = false;
  bool constant_bearing_ = false;
  double cb_bandwidth_ = 0.1;
  double course_min_speed_ = 0.3;
  double cb_integral_ = 0.0025;
  double cb_zone_m_ = 10.0;
  double cb_bias_limit_ = 0.5;
  double course_rate_tau_s_ = 10.0;
  double turn_gain_ = 0.0;
  bool approach_turn_limit_ = false;
  double approach_turn_margin_ = 1.25;
  TurnRateCurve turn_curve_;
  math::Vec3 bias_ = math::Vec3::Zero();
  double course_rate_ = 0.0;
  double rate_course_ = 0.0;
  bool have_rate_course_ = false;
  math::Mat<3, 6> k_[4];
  math::KinematicState3D own_{};
  math::Vec3 platform_pos_ = math::Vec3::Zero();
  math::Vec3 platform_vel_ = math::Vec3::Zero();
  bool have_platform_ = false;
  mutable double last_course_ = 0.0;
  Stage stage_ = Stage::Approach;
  math::Vec3 err_ = math::Vec3::Zero();
  bool done_raised_ = false;
  int retries_ = 0;
  TurnRateCommand cmd_{};
};

}  // namespace gannet::tasks
