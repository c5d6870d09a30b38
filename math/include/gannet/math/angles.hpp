#pragma once
// Angle helpers. Radians everywhere inside the code; degrees only at the edges
// (REFERENCE.md conventions), converted with the functions below exactly once.

#include <cmath>
#include <numbers>

namespace gannet::math {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;
inline constexpr double kMetresPerSecondPerKnot = 1852.0 / 3600.0;

constexpr double deg_to_rad(double deg) noexcept { return deg * (kPi / 180.0); }
constexpr double rad_to_deg(double rad) noexcept { return rad * (180.0 / kPi); }
constexpr double knots_to_mps(double kn) noexcept { return kn * kMetresPerSecondPerKnot; }
constexpr double mps_to_knots(double mps) noexcept { return mps / kMetresPerSecondPerKnot; }

/// Wraps an angle to [-π, π). Non-finite input is returned unchanged.
inline double wrap_pi(double rad) noexcept {
  if (!std::isfinite(rad)) return rad;
  double w = std::fmod(rad + kPi, kTwoPi);
  if (w < 0.0) w += kTwoPi;
  return w - kPi;
}

/// Wraps an angle to [0, 2π), e.g. a heading for display. Non-finite input is returned unchanged.
inline double wrap_two_pi(double rad) noexcept {
  if (!std::isfinite(rad)) return rad;
  double w = std::fmod(rad, kTwoPi);
  if (w < 0.0) w += kTwoPi;
  return w;
}

/// Smallest signed difference a − b, in [-π, π): the innovation of an angle measurement.
inline double angle_difference(double a_rad, double b_rad) noexcept { return wrap_pi(a_rad - b_rad); }

}  // namespace gannet::math
