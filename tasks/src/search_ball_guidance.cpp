#include "gannet/tasks/search_ball_guidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& SearchBallGuidance::static_schema() {
  static const ParamSchema schema{
      switch_distance_spec(),
      arrival_radius_spec(),
      {"boat_length_m", ParamType::Real, "m", 3.8, 0.1, 1000.0, "L; the search ball radius is 2 L (seed 000)"},
      {"base_force_n", ParamType::Real, "N", 48.0, 0.0, 1e4, "k1: per-thruster force on a straight path"},
      {"spread_gain", ParamType::Real, "N/m", 1.0, 0.0, 1e3, "slow-down per metre of lateral spread of the two goals"},
      {"drift_gain", ParamType::Real, "N/m", 5.0, 0.0, 1e3, "slow-down per metre of cross-track error (seed 000: 5)"},
      {"heading_gain", ParamType::Real, "N/deg", 3.0, 0.0, 1e3, "thrust difference per degree of heading error (seed 000: 3)"},
      {"path_thrust_limit_n", ParamType::Real, "N", 150.0, 1.0, 1e5, "limit of the path-following thrusts (seed 000 runs: 150 N)"},
      {"faithful_end", ParamType::Boolean, "1", false, std::nullopt, std::nullopt,
       "reproduce the published end-of-path oscillation instead of stopping"},
  };
  return schema;
}

void SearchBallGuidance::configure_law(const ParamSet& p) {
  ball_m_ = 2.0 * param_real(p, "boat_length_m", 3.8);
  base_n_ = param_real(p, "base_force_n", base_n_);
  spread_gain_ = param_real(p, "spread_gain", spread_gain_);
  drift_gain_ = param_real(p, "drift_gain", drift_gain_);
  heading_gain_ = param_real(p, "heading_gain", heading_gain_);
  limit_n_ = param_real(p, "path_thrust_limit_n", limit_n_);
  faithful_end_ = param_bool(p, "faithful_end", faithful_end_);
}

void SearchBallGuidance::start_law(math::Time) noexcept {
  goals_ = 0;
  ball_used_ = ball_m_;
}

GuidanceCommand SearchBallGuidance::guide(const math::NavState& nav, const PathProgress& pr, double) noexcept {
  const Path& path = this->path();
  const math::Vec2 pos = nav.pos_ned_m;
  const math::Vec2 fwd{std::cos(nav.heading_rad), std::sin(nav.heading_rad)};
  const bool hunting = finished();  // faithful_end after the last goal: the ball looks all round
  constexpr std::size_t kWindow = 256;  // points scanned from the active segment on (≈ 512 m at 2 m spacing)
  const std::size_t first = hunting ? (path.size() > kWindow ? path.size() - kWindow : 0) : pr.segment;
  const std::size_t last = std::min(path.size(), first + kWindow);
  std::size_t best[2] = {0, 0};
  double best_d[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  goals_ = 0;
  // Widen the ball (×2 up to 32 × 2 L) when it holds no goal; the last pass (radius = ∞, all
  // round) takes the nearest path points of the window, so a boat pushed far off the path by an
  // obstacle heads back to it ("started a new navigation", seed 000).
  for (int pass = 0; pass < 7 && goals_ == 0; ++pass) {
    const bool last_pass = pass == 6;
    const double radius = last_pass ? std::numeric_limits<double>::infinity() : ball_m_ * static_cast<double>(1 << pass);
    ball_used_ = radius;
    // "The nearest path line, then the goals on it": along the path from the active segment,
    // up to where the path distance exceeds what the ball can reach on that line.
    const double reach = pr.along_path_m + radius + std::abs(pr.cross_track_m);
    for (std::size_t i = first; i < last; ++i) {
      if (!hunting && !last_pass && path.distance_at(i) > reach) break;
      const math::Vec2 rel = path.point(i).pos_ned_m - pos;
      const double d = rel.norm();
      if (d >= radius || (!hunting && !last_pass && rel.dot(fwd) <= 0.0)) continue;  // half-disc ahead only
      if (d < best_d[0]) {
        best_d[1] = best_d[0];
        best[1] = best[0];
        best_d[0] = d;
        best[0] = i;
      } else if (d < best_d[1]) {
        best_d[1] = d;
        best[1] = i;
      }
    }
    goals_ = std::isfinite(best_d[1]) ? 2 : (std::isfinite(best_d[0]) ? 1 : 0);
  }
  GuidanceCommand c;
  c.mode = GuidanceCommand::Mode::Thrust;
  if (goals_ == 0) {  // an empty window (cannot happen on a valid path): hold rather than guess
    c.mode = GuidanceCommand::Mode::Stop;
    return c;
  }
  // Seed eq. 15: resultant direction of the attractive potentials pot_i = k2 d_i (k2 cancels).
  double sn = 0.0, cs = 0.0;
  for (int g = 0; g < goals_; ++g) {
    const math::Vec2 rel = path.point(best[g]).pos_ned_m - pos;
    const double alpha = math::bearing_of(rel);
    sn += best_d[g] * std::sin(alpha);
    cs += best_d[g] * std::cos(alpha);
  }
  // δ is the seed's "required orientation"; measured from the path direction (on the seed's
  // first line, which runs along its angle origin, that is the same number).
  const double delta_deg = std::abs(math::rad_to_deg(math::angle_difference(std::atan2(sn, cs), pr.path_angle_rad)));
  const double z1 = std::abs(pr.cross_track_m);
  const double e_psi_deg = math::rad_to_deg(math::angle_difference(nav.heading_rad, pr.path_angle_rad));
  double spread = 0.0;
  if (goals_ == 2 && path.segments() > 0) {
    const double a0 = path.segment_angle(0);
    const math::Vec2 normal{-std::sin(a0), std::cos(a0)};
    spread = std::abs(normal.dot(path.point(best[0]).pos_ned_m - path.point(best[1]).pos_ned_m));
  }
  // Floor at 30 % of the base force: the seed starts 10 m off the path, where −5 z1 alone
  // would put both thrusters astern and back the boat away from the path.
  const double f0 = std::max(0.3 * base_n_, base_n_ - spread_gain_ * spread - drift_gain_ * z1);
  const double steer = z1 + delta_deg;  // towards the path
  const double side = pr.cross_track_m >= 0.0 ? 1.0 : -1.0;  // +1: boat to starboard of the path
  // Starboard of the path: more starboard thrust turns the bow to port, towards the path.
  double stbd = f0 + side * steer + heading_gain_ * e_psi_deg;
  double port = f0 - side * steer - heading_gain_ * e_psi_deg;
  c.stbd_n = std::clamp(stbd, -limit_n_, limit_n_);
  c.port_n = std::clamp(port, -limit_n_, limit_n_);
  return c;
}

}  // namespace gannet::tasks
