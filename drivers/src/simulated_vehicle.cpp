#include "gannet/drivers/simulated_vehicle.hpp"

#include <algorithm>
#include <cmath>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/math/maneuvering_model.hpp"

namespace gannet::drivers {
namespace {
constexpr std::uint64_t kCurrentStream = 101;
constexpr std::uint64_t kWaveStream = 102;
}  // namespace

SimulatedVehicle::SimulatedVehicle(const VehicleDefinition& vehicle, const SimulationConfig& config)
    : vehicle_(vehicle), config_(config), current_rng_(config.seed, kCurrentStream) {
  reset(math::Time{}, VehicleInitialState{});
}

void SimulatedVehicle::reset(math::Time t0, const VehicleInitialState& initial) noexcept {
  t_ = t0;
  t0_ = t0;
  x_ << initial.pos_ned_m, initial.heading_rad, initial.nu_water, initial.thrust_n;
  current_deviation_.setZero();
  current_rng_ = math::Rng(config_.seed, kCurrentStream);
  effectiveness_.setOnes();

  math::Rng wave_rng(config_.seed, kWaveStream);
  // Three components per axis with periods spread around the nominal one, so the sum is
  // irregular but bounded by the sum of amplitudes.
  constexpr std::array<double, 3> kPeriodFactor{0.7, 1.0, 1.45};
  constexpr std::array<double, 3> kAmplitudeShare{0.3, 0.45, 0.25};
  for (std::size_t axis = 0; axis < 3; ++axis) {
    for (std::size_t i = 0; i < 3; ++i) {
      auto& w = waves_[axis][i];
      const double period = config_.disturbance.period_s * kPeriodFactor[i] * wave_rng.uniform(0.9, 1.1);
      w.omega_rps = math::kTwoPi / std::max(period, 1e-3);
      w.phase_rad = wave_rng.uniform(0.0, math::kTwoPi);
      w.amplitude = kAmplitudeShare[i] * std::abs(config_.disturbance.max_wrench[static_cast<Eigen::Index>(axis)]);
    }
  }
  phasor_half_step_s_ = -1.0;
  update_truth(initial.thrust_n, disturbance_at(0.0));
}

void SimulatedVehicle::set_current_mean(const math::Vec2& mean_ned_mps) noexcept {
  config_.current.mean_ned_mps = mean_ned_mps;
  update_truth(truth_.thruster_state_n, truth_.disturbance);
}

void SimulatedVehicle::set_thruster_effectiveness(double port, double stbd) noexcept {
  effectiveness_ = {std::clamp(port, 0.0, 1.0), std::clamp(stbd, 0.0, 1.0)};
}

double SimulatedVehicle::saturate_thrust(double demand_n) const noexcept {
  return vehicle_.thrusters.saturate(demand_n);
}

math::Vec3 SimulatedVehicle::disturbance_at(double t_s) const noexcept {
  math::Vec3 tau = math::Vec3::Zero();
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    for (const auto& w : waves_[static_cast<std::size_t>(axis)]) {
      tau[axis] += w.amplitude * std::sin(w.omega_rps * t_s + w.phase_rad);
    }
  }
  return tau;
}

void SimulatedVehicle::anchor_waves(double t_s, double half_step_s) noexcept {
  for (std::size_t axis = 0; axis < 3; ++axis) {
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& w = waves_[axis][i];
      auto& p = phasors_[axis][i];
      p.s = std::sin(w.omega_rps * t_s + w.phase_rad);
      p.c = std::cos(w.omega_rps * t_s + w.phase_rad);
      p.ds = std::sin(w.omega_rps * half_step_s);
      p.dc = std::cos(w.omega_rps * half_step_s);
    }
  }
  phasor_half_step_s_ = half_step_s;
  steps_since_anchor_ = 0;
}

math::Vec3 SimulatedVehicle::phasor_disturbance() const noexcept {
  math::Vec3 tau = math::Vec3::Zero();
  for (std::size_t axis = 0; axis < 3; ++axis)
    for (std::size_t i = 0; i < 3; ++i) tau[static_cast<Eigen::Index>(axis)] += waves_[axis][i].amplitude * phasors_[axis][i].s;
  return tau;
}

math::Vec3 SimulatedVehicle::rotate_waves() noexcept {
  for (auto& axis : phasors_) {
    for (auto& p : axis) {
      const double s = p.s * p.dc + p.c * p.ds;  // sin(a + d)
      const double c = p.c * p.dc - p.s * p.ds;  // cos(a + d)
      p.s = s;
      p.c = c;
    }
  }
  return phasor_disturbance();
}

namespace {

/// cos and sin of (ψ + δ) from those of ψ: the angle sum with sin δ and cos δ as their Taylor
/// series to δ⁷ and δ⁶, whose first omitted terms (δ⁹/9!, δ⁸/8!) are below a double's rounding
/// for |δ| ≤ 0.02 rad (a sub-step's δ is h·r, 0.01 rad at 1 rad/s); a larger δ is evaluated
/// directly.
void rotated_by(double c0, double s0, double delta, double& c, double& s) noexcept {
  if (std::abs(delta) > 0.02) {
    const double a = std::atan2(s0, c0) + delta;
    c = std::cos(a), s = std::sin(a);
    return;
  }
  const double d2 = delta * delta;
  const double sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
  const double cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
  c = c0 * cd - s0 * sd;
  s = s0 * cd + c0 * sd;
}

}  // namespace

SimulatedVehicle::State SimulatedVehicle::derivative(const State& x, const math::Vec3& disturbance,
                                                     const math::Vec2& demand_n) const noexcept {
  return derivative(x, disturbance, demand_n, std::cos(x[2]), std::sin(x[2]));
}

