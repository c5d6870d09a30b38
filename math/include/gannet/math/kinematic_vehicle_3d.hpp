#pragma once
// The kinematic 3-D vehicle of the NPS intercept and docking thesis (REFERENCE.md §3, seed 002
// eqs. 2.1–2.2 with v = w = 0 and no roll): the vehicle moves along its body x axis at speed u,
// turn rates are inputs, and the speed is constant or follows a first-order lag
// u̇ = −k u + k u_d. It does not fit the surface-craft model of §2.1 (no hydrodynamics, no
// depth control), so it lives here, header-only, shared by the intercept/docking guidance
// (tasks/) and the studies that simulate it (apps/).
//
// Frames: NED (math/frames.hpp). Pitch θ positive nose up, so ż_down = −u sin θ (the thesis
// uses z up: its ż = u sin Θ). Body frame x forward, y starboard, z down.

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"
#include "gannet/math/types.hpp"

namespace gannet::math {

/// State of the kinematic vehicle.
struct KinematicState3D {
  Vec3 pos_ned_m = Vec3::Zero();
  double heading_rad = 0.0;  ///< ψ, from north clockwise
  double pitch_rad = 0.0;    ///< θ, nose up positive
  double speed_mps = 0.0;    ///< along the body x axis
};

/// Unit vector of the body x axis in NED.
inline Vec3 body_x_ned(double heading_rad, double pitch_rad) noexcept {
  const double ct = std::cos(pitch_rad);
  return {std::cos(heading_rad) * ct, std::sin(heading_rad) * ct, -std::sin(pitch_rad)};
}

/// Rotation NED → body (rows: body x, y, z axes in NED) for zero roll; the thesis's L_bi
/// (seed 002 eq. 3.1) with its z axis flipped to point down.
inline Mat3 ned_to_body_3d(double heading_rad, double pitch_rad) noexcept {
  const double cp = std::cos(heading_rad), sp = std::sin(heading_rad);
  const double ct = std::cos(pitch_rad), st = std::sin(pitch_rad);
  Mat3 m;
  m << cp * ct, sp * ct, -st,  //
      -sp, cp, 0.0,            //
      cp * st, sp * st, ct;
  return m;
}

/// Limits and speed response.
struct KinematicLimits {
  double max_turn_rate_rps = 0.5;  ///< bound on |(q, r)| (REFERENCE.md §3)
  double speed_lag_per_s = 0.0;    ///< k of u̇ = −k u + k u_d; 0 = constant speed
  double max_speed_mps = std::numeric_limits<double>::infinity();
  double max_pitch_rad = 1.2;      ///< keeps clear of the Euler singularity at ±π/2
};

/// The vehicle. step() is noexcept and allocation-free: RK4 on (position, ψ, θ, u) with the
/// inputs held over the step.
class KinematicVehicle3D {
 public:
  KinematicVehicle3D() = default;
  KinematicVehicle3D(const KinematicLimits& limits, const KinematicState3D& initial) noexcept
      : limits_(limits), x_(initial) {}

  /// Turn rates about the body y (pitch, nose up positive) and z (yaw, to starboard) axes and
  /// the demanded speed (ignored at constant speed). |(q, r)| is saturated to the limit.
  void step(double pitch_rate_rps, double yaw_rate_rps, double speed_demand_mps, double dt_s) noexcept {
    const double norm = std::hypot(pitch_rate_rps, yaw_rate_rps);
    if (norm > limits_.max_turn_rate_rps && norm > 0.0) {
      pitch_rate_rps *= limits_.max_turn_rate_rps / norm;
      yaw_rate_rps *= limits_.max_turn_rate_rps / norm;
    }
    const double ud = std::clamp(speed_demand_mps, 0.0, limits_.max_speed_mps);
    auto f = [&](const Vec<6>& s) {
      Vec<6> d;
      const Vec3 dir = body_x_ned(s[3], s[4]);
      d.head<3>() = s[5] * dir;
      d[3] = yaw_rate_rps / std::cos(s[4]);  // ψ̇ = r / cos θ (seed 002 eq. 2.2, Φ = 0)
      d[4] = pitch_rate_rps;                 // θ̇ = q
      d[5] = limits_.speed_lag_per_s * (ud - s[5]);
      return d;
    };
    Vec<6> s;
    s << x_.pos_ned_m, x_.heading_rad, x_.pitch_rad, x_.speed_mps;
    const Vec<6> k1 = f(s);
    const Vec<6> k2 = f(s + 0.5 * dt_s * k1);
    const Vec<6> k3 = f(s + 0.5 * dt_s * k2);
    const Vec<6> k4 = f(s + dt_s * k3);
    s += dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    x_.pos_ned_m = s.head<3>();
    x_.heading_rad = wrap_pi(s[3]);
    x_.pitch_rad = std::clamp(s[4], -limits_.max_pitch_rad, limits_.max_pitch_rad);
    x_.speed_mps = s[5];
  }

  const KinematicState3D& state() const noexcept { return x_; }
  Vec3 velocity_ned() const noexcept { return x_.speed_mps * body_x_ned(x_.heading_rad, x_.pitch_rad); }
  const KinematicLimits& limits() const noexcept { return limits_; }

 private:
  KinematicLimits limits_{};
  KinematicState3D x_{};
};

}  // namespace gannet::math
