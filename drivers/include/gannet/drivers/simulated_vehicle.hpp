#pragma once
// The simulated vehicle: REFERENCE.md §2.1 integrated with fixed-step RK4, sub-stepped inside
// the caller's control period, with first-order saturated thrusters, a water current and
// bounded seeded wave/wind disturbance forces. Deterministic for a given seed.

#include <array>
#include <cstdint>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/random.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/math/time.hpp"

namespace gannet::drivers {

/// Water current: a mean plus an optional bounded Gauss–Markov deviation per NED axis.
struct CurrentConfig {
  math::Vec2 mean_ned_mps = math::Vec2::Zero();      ///< flowing towards (math/frames.hpp)
  double walk_sigma_mps_per_sqrt_s = 0.0;            ///< diffusion of the deviation; 0 = constant
  double walk_time_constant_s = 0.0;                 ///< mean reversion; 0 = pure random walk
  double max_deviation_mps = 0.2;                    ///< hard bound on |deviation| per axis
};

/// Wave/wind forces: per axis a sum of three sinusoids with seeded phases and periods around
/// `period_s`, whose amplitudes add up to `max_wrench`, so |τ_w| ≤ max_wrench always holds.
struct DisturbanceConfig {
  math::Vec3 max_wrench = math::Vec3::Zero();  ///< bound on (X N, Y N, N N·m)
  double period_s = 6.0;
};

struct SimulationConfig {
  math::Duration max_substep = std::chrono::milliseconds(10);  ///< RK4 step bound
  CurrentConfig current;
  DisturbanceConfig disturbance;
  std::uint64_t seed = 1;
};

/// Initial condition for reset().
struct VehicleInitialState {
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  double heading_rad = 0.0;
  math::Vec3 nu_water = math::Vec3::Zero();   ///< (u, v, r) relative to the water
  math::Vec2 thrust_n = math::Vec2::Zero();   ///< thruster states (port, stbd)
};

/// The simulator's true state after a step: the reference the filters are scored against.
struct VehicleTruth {
  math::Time stamp{};
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  double heading_rad = 0.0;                   ///< wrapped to [-π, π)
  math::Vec3 nu_water = math::Vec3::Zero();   ///< (u_r, v_r, r)
  math::Vec2 thruster_state_n = math::Vec2::Zero();  ///< first-order thruster outputs
  math::Vec2 delivered_thrust_n = math::Vec2::Zero();  ///< after effectiveness (faults)
  math::Vec2 current_ned_mps = math::Vec2::Zero();
  math::Vec2 vel_ned_mps = math::Vec2::Zero();       ///< over the ground
  math::Vec2 accel_body_mps2 = math::Vec2::Zero();   ///< earth-relative, body axes (IMU truth)
  math::Vec3 disturbance = math::Vec3::Zero();       ///< τ_w at the end of the step
};

/// Simulated differential-thrust vehicle.
/// Construction and reset may allocate nothing but are not real-time; step() and the setters
/// are noexcept, allocation-free and O(sub-steps).
class SimulatedVehicle {
 public:
  explicit SimulatedVehicle(const VehicleDefinition& vehicle, const SimulationConfig& config = {});

  /// Restarts at time t0 from `initial`; re-seeds the disturbance and current deviation.
  void reset(math::Time t0, const VehicleInitialState& initial) noexcept;

  /// Replaces the mean current (a step in current, e.g. for settling tests).
  void set_current_mean(const math::Vec2& mean_ned_mps) noexcept;

  /// Fault injection: fraction of each thruster's force actually delivered (1 = healthy,
  /// 0.5 = lost half its effectiveness). Clamped to [0, 1].
  void set_thruster_effectiveness(double port, double stbd) noexcept;

  /// Advances by dt holding `command` (saturated to the thruster limits), in
  /// ceil(dt / max_substep) equal RK4 sub-steps. dt ≤ 0 does nothing.
  void step(const math::ThrusterCommand& command, math::Duration dt) noexcept;

  const VehicleTruth& truth() const noexcept { return truth_; }
  const VehicleDefinition& definition() const noexcept { return vehicle_; }
  const SimulationConfig& config() const noexcept { return config_; }

  /// Saturates a demand to the thruster limits.
  double saturate_thrust(double demand_n) const noexcept;

 private:
  using State = math::Vec<8>;  // n, e, ψ, u_r, v_r, r, T_port, T_stbd

  State derivative(const State& x, const math::Vec3& disturbance, const math::Vec2& demand_n) const noexcept;
  /// The same with cos ψ and sin ψ of x's heading given.
  State derivative(const State& x, const math::Vec3& disturbance, const math::Vec2& demand_n, double cos_psi,
                   double sin_psi) const noexcept;
  math::Vec3 disturbance_at(double t_s) const noexcept;
  /// Sets the wave phasors to time t_s and their increments to half a sub-step.
  void anchor_waves(double t_s, double half_step_s) noexcept;
  /// Advances the wave phasors by half a sub-step and returns the disturbance there.
  math::Vec3 rotate_waves() noexcept;
  math::Vec3 phasor_disturbance() const noexcept;
  void update_truth(const math::Vec2& demand_n, const math::Vec3& disturbance) noexcept;

  struct Sinusoid {
    double amplitude = 0.0;
    double omega_rps = 0.0;
    double phase_rad = 0.0;
  };

  VehicleDefinition vehicle_;
  SimulationConfig config_;
  State x_ = State::Zero();
  math::Time t_{};
  math::Time t0_{};
  math::Vec2 current_deviation_ = math::Vec2::Zero();
  math::Vec2 effectiveness_ = math::Vec2::Ones();
  std::array<std::array<Sinusoid, 3>, 3> waves_{};
  // The waves evaluated by rotating phasors (sin, cos of each wave's phase) by half a sub-step
  // at a time instead of calling sin() at each of RK4's stages: re-anchored with sin/cos every
  // kWaveAnchorSteps steps, so rounding cannot accumulate (relative error ~1e-14).
  struct Phasor {
    double s = 0.0, c = 1.0;    ///< sin, cos of the phase now
    double ds = 0.0, dc = 1.0;  ///< sin, cos of the phase increment over half a sub-step
  };
  static constexpr int kWaveAnchorSteps = 64;
  std::array<std::array<Phasor, 3>, 3> phasors_{};
  double phasor_half_step_s_ = -1.0;  ///< increments' half step; < 0: anchor at the next step
  int steps_since_anchor_ = 0;
  math::Rng current_rng_;
  VehicleTruth truth_;
};

}  // namespace gannet::drivers