SimulatedVehicle::State SimulatedVehicle::derivative(const State& x, const math::Vec3& disturbance,
                                                     const math::Vec2& demand_n, double cos_psi,
                                                     double sin_psi) const noexcept {
  const math::Vec3 nu = x.segment<3>(3);
  const math::Vec2 current = config_.current.mean_ned_mps + current_deviation_;
  const double tc = vehicle_.thrusters.time_constant_s;
  const math::Vec2 thrust = tc > 0.0 ? math::Vec2(x.segment<2>(6)) : demand_n;
  const math::Vec2 delivered = thrust.cwiseProduct(effectiveness_);
  const math::Vec3 tau = math::thrust_to_wrench(delivered.x(), delivered.y(),
                                                vehicle_.hull.thruster_separation_m) +
                         disturbance;
  State dx;
  dx.segment<2>(0) = math::Vec2{cos_psi * nu.x() - sin_psi * nu.y(), sin_psi * nu.x() + cos_psi * nu.y()} + current;
  dx[2] = nu.z();
  dx.segment<3>(3) = math::body_acceleration(vehicle_.hull, nu, tau);
  if (tc > 0.0) {
    dx.segment<2>(6) = (demand_n - thrust) / tc;
  } else {
    dx.segment<2>(6).setZero();
  }
  return dx;
}

void SimulatedVehicle::step(const math::ThrusterCommand& command, math::Duration dt) noexcept {
  if (dt <= math::Duration::zero()) return;
  const math::Vec2 demand{saturate_thrust(command.port_n), saturate_thrust(command.stbd_n)};
  const auto max_sub = std::max(config_.max_substep, math::Duration{1});
  const auto n = static_cast<int>((dt.count() + max_sub.count() - 1) / max_sub.count());
  const double h = math::to_seconds(dt) / n;
  const double t_s = math::to_seconds(t_ - t0_);
  if (vehicle_.thrusters.time_constant_s <= 0.0) x_.segment<2>(6) = demand;
  if (phasor_half_step_s_ != 0.5 * h || steps_since_anchor_ >= kWaveAnchorSteps) anchor_waves(t_s, 0.5 * h);
  ++steps_since_anchor_;
  math::Vec3 d0 = phasor_disturbance();
  for (int i = 0; i < n; ++i) {
    const math::Vec3 d_half = rotate_waves();
    const math::Vec3 d1 = rotate_waves();
    // One sin/cos a sub-step: the stages' headings differ from the step's by at most h·r, and
    // sin/cos of the stage heading follow by the angle sum (rotated_by).
    const double c0 = std::cos(x_[2]), s0 = std::sin(x_[2]);
    double c = c0, sn = s0;
    const State k1 = derivative(x_, d0, demand, c, sn);
    rotated_by(c0, s0, 0.5 * h * k1[2], c, sn);
    const State k2 = derivative(x_ + 0.5 * h * k1, d_half, demand, c, sn);
    rotated_by(c0, s0, 0.5 * h * k2[2], c, sn);
    const State k3 = derivative(x_ + 0.5 * h * k2, d_half, demand, c, sn);
    rotated_by(c0, s0, h * k3[2], c, sn);
    const State k4 = derivative(x_ + h * k3, d1, demand, c, sn);
    x_ += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    d0 = d1;
  }
  x_[2] = math::wrap_pi(x_[2]);
  t_ += dt;

  // The current deviation changes slowly (time constants of minutes), so it is held constant
  // within a control period and advanced here with the exact Gauss–Markov discretisation.
  const auto& cc = config_.current;
  if (cc.walk_sigma_mps_per_sqrt_s > 0.0) {
    const double dts = math::to_seconds(dt);
    double decay = 1.0;
    double sigma = cc.walk_sigma_mps_per_sqrt_s * std::sqrt(dts);
    if (cc.walk_time_constant_s > 0.0) {
      decay = std::exp(-dts / cc.walk_time_constant_s);
      sigma = cc.walk_sigma_mps_per_sqrt_s *
              std::sqrt(0.5 * cc.walk_time_constant_s * (1.0 - decay * decay));
    }
    for (Eigen::Index i = 0; i < 2; ++i) {
      current_deviation_[i] = std::clamp(decay * current_deviation_[i] + sigma * current_rng_.normal(),
                                         -cc.max_deviation_mps, cc.max_deviation_mps);
    }
  }
  update_truth(demand, phasor_disturbance());
}

void SimulatedVehicle::update_truth(const math::Vec2& demand_n, const math::Vec3& disturbance) noexcept {
  const State dx = derivative(x_, disturbance, demand_n);
  truth_.stamp = t_;
  truth_.pos_ned_m = x_.segment<2>(0);
  truth_.heading_rad = math::wrap_pi(x_[2]);
  truth_.nu_water = x_.segment<3>(3);
  truth_.thruster_state_n = x_.segment<2>(6);
  truth_.delivered_thrust_n = truth_.thruster_state_n.cwiseProduct(effectiveness_);
  truth_.current_ned_mps = config_.current.mean_ned_mps + current_deviation_;
  truth_.vel_ned_mps = dx.segment<2>(0);
  // Earth-relative acceleration in body axes: d/dt(R ν_r + c) = R(ν̇_r + r × ν_r) for a
  // current constant over the step (math/frames.hpp signs: r × (u, v) = (−r v, r u)).
  const double r = x_[5];
  truth_.accel_body_mps2 = {dx[3] - r * x_[4], dx[4] + r * x_[3]};
  truth_.disturbance = disturbance;
}

}  // namespace gannet::drivers
