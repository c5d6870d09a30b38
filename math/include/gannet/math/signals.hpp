#pragma once
// The typed signals exchanged by drivers, filters, controllers and the simulator
// (ARCHITECTURE.md, "Signals between tasks"). Simulated and real drivers produce exactly
// these types, so a filter cannot tell simulation from hardware.
//
// Frames and signs: math/frames.hpp. Every sample carries the time its quantity was
// *measured* (not received): a driver with latency delivers it late, and the filters
// compensate for the difference.

#include <limits>

#include "gannet/math/time.hpp"
#include "gannet/math/types.hpp"

namespace gannet::math {

/// Thrust demanded from the two thrusters of a differential-thrust vehicle, in newtons
/// (positive ahead). Demands beyond the thruster limits are saturated by the actuator.
struct ThrusterCommand {
  Time stamp{};
  double port_n = 0.0;
  double stbd_n = 0.0;
};

/// A GNSS position fix already projected onto the mission's local NED plane.
/// `sigma_m` is the receiver's 1-σ horizontal error per axis if it reports one, else NaN
/// (the filter then uses its configured value).
struct GpsFix {
  Time stamp{};
  Vec2 pos_ned_m = Vec2::Zero();
  double sigma_m = std::numeric_limits<double>::quiet_NaN();
};

/// Attitude reference / compass output: heading and yaw rate.
struct HeadingSample {
  Time stamp{};
  double heading_rad = 0.0;   ///< from north, clockwise, any range (consumers wrap)
  double yaw_rate_rps = 0.0;  ///< positive to starboard
  /// False when the source gives heading only (e.g. NMEA HDT without ROT): ignore yaw_rate_rps.
  bool yaw_rate_valid = true;
};

/// Horizontal IMU output of a levelled unit: yaw rate and body-frame acceleration
/// (forward, starboard) of the vehicle relative to the earth, gravity removed.
struct ImuSample {
  Time stamp{};
  double yaw_rate_rps = 0.0;
  Vec2 accel_body_mps2 = Vec2::Zero();
};

/// Doppler log output: the vehicle's velocity relative to the water, body frame
/// (forward, starboard). REFERENCE.md §1.1 uses it as the complementary filter's input.
struct DopplerSample {
  Time stamp{};
  Vec2 vel_water_body_mps = Vec2::Zero();
};

/// Echo sounder output: the water depth below the transducer. `offset_m` is the transducer's
/// offset when the sounder reports one (NMEA DPT): positive up to the waterline (depth below
/// the surface = depth_m + offset_m), negative down to the keel (water under the keel =
/// depth_m + offset_m); NaN when unknown (DBT).
struct DepthSample {
  Time stamp{};
  double depth_m = 0.0;
  double offset_m = std::numeric_limits<double>::quiet_NaN();
};

/// The navigation filter's estimate, consumed by guidance and control.
/// If `valid` is false, do not use it for control (the filter is not initialised or has
/// lost its position reference). Current fields are meaningful only if `current_valid`.
struct NavState {
  Time stamp{};
  bool valid = false;
  Vec2 pos_ned_m = Vec2::Zero();
  double heading_rad = 0.0;                 ///< wrapped to [-π, π)
  double yaw_rate_rps = 0.0;
  Vec2 vel_water_body_mps = Vec2::Zero();   ///< (u, v) through the water
  Vec2 vel_ned_mps = Vec2::Zero();          ///< over the ground
  bool current_valid = false;
  Vec2 current_ned_mps = Vec2::Zero();
  /// 1 σ of current_ned_mps, N and E, from the filter's covariance; ∞ when the filter does not
  /// estimate the current.
  Vec2 current_sigma_mps = Vec2::Constant(std::numeric_limits<double>::infinity());
  Vec2 pos_sigma_m = Vec2::Constant(std::numeric_limits<double>::infinity());  ///< 1 σ, N and E
  double heading_sigma_rad = std::numeric_limits<double>::infinity();
};

}  // namespace gannet::math
