#pragma once
// Serret–Frenet path following with a speed profile (REFERENCE.md §1.2, DELFIM).

#include "gannet/tasks/path_follower.hpp"

namespace gannet::tasks {

/// System task "guidance.serret_frenet": DELFIM's formulation (REFERENCE.md §1.2) — at the
/// closest path point P(s) the Serret–Frenet frame gives the distance e and the angle
/// χ̃ = χ − χ_p between the *total* velocity (over ground, course χ) and the path tangent;
/// both are driven to zero while the surge speed tracks the path's speed profile.
///
///   desired approach angle  χ̃_d(e) = −θ_a tanh(k e)       (e > 0: starboard of the path)
///   heading setpoint        ψ_d = χ_p + χ̃_d − β̂            β̂ = filtered (χ − ψ), the crab angle
///   yaw-rate feedforward    r_ff = κ ṡ + χ̃_d'(e) ė,  ṡ = U cos χ̃ / (1 − κ e),  ė = U sin χ̃
///   speed                   the path profile at P(s) (or speed_mps)
///
/// The measured crab angle replaces ILOS's integral: current and sideslip are compensated as
/// soon as the velocity over ground shows them (a complementary filter estimates it, REFERENCE
/// §1.1), at the price of feeding its noise into the heading (hence the filter, course_filter_s).
/// U = speed over ground. With a current estimate (the default EKF) β̂ comes from the current
/// triangle for the course asked, plus the hull's sideslip (`crab_from_current`); without one
/// it is measured, and holds below 0.2 m/s over the ground, below crab_min_surge_mps through
/// the water and above crab_max_yaw_rate_rps (turning). Either is bounded by crab_max_rad.
class SerretFrenetGuidance final : public PathFollower {
 public:
  std::string_view name() const noexcept override { return "guidance.serret_frenet"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  double crab_estimate_rad() const noexcept { return crab_; }

 private:
  GuidanceCommand guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept override;
  void configure_law(const ParamSet& p) override;
  void start_law(math::Time now) noexcept override;

  double approach_rad_ = 1.0;
  double gain_ = 0.1;
  double filter_s_ = 5.0;
  double crab_max_rad_ = 0.7;
  double crab_min_surge_mps_ = 0.3;
  double crab_max_yaw_rate_rps_ = 0.05;
  bool curvature_ff_ = true;
  bool crab_from_current_ = true;
  double crab_ = 0.0;
};

}  // namespace gannet::tasks
