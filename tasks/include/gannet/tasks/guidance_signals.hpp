#pragma once
// The typed signals between guidance, control and allocation (ARCHITECTURE.md, "Signals
// between tasks"): a guidance law produces a GuidanceCommand, the heading and speed
// controllers turn a setpoint into a WrenchCommand, the allocation turns that into a
// math::ThrusterCommand. Frames and signs: math/frames.hpp.

#include <cstdint>

#include "gannet/math/time.hpp"

namespace gannet::tasks {

/// What the active guidance law asks of the vehicle this period.
///  * Idle     — no request (the law is not running or has no valid navigation yet);
///  * Setpoint — heading and speed for the controllers, with an optional yaw-rate feedforward;
///  * Thrust   — thruster forces directly (laws whose published form is a thrust law, such as
///               the search-ball follower of REFERENCE.md §2.3); only saturation follows;
///  * Stop     — zero thrust (goal reached, emergency stop); the vehicle coasts to rest.
struct GuidanceCommand {
  enum class Mode : std::uint8_t { Idle, Setpoint, Thrust, Stop };
  math::Time stamp{};
  Mode mode = Mode::Idle;
  double heading_rad = 0.0;      ///< desired heading, from north clockwise
  double speed_mps = 0.0;        ///< desired surge speed through the water (may be < 0: astern)
  double yaw_rate_ff_rps = 0.0;  ///< expected yaw rate of the reference (curvature × speed)
  /// Setpoint: turn first — the speed controller scales speed_mps by the cosine of the error
  /// between this heading and the vehicle's (clamped at 0), so the vehicle turns before it
  /// runs on (the path laws' capture). Applied where the command is executed, so a heading
  /// that collision avoidance substituted is the one judged, not the law's own.
  bool turn_first = false;
  /// Setpoint: brake — the speed reference falls at control.speed's brake_decel_mps2 instead of
  /// its max_accel_mps2 (coming to rest where a mission ended or was paused, before holding it,
  /// or at the end of a path that ends the mission).
  bool brake = false;
  double port_n = 0.0;           ///< Mode::Thrust only
  double stbd_n = 0.0;           ///< Mode::Thrust only
};

/// Generalised force demanded by the controllers: surge force X and yaw moment N
/// (positive turns the bow to starboard). Sway is unactuated on a differential-thrust craft.
struct WrenchCommand {
  math::Time stamp{};
  double surge_n = 0.0;
  double yaw_nm = 0.0;
};

}  // namespace gannet::tasks
