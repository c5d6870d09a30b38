#pragma once
// The Morvarid search-ball + potential-field path follower (REFERENCE.md §2.3, seed 000 §2.4).

#include "gannet/tasks/path_follower.hpp"

namespace gannet::tasks {

/// System task "guidance.search_ball": the published Morvarid law, kept selectable so it can
/// be compared with ILOS and Serret–Frenet. It outputs thruster forces (Mode::Thrust); obstacle
/// repulsion (seed 000 eq. 18) is added by ObstacleAvoidance downstream.
///
/// Each period (seed 000 eqs. 12–17, angles converted to the project's heading convention):
///  1. goals: the two path points nearest the boat inside the search ball of radius 2 L,
///     searched only in the half-disc ahead of the boat, on the path from the active segment on;
///     if none is inside (the boat was pushed off the path, e.g. by an obstacle) the ball is
///     widened (×2 up to 64 L), then the nearest path points all round are taken — the seed
///     only says the boat "started a new navigation";
///  2. δ = atan2(Σ pot_i sin α_i, Σ pot_i cos α_i), pot_i = k2 d_i, α_i the bearing of goal i;
///     δ_rel = wrap(δ − path angle) (the seed calls δ the required orientation; its first line
///     runs along its angle origin, so there the two readings agree);
///  3. z1 = distance to the path, e_ψ = ψ − path angle; with the boat to starboard of the path
///        T_stbd = F0 + z1 + |δ_rel| + 3 e_ψ,  T_port = F0 − z1 − |δ_rel| − 3 e_ψ
///     and the mirror to port, F0 = base_force − (lateral spread of the two goals) − 5 z1.
/// Choices where the seed is silent or inconsistent, stated in docs/validation.md:
///  * the angles enter in degrees (the seed's units of ψ and δ; in radians the angle terms would
///    be a few newtons and the law would not steer);
///  * the heading term always opposes the heading error (as the seed says it must); the seed's
///    literal mirror formula flips its sign on one side of the path, which is destabilising;
///  * the "lateral spread" is the difference of the two goals' coordinates normal to the
///    survey's first line (the seed's y);
///  * base_force_n 48 N gives 1.0 m/s on the Morvarid model (the seed: k1 ≈ 30 % of the 150 N
///    limit of its runs, 45 N, and ~60 N measured for 1 m/s);
///  * F0 is floored at 30 % of the base force (far off the path −5 z1 would reverse the boat);
///  * the path part of the thrust is limited to path_thrust_limit_n (150 N, the seed's runs).
/// The published defect — after the last goal the boat oscillates — is fixed by the base
/// class (Done and Stop at the end); `faithful_end` true reproduces it (the law keeps searching,
/// with the ball widened all round, and hunts around the last point).
class SearchBallGuidance final : public PathFollower {
 public:
  std::string_view name() const noexcept override { return "guidance.search_ball"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  /// Number of goals found in the last update (0, 1 or 2) and the ball radius used.
  int goals_found() const noexcept { return goals_; }
  double ball_radius_used_m() const noexcept { return ball_used_; }

 private:
  GuidanceCommand guide(const math::NavState& nav, const PathProgress& p, double dt_s) noexcept override;
  void configure_law(const ParamSet& p) override;
  void start_law(math::Time now) noexcept override;
  bool law_handles_end() const noexcept override { return faithful_end_; }

  double ball_m_ = 7.6;
  double base_n_ = 48.0;
  double spread_gain_ = 1.0;
  double drift_gain_ = 5.0;
  double heading_gain_ = 3.0;
  double limit_n_ = 150.0;
  bool faithful_end_ = false;
  int goals_ = 0;
  double ball_used_ = 0.0;
};

}  // namespace gannet::tasks
