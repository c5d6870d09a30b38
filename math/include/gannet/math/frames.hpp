#pragma once
// The one place the frame and sign conventions are written down (REFERENCE.md, conventions).
//
//  * NED local tangent plane: x north, y east, z down (z unused by the 3-DOF models).
//    A horizontal position or velocity in NED is a Vec2 (north, east).
//  * Body frame: x forward, y starboard (z down). A body velocity is (u surge, v sway).
//  * Heading ψ is measured from north, clockwise positive; yaw rate r = ψ̇ is positive to
//    starboard. A body vector rotates into NED with R(ψ) below.
//  * Body velocity vector ν = (u, v, r); generalised force τ = (X surge N, Y sway N, N yaw N·m).
//  * Water current is given by the direction it flows *towards* (oceanographic convention),
//    measured like a heading from north, clockwise.
//  * Thrusters: "port" and "starboard"; port thrust above starboard thrust turns the bow to
//    starboard (REFERENCE.md §2.1).

#include <cmath>

#include "gannet/math/types.hpp"

namespace gannet::math {

/// Rotation from body to NED for heading ψ: v_ned = R(ψ) v_body.
inline Mat2 rotation_body_to_ned(double heading_rad) noexcept {
  const double c = std::cos(heading_rad);
  const double s = std::sin(heading_rad);
  Mat2 r;
  r << c, -s, s, c;
  return r;
}

/// Rotates a body vector (forward, starboard) into NED (north, east).
inline Vec2 body_to_ned(const Vec2& v_body, double heading_rad) noexcept {
  const double c = std::cos(heading_rad);
  const double s = std::sin(heading_rad);
  return {c * v_body.x() - s * v_body.y(), s * v_body.x() + c * v_body.y()};
}

/// Rotates an NED vector (north, east) into the body frame (forward, starboard).
inline Vec2 ned_to_body(const Vec2& v_ned, double heading_rad) noexcept {
  const double c = std::cos(heading_rad);
  const double s = std::sin(heading_rad);
  return {c * v_ned.x() + s * v_ned.y(), -s * v_ned.x() + c * v_ned.y()};
}

/// Direction of an NED vector as a heading-like angle (from north, clockwise), in [-π, π].
inline double bearing_of(const Vec2& v_ned) noexcept { return std::atan2(v_ned.y(), v_ned.x()); }

/// NED velocity of a current of the given speed flowing towards `towards_rad` (from north, cw).
inline Vec2 current_velocity_ned(double speed_mps, double towards_rad) noexcept {
  return {speed_mps * std::cos(towards_rad), speed_mps * std::sin(towards_rad)};
}

}  // namespace gannet::math
