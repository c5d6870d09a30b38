#pragma once
// Obstacle avoidance for static and moving obstacles (REFERENCE.md §2.3, seed 000 §2.4).

#include <array>
#include <cstdint>

#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// A clustered obstacle (seed 000: width, centre point, speed vector), NED. Obstacles are
/// modelled as discs of diameter `width_m` around the centre. `id` identifies the same
/// obstacle across periods (the pass side is remembered per id).
struct Obstacle {
  std::uint32_t id = 0;
  math::Vec2 centre_ned_m = math::Vec2::Zero();
  double width_m = 0.0;
  math::Vec2 vel_ned_mps = math::Vec2::Zero();
};

/// System task "guidance.avoid": a filter between the path-following law and the controllers.
/// set_nav(), set_obstacles(), set_command(law's command); update(); command() is what to
/// execute. With no obstacle near, the command passes unchanged.
///
///  * Thrust commands (the search-ball law): the seed's potential field, eq. 18:
///    k_obs = k1·width + k2, k1 ∈ [0, k1_max] raised while the distance shrinks and lowered
///    while it grows; an obstacle to starboard gives T_port −= k_obs/√(d+1), T_stbd += k_obs/√(d+1)
///    (steer to port), to port the mirror; d to the centre; only obstacles inside the Lidar's
///    190° field ahead and detection range count.
///  * Setpoint commands (ILOS, Serret–Frenet, station keeping): a safety disc of radius
///    width/2 + clearance_m + hull_radius_m. With the path ahead given (set_path_ahead: the
///    next stretch of the step's path from the vehicle's projection on it), a static disc
///    blocks when that path passes through it — the path is tested, not the heading ray, so a
///    survey line that turns before an obstacle is not disturbed and one that turns into it
///    is — or when the commanded heading's ray meets it within 2 radii (the law converging onto
///    the path through it). Without a path, the ray within lookahead_m decides. A blocking disc
///    turns the heading to the tangent to the disc on the pass side; inside a disc it steers
///    along the disc and outwards. Once a detour is under way the ray within lookahead_m keeps
///    it until the law's heading clears the disc: the vehicle goes round and rejoins the path.
///    The pass side is away from the obstacle's side of the path (seed: obstacle to the right
///    of the intended course → pass to port, and the mirror; dead ahead → starboard) and is kept
///    for that obstacle until it is behind, so noise cannot flip it.
///  * Moving obstacles: if the tracks intersect — closest approach inside the safety disc within
///    collision_horizon_s, at the commanded or at the vehicle's own velocity — the speed drops one
///    speed_step_mps every step_period_s, down to zero;
///    if a collision is still predicted at rest, the vehicle leaves at 45° off the bearing from
///    the obstacle (the seed backs away at 45°). Speed returns step by step once clear.
///  * Emergency: an obstacle edge within emergency_distance_m of the hull (the all-round
///    ultrasonic ring) → Stop; health Fault "avoid.emergency_stop" until it is farther than
///    emergency_release_m.
/// noexcept and allocation-free; at most kMaxObstacles obstacles.
class ObstacleAvoidance final : public SystemTask {
 public:
  static constexpr std::size_t kMaxObstacles = 16;

  std::string_view name() const noexcept override { return "guidance.avoid"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  /// Copies up to kMaxObstacles obstacles (the nearest should come first).
  void set_obstacles(const Obstacle* obstacles, std::size_t count) noexcept;
  /// The path the law is following from the vehicle's projection on it onwards, up to
  /// kMaxPathPoints points (count 0: no path, the heading ray decides).
  static constexpr std::size_t kMaxPathPoints = 64;
  void set_path_ahead(const math::Vec2* points, std::size_t count) noexcept;
  void set_command(const GuidanceCommand& cmd) noexcept { in_ = cmd; }
  const GuidanceCommand& command() const noexcept { return out_; }

  /// True while the command was altered (detour, slow-down, repulsion or emergency).
  bool active() const noexcept { return active_; }
  /// True while an obstacle is being avoided: a detour round it under way (its pass side
  /// chosen, whether or not the tangent binds this period), a slow-down or an emergency stop.
  bool engaged() const noexcept;
  bool emergency() const noexcept { return emergency_; }
  /// Distance from the hull to the nearest obstacle edge at the last update (+inf if none).
  double min_clearance_m() const noexcept { return min_clearance_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  void potential_field(double dt_s) noexcept;
  void detour() noexcept;
  void moving(double dt_s) noexcept;
  /// Each obstacle's chosen pass side and gain, the emergency and active latches, the speed
  /// step and its timer.
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  struct Memory {
    std::uint32_t id = 0;
    bool used = false;
    double side = 0.0;        // +1 pass to starboard of it, −1 to port, 0 undecided
    double k1 = 0.0;
    double last_distance = 0.0;
  };
  Memory& memory_for(std::uint32_t id) noexcept;

  double detection_range_m_ = 80.0;
  double fov_rad_ = 3.316;
  double clearance_m_ = 15.0;
  double hull_radius_m_ = 1.9;
  double emergency_m_ = 3.0;
  double release_m_ = 6.0;
  double lookahead_m_ = 120.0;
  double k2_ = 50.0;
  double k1_max_ = 35.0;
  double k1_rate_ = 0.5;
  double thrust_limit_n_ = 445.0;
  double speed_step_ = 0.25;
  double step_period_s_ = 2.0;
  double horizon_s_ = 60.0;

  math::NavState nav_{};
  std::array<Obstacle, kMaxObstacles> obstacles_{};
  std::size_t count_ = 0;
  std::array<math::Vec2, kMaxPathPoints> path_{};
  std::size_t path_count_ = 0;
  std::array<Memory, kMaxObstacles> memory_{};
  GuidanceCommand in_{};
  GuidanceCommand out_{};
  bool active_ = false;
  bool emergency_ = false;
  double min_clearance_ = 0.0;
  double speed_scale_ = 1.0;
  double step_timer_s_ = 0.0;
};

}  // namespace gannet::tasks
