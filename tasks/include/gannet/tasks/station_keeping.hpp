#pragma once
// Station keeping with minimal thrust (issue 4, "Controllers and allocation").

#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// System task "guidance.station_keep": holds the vehicle within `radius_m` of a point by
/// drifting with the thrusters off and, whenever the drift reaches the radius, motoring back.
/// Two states with hysteresis: Drifting (command Stop) until the distance exceeds radius_m;
/// Returning (Setpoint: heading to the aim point, speed min(approach_speed, gain·distance),
/// at least min_speed, times the cosine of the heading error: it turns before it makes way) until it is within return_fraction·radius_m. With a valid current
/// estimate the aim point is moved up-current by the drift expected while slowing down, so the
/// drift carries the vehicle back across the centre. When the estimated current would carry
/// the vehicle across the radius in less than min_drift_time_s, the duty cycle cannot keep up
/// (turning back takes about that long), so it holds actively instead: it asks for the ground velocity hold_gain·(station − position), flown
/// through the water as that minus the current (at the station: bow into the current at the
/// current's speed; the speed is that water velocity's component along the hull's heading, so
/// while it turns to face the current it stems it, astern when it faces down-current). Health Degraded "station.outside" beyond 1.5·radius_m. noexcept,
/// allocation-free.
class StationKeeping final : public SystemTask {
 public:
  std::string_view name() const noexcept override { return "guidance.station_keep"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  /// Moves the station (e.g. to where a mission ended) without reconfiguring: the real-time
  /// path's way to hold a point found at run time.
  void set_point(const math::Vec2& point_ned_m) noexcept { point_ = point_ned_m; }
  const GuidanceCommand& command() const noexcept { return out_; }
  bool returning() const noexcept { return returning_; }
  const math::Vec2& point_ned_m() const noexcept { return point_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  /// The station (set_point moves it at run time) and the return latch.
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  math::Vec2 point_ = math::Vec2::Zero();
  double radius_m_ = 10.0;
  double return_fraction_ = 0.3;
  double approach_speed_ = 1.0;
  double min_speed_ = 0.25;
  double gain_ = 0.08;
  double lead_s_ = 10.0;
  double min_drift_time_s_ = 30.0;
  double hold_gain_ = 0.15;
  math::NavState nav_{};
  GuidanceCommand out_{};
  bool returning_ = false;
};

}  // namespace gannet::tasks
