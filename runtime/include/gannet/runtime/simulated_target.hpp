#pragma once
// A vessel the plan scripts for simulation (a mothership to dock with, a drifter to
// intercept), and the sensor the vehicle observes it with: range and bearing with the noise
// of REFERENCE.md §3 (σr 10 m, its error limited to 10 % of the range; σα 1°) at 10 Hz.
// The truth exists only here, for scoring; the vehicle sees the observations.

#include <cmath>

#include "gannet/math/random.hpp"
#include "gannet/missions/plan.hpp"
#include "gannet/primitives/behaviour.hpp"

namespace gannet::runtime {

/// The range-bearing sensor of REFERENCE.md §3 (seed 002 §IV.B), at the thesis's 0.1 s period.
struct TargetSensorModel {
  double period_s = 0.1;
  double range_sigma_m = 10.0;
  double range_error_fraction = 0.1;  ///< the range error is limited to this fraction of the range
  double bearing_sigma_rad = 0.0174533;
};

/// A scripted target and its range-bearing sensor. Control thread only; noexcept and
/// allocation-free after construction.
class SimulatedTarget final : public primitives::TargetSource {
 public:
  using Sensor = TargetSensorModel;
  SimulatedTarget(const missions::PlanTarget& target, std::uint64_t seed, Sensor sensor = {}) noexcept
      : target_(target), sensor_(sensor), rng_(seed, 0x7a67u) {}

  /// True position and velocity at mission time t (a circle arc when it turns).
  void truth(double t_s, math::Vec2& pos, math::Vec2& vel) const noexcept {
    const double h0 = target_.heading_rad, w = target_.turn_rate_rps, v = target_.speed_mps;
    const math::Vec2 p0(target_.start.ned.north_m, target_.start.ned.east_m);
    const double h = h0 + w * t_s;
    vel = v * math::Vec2(std::cos(h), std::sin(h));
    if (std::abs(w) < 1e-9) {
      pos = p0 + v * t_s * math::Vec2(std::cos(h0), std::sin(h0));
    } else {
      pos = p0 + (v / w) * math::Vec2(std::sin(h) - std::sin(h0), std::cos(h0) - std::cos(h));
    }
  }

  /// Mission time of `now` (the loop's clock starts at 0 with the mission).
  void set_time(double t_s, const math::Vec2& true_own_pos) noexcept {
    t_s_ = t_s;
    own_true_ = true_own_pos;
  }

  bool observe(math::Time now, const math::NavState& own, tasks::TargetObservation& out) noexcept override {
    if (t_s_ + 1e-9 < next_s_) return false;
    next_s_ = t_s_ + sensor_.period_s;
    math::Vec2 pos, vel;
    truth(t_s_, pos, vel);
    // The sensor measures the true relative geometry; the vehicle places it about where it
    // believes it is.
    const math::Vec2 rel = pos - own_true_;
    const double r = rel.norm();
    out.stamp = now;
    out.range_m = r + std::clamp(sensor_.range_sigma_m * rng_.normal(), -sensor_.range_error_fraction * r,
                                 sensor_.range_error_fraction * r);
    out.bearing_rad = std::atan2(rel.y(), rel.x()) + sensor_.bearing_sigma_rad * rng_.normal();
    out.elevation_rad = 0.0;
    out.own_pos_ned_m = {own.pos_ned_m.x(), own.pos_ned_m.y(), 0.0};
    return true;
  }

  [[nodiscard]] const std::string& name() const noexcept { return target_.name; }

 private:
  missions::PlanTarget target_;
  Sensor sensor_;
  math::Rng rng_;
  double t_s_ = 0.0;
  double next_s_ = 0.0;
  math::Vec2 own_true_ = math::Vec2::Zero();
};

}  // namespace gannet::runtime
