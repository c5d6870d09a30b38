#pragma once
// The 3-DOF surge/sway/yaw manoeuvring model of REFERENCE.md §2.1, shared by the simulator
// (drivers/, integrates it with RK4) and the navigation filters (tasks/, linearise it).
// Header-only so that both inline it into their inner loops.
//
// Velocities are relative to the water. With a constant, irrotational current the model
// written in relative velocity is exact for this diagonal-inertia form (the rigid-body
// Coriolis terms are independent of the linear velocity), so the simulator adds the
// current only in the kinematics: position rate = R(ψ)(u_r, v_r) + current.

#include <cmath>

#include "gannet/math/types.hpp"

namespace gannet::math {

/// Inertia and damping of a differential-thrust surface vehicle, SI units.
/// Damping in each axis is d1·x + d2·|x|·x + d3·|x|²·x (REFERENCE.md §2.1, i = 2, 3).
struct HullCoefficients {
  double m11_kg = 0.0;        ///< surge mass incl. added mass
  double m22_kg = 0.0;        ///< sway mass incl. added mass
  double m33_kgm2 = 0.0;      ///< yaw inertia incl. added inertia
  double du = 0.0;            ///< N·s/m
  double du2 = 0.0;           ///< N·s²/m²
  double du3 = 0.0;           ///< N·s³/m³
  double dv = 0.0;            ///< N·s/m
  double dv2 = 0.0;           ///< N·s²/m²
  double dv3 = 0.0;           ///< N·s³/m³
  double dr = 0.0;            ///< N·m·s/rad
  double dr2 = 0.0;           ///< N·m·s²/rad²
  double dr3 = 0.0;           ///< N·m·s³/rad³
  double thruster_separation_m = 0.0;  ///< B, lateral distance between the two thrusters
};

/// Limits and response of each of the two (identical) thrusters.
struct ThrusterSpec {
  double max_forward_n = 0.0;    ///< saturation ahead
  double max_reverse_n = 0.0;    ///< saturation astern, as a positive magnitude
  double time_constant_s = 0.0;  ///< first-order response; 0 = instantaneous
  /// How fast the command may change, N/s (gearbox and motor protection); 0 = no limit. The
  /// allocation slews its output at this rate; the response above still follows the command.
  double max_rate_nps = 0.0;

  /// A demand clamped to [−max_reverse, max_forward]; non-finite demands give 0.
  double saturate(double demand_n) const noexcept {
    if (!std::isfinite(demand_n)) return 0.0;
    return demand_n > max_forward_n ? max_forward_n : (demand_n < -max_reverse_n ? -max_reverse_n : demand_n);
  }

  /// Thruster output after `dt_s` of constant demand starting from `state_n` (exact
  /// solution of the first-order response).
  double respond(double state_n, double demand_n, double dt_s) const noexcept {
    const double target = saturate(demand_n);
    if (time_constant_s <= 0.0) return target;
    return target + (state_n - target) * std::exp(-dt_s / time_constant_s);
  }
};

/// Damping force d1 x + d2 |x| x + d3 x³ of one axis.
constexpr double axis_damping(double d1, double d2, double d3, double x) noexcept {
  const double ax = x < 0.0 ? -x : x;
  return d1 * x + d2 * ax * x + d3 * x * x * x;
}

/// Derivative of axis_damping with respect to x.
constexpr double axis_damping_slope(double d1, double d2, double d3, double x) noexcept {
  const double ax = x < 0.0 ? -x : x;
  return d1 + 2.0 * d2 * ax + 3.0 * d3 * x * x;
}

/// Generalised force (X, Y, N) of the two thrusters: REFERENCE.md §2.1,
/// τu = Tp + Ts, τr = (Tp − Ts)·B/2.
inline Vec3 thrust_to_wrench(double port_n, double stbd_n, double separation_m) noexcept {
  return {port_n + stbd_n, 0.0, (port_n - stbd_n) * 0.5 * separation_m};
}

/// ν̇ for body velocity ν = (u, v, r) (water-relative) under generalised force τ (thrust +
/// environment), REFERENCE.md §2.1.
inline Vec3 body_acceleration(const HullCoefficients& h, const Vec3& nu, const Vec3& tau) noexcept {
  const double u = nu.x();
  const double v = nu.y();
  const double r = nu.z();
  return {(h.m22_kg * v * r - axis_damping(h.du, h.du2, h.du3, u) + tau.x()) / h.m11_kg,
          (-h.m11_kg * u * r - axis_damping(h.dv, h.dv2, h.dv3, v) + tau.y()) / h.m22_kg,
          ((h.m11_kg - h.m22_kg) * u * v - axis_damping(h.dr, h.dr2, h.dr3, r) + tau.z()) /
              h.m33_kgm2};
}

/// ∂ν̇/∂ν of body_acceleration (independent of τ).
inline Mat3 body_acceleration_jacobian(const HullCoefficients& h, const Vec3& nu) noexcept {
  const double u = nu.x();
  const double v = nu.y();
  const double r = nu.z();
  Mat3 j;
  j(0, 0) = -axis_damping_slope(h.du, h.du2, h.du3, u) / h.m11_kg;
  j(0, 1) = h.m22_kg * r / h.m11_kg;
  j(0, 2) = h.m22_kg * v / h.m11_kg;
  j(1, 0) = -h.m11_kg * r / h.m22_kg;
  j(1, 1) = -axis_damping_slope(h.dv, h.dv2, h.dv3, v) / h.m22_kg;
  j(1, 2) = -h.m11_kg * u / h.m22_kg;
  j(2, 0) = (h.m11_kg - h.m22_kg) * v / h.m33_kgm2;
  j(2, 1) = (h.m11_kg - h.m22_kg) * u / h.m33_kgm2;
  j(2, 2) = -axis_damping_slope(h.dr, h.dr2, h.dr3, r) / h.m33_kgm2;
  return j;
}

/// Steady surge speed for a total surge force, from d(u) = τu (sway and yaw at rest):
/// the model's own equilibrium (REFERENCE.md §2.1: 2 × 60 N → ≈ 1.18 m/s for Morvarid).
/// Newton iteration on a monotone cubic; returns 0 for zero force.
inline double equilibrium_surge_speed(const HullCoefficients& h, double surge_force_n) noexcept {
  double u = surge_force_n / h.du;  // linear-damping guess, an upper bound in magnitude
  for (int i = 0; i < 60; ++i) {
    const double f = axis_damping(h.du, h.du2, h.du3, u) - surge_force_n;
    const double step = f / axis_damping_slope(h.du, h.du2, h.du3, u);
    u -= step;
    if (std::abs(step) < 1e-13) break;
  }
  return u;
}

}  // namespace gannet::math
