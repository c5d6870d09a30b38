#pragma once
// Integral line-of-sight path following (issue 4, "Path following").

#include "gannet/tasks/path_follower.hpp"

namespace gannet::tasks {

/// System task "guidance.ilos": integral LOS (Børhaug, Pavlov & Pettersen 2008; Fossen 2011
/// §10.3.2) over the shared path base.
///
///   ψ_d = χ_p − atan((e + σ y_int) / Δ),   ẏ_int = Δ e / (Δ² + (e + σ y_int)²)
///
/// e the cross-track error (positive to starboard), χ_p the path angle, Δ the look-ahead.
/// The integral removes the steady offset a current or a sideslip would leave. It is kept as
/// a vector in NED (its component normal to the active segment is y_int): a current is fixed
/// in NED, so when the path turns — a U-turn reverses the line — the crab angle it needs turns
/// with it instead of having to be learnt again. It holds while |e| > freeze_cross_track_m
/// (obstacle detours, path capture) and is bounded by |σ y_int| ≤ integral_limit_m.
/// Curves: yaw-rate feedforward κ·U from the path's sampled curvature.
/// Current (`current_feedforward`, with a NavState whose current is valid): the LOS angle is
/// taken as the course over the ground, and the heading commanded is that course less the
/// crab angle asin(c⊥ / U) the estimated current needs at the commanded speed U (bounded by
/// `current_crab_limit_rad`); the integral then removes only what that leaves.
/// Seeded integral (`seed_integral_sigma_mps` > 0): at the step's first guidance, if the
/// current's 1 σ is at most that, y_int starts at Δ tan(asin(c⊥ / U)) / σ, where it settles on
/// a straight line in that current, instead of zero.
///
/// Δ = max(lookahead_m, U · lookahead_time_s), U the commanded speed: the path loop's time
/// constant Δ / U stays the same at every speed (8 s: damped behind the heading loop's
/// 0.25 rad/s reference). Optionally (`cross_track_filter_time_s` > 0; off by default) the
/// cross-track e goes through a complementary filter: the estimated ground velocity across the
/// path at high frequency, the estimated position below 1 / filter_time_s, so the steps the
/// position estimate takes at each GPS fix do not become heading demand. A bias b in that
/// velocity offsets the track by b · filter_time_s (docs/validation.md, "Guidance at speed").
class LosGuidance final : public PathFollower {
 public:
  std::string_view name() const noexcept override { return "guidance.ilos"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  /// The integral state's cross-track equivalent σ·y_int on the active segment (m).
  double integral_offset_m() const noexcept { return integral_offset_; }

 private:
  GuidanceCommand guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept override;
  void configure_law(const ParamSet& p) override;
  void start_law(math::Time now) noexcept override;
  void save_law(StateWriter& out) const override;
  void load_law(StateReader& in) noexcept override;

  double lookahead_m_ = 8.0;
  double lookahead_time_s_ = 8.0;
  double filter_time_s_ = 0.0;
  double xt_filtered_m_ = 0.0;
  std::size_t xt_segment_ = 0;
  bool xt_valid_ = false;
  double sigma_ = 0.25;
  double limit_m_ = 20.0;
  double freeze_m_ = 15.0;
  bool curvature_ff_ = true;
  bool current_ff_ = false;
  double crab_limit_rad_ = 0.6;
  double seed_sigma_mps_ = 0.05;
  bool seed_pending_ = false;
  math::Vec2 integral_ned_ = math::Vec2::Zero();
  double integral_offset_ = 0.0;
};

}  // namespace gannet::tasks
