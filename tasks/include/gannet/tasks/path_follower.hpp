#pragma once
// The shared base of the path-following laws (STYLE.md: each guidance law tiny over a shared
// path-tracking base, as DUNE's PurePursuit over PathController).

#include <cstdint>

#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/path.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// Base of every path-following system task. It owns the path, the progress tracker, the
/// lifecycle and the end-of-path behaviour; a law implements guide() (one period's command
/// from the navigation state and the progress) and its own parameters.
///
/// Runtime contract: set_path() before start() (refused while Running: returns false);
/// set_nav() each period before update(); read command() after it.
///  * invalid NavState → command Idle, health Degraded "path.nav_invalid";
///  * empty path → command Stop, event Failed "path.empty" (once);
///  * end reached (past the last point, or within `arrival_radius_m` of it) → event Done
///    "path.complete" (once) and command Stop (zero thrust: the vehicle coasts to rest instead
///    of hunting for a goal that is behind it), unless the law handles the end itself;
///  * capture law (Setpoint commands, `corner_radius_m` > 0): the command asks for the speed to
///    be scaled by the cosine of the heading error (GuidanceCommand::turn_first, applied by the
///    speed controller to the heading executed; clamped at 0: a leg far off the bow is turned
///    onto before moving along it), and limits the speed before a corner of the path to what lets the vehicle turn onto
///    the next leg within about `corner_radius_m`, braking at `corner_decel_mps2`; and, with the
///    heading error e still to turn, to `corner_turn_rate_rps` · `corner_radius_m` / (1 − cos e),
///    so that the vehicle does not gather speed out of a corner before it has turned (from each
///    new segment until that limit first stops binding); with `stop_decel_mps2` > 0 (a path
///    whose end ends the mission), the end of the path is such a corner with nothing after it:
///    the speed over the ground is at most √(2 a (d + `corner_radius_m`)), a = stop_decel_mps2,
///    d the distance left along the path to the arrival circle (the step ends there, at the
///    speed from which braking at a stops within the overshoot a corner allows), the current
///    along the leg taken off, and the command brakes (GuidanceCommand::brake) while it binds.
/// update() is noexcept and allocation-free.
class PathFollower : public SystemTask {
 public:
  /// Replaces the path (allocates). False while Running or if the path is invalid.
  bool set_path(Path path);
  /// Refills the path in place from `points`: allocates nothing within reserve_path(). False
  /// (the path left as given, unusable) while Running or if the points make no valid path.
  bool refill_path(std::span<const PathPoint> points);
  void reserve_path(std::size_t points) { path_.reserve(points); }
  const Path& path() const noexcept { return path_; }

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  const GuidanceCommand& command() const noexcept { return cmd_; }
  const PathProgress& progress() const noexcept { return progress_; }
  bool finished() const noexcept { return done_; }

 protected:
  PathFollower() = default;

  /// Parameters every path follower accepts; list them first in a law's schema.
  static ParamSpec switch_distance_spec();
  static ParamSpec arrival_radius_spec();
  static ParamSpec speed_spec();
  static ParamSpec corner_radius_spec();
  static ParamSpec corner_turn_rate_spec();
  static ParamSpec corner_decel_spec();
  static ParamSpec stop_decel_spec();

  /// The speed to command: the `speed_mps` parameter if set (> 0), else the path profile.
  double speed_ref(const PathProgress& p) const noexcept { return speed_override_ > 0.0 ? speed_override_ : p.speed_ref_mps; }
  const math::NavState& nav() const noexcept { return nav_; }

 private:
  /// One period's command. `dt_s` is zero on the first update after start().
  virtual GuidanceCommand guide(const math::NavState& nav, const PathProgress& progress, double dt_s) noexcept = 0;
  virtual void configure_law(const ParamSet& p) = 0;
  virtual void start_law(math::Time now) noexcept = 0;
  /// True if the law wants guide() called after the end (to reproduce a published behaviour).
  virtual bool law_handles_end() const noexcept { return false; }
  /// The law's own state for a checkpoint (an integrator), after the follower's; the default:
  /// none. The tracker's segment is not in it: a restored step rebuilds its path from the
  /// segment being flown (primitives' BehaviourSetup::resume_segment).
  virtual void save_law(StateWriter& /*out*/) const {}
  /// Reads what save_law() wrote into locals; assigns only if in.result() is Ok at the end.
  virtual void load_law(StateReader& /*in*/) noexcept {}
  std::uint32_t do_state_version() const noexcept final { return 1; }
  void do_snapshot(StateWriter& out) const final;
  RestoreResult do_restore(StateReader& in) noexcept final;

  void do_configure(const ParamSet& p) final;
  void do_start(math::Time now) noexcept final;
  void do_update(math::Time now, math::Duration dt) noexcept final;

  Path path_;
  PathTracker tracker_;
  math::NavState nav_{};
  GuidanceCommand cmd_{};
  PathProgress progress_{};
  double switch_distance_m_ = 0.0;
  double arrival_radius_m_ = 2.0;
  double speed_override_ = 0.0;
  double corner_radius_m_ = 0.0;
  double corner_turn_rate_rps_ = 0.15;
  double corner_decel_mps2_ = 0.05;
  double stop_decel_mps2_ = 0.0;
  /// The capture law's speed for `speed_mps` commanded (see the class comment); `stopping`
  /// is set when the stop at the end of the path is what limits it.
  double capture_speed(double speed_mps, bool& stopping) const noexcept;
  bool done_ = false;
  bool failed_ = false;
  /// The turn onto the active segment is not yet made (the exit speed limit applies).
  bool turning_ = false;
  std::size_t turn_segment_ = SIZE_MAX;
};

}  // namespace gannet::tasks
