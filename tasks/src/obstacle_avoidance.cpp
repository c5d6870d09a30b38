#include "gannet/tasks/obstacle_avoidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"
#include "gannet/math/frames.hpp"

namespace gannet::tasks {

const ParamSchema& ObstacleAvoidance::static_schema() {
  static const ParamSchema schema{
      {"detection_range_m", ParamType::Real, "m", 80.0, 1.0, 1e4, "obstacles whose centre is farther than this are ignored (the Lidar sees < 200 m)"},
      {"lidar_fov_rad", ParamType::Real, "rad", 3.316, 0.1, 6.2832, "field of view ahead for the potential field (190 deg)"},
      {"clearance_m", ParamType::Real, "m", 15.0, 0.0, 1000.0, "margin between hull and obstacle edge on a detour"},
      {"hull_radius_m", ParamType::Real, "m", 1.9, 0.0, 100.0, "radius of the disc that covers the hull (L/2)"},
      {"emergency_distance_m", ParamType::Real, "m", 3.0, 0.0, 100.0, "edge-to-hull distance that cuts the thrusters"},
      {"emergency_release_m", ParamType::Real, "m", 6.0, 0.0, 100.0, "distance beyond which the emergency ends"},
      {"lookahead_m", ParamType::Real, "m", 120.0, 1.0, 1e4, "how far along the commanded heading a disc blocks it"},
      {"potential_k2", ParamType::Real, "N", 50.0, 0.0, 1e5, "k2 of k_obs = k1 width + k2 (seed 000: 50)"},
      {"potential_k1_max", ParamType::Real, "N/m", 35.0, 0.0, 1e4, "upper bound of the adaptive k1 (seed 000: 35)"},
      {"potential_k1_rate", ParamType::Real, "N/(m*s)", 0.5, 0.0, 1e4, "rate at which k1 rises or falls"},
      {"thrust_limit_n", ParamType::Real, "N", 445.0, 1.0, 1e5, "saturation of the repelled thrusts (seed 000: 445 N)"},
      {"speed_step_mps", ParamType::Real, "m/s", 0.25, 0.01, 10.0, "one 'gear' of the moving-obstacle slow-down"},
      {"step_period_s", ParamType::Real, "s", 2.0, 0.05, 100.0, "time between speed steps"},
      {"collision_horizon_s", ParamType::Real, "s", 60.0, 1.0, 3600.0, "how far ahead crossing tracks count"},
  };
  return schema;
}

void ObstacleAvoidance::do_configure(const ParamSet& p) {
  detection_range_m_ = param_real(p, "detection_range_m", detection_range_m_);
  fov_rad_ = param_real(p, "lidar_fov_rad", fov_rad_);
  clearance_m_ = param_real(p, "clearance_m", clearance_m_);
  hull_radius_m_ = param_real(p, "hull_radius_m", hull_radius_m_);
  emergency_m_ = param_real(p, "emergency_distance_m", emergency_m_);
  release_m_ = std::max(emergency_m_, param_real(p, "emergency_release_m", release_m_));
  lookahead_m_ = param_real(p, "lookahead_m", lookahead_m_);
  k2_ = param_real(p, "potential_k2", k2_);
  k1_max_ = param_real(p, "potential_k1_max", k1_max_);
  k1_rate_ = param_real(p, "potential_k1_rate", k1_rate_);
  thrust_limit_n_ = param_real(p, "thrust_limit_n", thrust_limit_n_);
  speed_step_ = param_real(p, "speed_step_mps", speed_step_);
  step_period_s_ = param_real(p, "step_period_s", step_period_s_);
  horizon_s_ = param_real(p, "collision_horizon_s", horizon_s_);
}

void ObstacleAvoidance::set_obstacles(const Obstacle* obstacles, std::size_t count) noexcept {
  count_ = std::min(count, kMaxObstacles);
  for (std::size_t i = 0; i < count_; ++i) obstacles_[i] = obstacles[i];
}

void ObstacleAvoidance::set_path_ahead(const math::Vec2* points, std::size_t count) noexcept {
  path_count_ = std::min(count, kMaxPathPoints);
  for (std::size_t i = 0; i < path_count_; ++i) path_[i] = points[i];
}

bool ObstacleAvoidance::engaged() const noexcept {
  if (emergency_ || speed_scale_ < 1.0) return true;
  return std::any_of(memory_.begin(), memory_.end(), [](const Memory& m) { return m.used && m.side != 0.0; });
}

void ObstacleAvoidance::do_start(math::Time now) noexcept {
  memory_ = {};
  active_ = emergency_ = false;
  speed_scale_ = 1.0;
  step_timer_s_ = 0.0;
  out_ = {now};
}

ObstacleAvoidance::Memory& ObstacleAvoidance::memory_for(std::uint32_t id) noexcept {
  for (Memory& m : memory_) {
    if (m.used && m.id == id) return m;
  }
  for (Memory& m : memory_) {
    if (!m.used) {
      m = {id, true, 0.0, 0.0, std::numeric_limits<double>::infinity()};
      return m;
    }
  }
  memory_[0] = {id, true, 0.0, 0.0, std::numeric_limits<double>::infinity()};  // more ids than slots: recycle
  return memory_[0];
}

void ObstacleAvoidance::do_update(math::Time now, math::Duration dt) noexcept {
  out_ = in_;
  out_.stamp = now;
  active_ = false;
  min_clearance_ = std::numeric_limits<double>::infinity();
  if (!nav_.valid) return;
  for (std::size_t i = 0; i < count_; ++i) {
    const double edge = (obstacles_[i].centre_ned_m - nav_.pos_ned_m).norm() - 0.5 * obstacles_[i].width_m - hull_radius_m_;
    min_clearance_ = std::min(min_clearance_, edge);
  }
  if (emergency_ ? min_clearance_ < release_m_ : min_clearance_ < emergency_m_) {
    emergency_ = true;
    out_ = {now, GuidanceCommand::Mode::Stop};
    active_ = true;
    set_health(HealthLevel::Fault, "avoid.emergency_stop", now);
    return;
  }
  emergency_ = false;
  set_health(HealthLevel::Ok, "", now);
  const double dt_s = math::to_seconds(dt);
  if (in_.mode == GuidanceCommand::Mode::Thrust) {
    potential_field(dt_s);
  } else if (in_.mode == GuidanceCommand::Mode::Setpoint) {
    moving(dt_s);
    detour();
  }
}

void ObstacleAvoidance::potential_field(double dt_s) noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    const Obstacle& o = obstacles_[i];
    const math::Vec2 rel = o.centre_ned_m - nav_.pos_ned_m;
    const double d = rel.norm();
    const double rel_bearing = math::angle_difference(math::bearing_of(rel), nav_.heading_rad);
    if (d > detection_range_m_ || std::abs(rel_bearing) > 0.5 * fov_rad_) continue;
    Memory& m = memory_for(o.id);
    // Seed 000: k1 grows while the obstacle gets closer and falls while it recedes.
    m.k1 = std::clamp(m.k1 + (d < m.last_distance ? k1_rate_ : -k1_rate_) * dt_s, 0.0, k1_max_);
    m.last_distance = d;
    if (m.side == 0.0) m.side = rel_bearing > 0.0 ? -1.0 : 1.0;  // to starboard → pass to port
    const double push = (m.k1 * o.width_m + k2_) / std::sqrt(d + 1.0);
    // side −1 (pass to port): T_port −= push, T_stbd += push.
    out_.port_n += m.side * push;
    out_.stbd_n -= m.side * push;
    active_ = true;
  }
  out_.port_n = std::clamp(out_.port_n, -thrust_limit_n_, thrust_limit_n_);
  out_.stbd_n = std::clamp(out_.stbd_n, -thrust_limit_n_, thrust_limit_n_);
}

void ObstacleAvoidance::detour() noexcept {
  const math::Vec2 p = nav_.pos_ned_m;
  // The track over the ground is what meets an obstacle, not the bow: in a current the
  // vehicle crabs, and its heading may point at a disc its course passes clear of. Work in
  // course (the commanded heading plus the present drift angle) and give back a heading.
  // Over the ground: the velocity through the water plus the estimated current (defined so,
  // whichever filter filled vel_ned_mps).
  const math::Vec2 ground = math::body_to_ned(nav_.vel_water_body_mps, nav_.heading_rad) +
                            (nav_.current_valid ? nav_.current_ned_mps : math::Vec2::Zero());
  const double drift =
      ground.norm() > 0.3 ? math::angle_difference(math::bearing_of(ground), nav_.heading_rad) : 0.0;
  double heading = math::wrap_pi(out_.heading_rad + drift);  // the course it would make good
  for (int pass = 0; pass < 2; ++pass) {  // a second pass catches a tangent that meets another disc
    for (std::size_t i = 0; i < count_; ++i) {
      const Obstacle& o = obstacles_[i];
      const math::Vec2 rel = o.centre_ned_m - p;
      const double d = rel.norm();
      Memory& m = memory_for(o.id);
      if (d > detection_range_m_ + 0.5 * o.width_m) {
        m.side = 0.0;
        continue;
      }
      const double radius = 0.5 * o.width_m + clearance_m_ + hull_radius_m_;
      const math::Vec2 u{std::cos(heading), std::sin(heading)};
      const double along = u.dot(rel);
      const double across = u.x() * rel.y() - u.y() * rel.x();  // > 0: obstacle to starboard of the ray
      if (along < -radius) {  // behind: the detour round it is over
        m.side = 0.0;
        continue;
      }
      const bool inside = d <= radius;
      if (m.side == 0.0) {
        // Where the path ahead comes nearest the (static) disc, and on which side of it the
        // obstacle lies (> 0: to starboard of the path).
        bool path_blocked = false;
        double path_across = 0.0;
        const bool use_path = path_count_ >= 2 && o.vel_ned_mps.norm() < 0.05;  // moving: moving()
        if (use_path) {
          for (std::size_t k = 0; k + 1 < path_count_ && !path_blocked; ++k) {
            const math::Vec2 a = path_[k], ab = path_[k + 1] - a;
            const double len2 = ab.squaredNorm();
            const double t = len2 > 1e-12 ? std::clamp((o.centre_ned_m - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
            if ((a + t * ab - o.centre_ned_m).norm() < radius) {
              path_blocked = true;
              const math::Vec2 ac = o.centre_ned_m - a;
              path_across = ab.x() * ac.y() - ab.y() * ac.x();
            }
          }
        }
        const double ray_range = use_path ? 2.0 * radius : lookahead_m_ + radius;
        const bool ray_blocked = along > 0.0 && along < ray_range && std::abs(across) < radius;
        if (!inside && !path_blocked && !ray_blocked) continue;
        // seed 000: obstacle right of the course → pass left; the path's course when known.
        const double side_of = path_blocked ? path_across : across;
        m.side = side_of > 1e-6 ? -1.0 : 1.0;
      }
      const double bearing = math::bearing_of(rel);
      if (!inside) {
        // Going round: the heading is held on the pass side's tangent whenever the law's
        // heading would enter the disc (lie between the tangents, the disc within lookahead);
        // otherwise the law steers, back onto its path. Continuous: no switching to chatter.
        const double half = std::asin(radius / d);
        const bool enters = std::abs(math::angle_difference(heading, bearing)) < half && d - radius < lookahead_m_;
        if (!enters) continue;
        heading = math::wrap_pi(bearing + m.side * half);
      } else {
        // Inside the disc: along it, turned outwards in proportion to the intrusion.
        const double intrusion = std::clamp((radius - d) / std::max(1.0, clearance_m_), 0.0, 1.0);
        heading = math::wrap_pi(bearing + m.side * (0.5 * math::kPi + 0.5 * intrusion));
      }
      active_ = true;
    }
  }
  if (active_) {
    out_.heading_rad = math::wrap_pi(heading - drift);
    out_.yaw_rate_ff_rps = 0.0;
  }
}

void ObstacleAvoidance::moving(double dt_s) noexcept {
  const math::Vec2 p = nav_.pos_ned_m;
  const math::Vec2 own_v = std::max(0.0, out_.speed_mps) * math::Vec2(std::cos(out_.heading_rad), std::sin(out_.heading_rad));
  bool conflict = false;
  bool conflict_at_rest = false;
  bool conflict_if_faster = false;  // speeding up one step would bring the conflict back
  std::size_t worst = 0;
  const double step = out_.speed_mps > 0.0 ? speed_step_ / out_.speed_mps : 1.0;
  for (std::size_t i = 0; i < count_; ++i) {
    const Obstacle& o = obstacles_[i];
    if (o.vel_ned_mps.norm() < 0.05) continue;  // static: the detour handles it
    const double radius = 0.5 * o.width_m + clearance_m_ + hull_radius_m_;
    auto cpa = [&](const math::Vec2& v_own) {
      const math::Vec2 r = o.centre_ned_m - p;
      const math::Vec2 v = o.vel_ned_mps - v_own;
      const double vv = v.squaredNorm();
      const double t = vv > 1e-9 ? std::clamp(-r.dot(v) / vv, 0.0, horizon_s_) : 0.0;
      return (r + t * v).norm() < radius && (t > 0.0 || r.norm() < radius);
    };
    // The vehicle's own velocity as well as the commanded one: it slows with a lag, and a
    // command that would clear the obstacle does not yet while the hull still runs on.
    if (cpa(speed_scale_ * own_v) || cpa(nav_.vel_ned_mps)) {
      conflict = true;
      worst = i;
      if (cpa(math::Vec2::Zero())) conflict_at_rest = true;
    }
    if (cpa(std::min(1.0, speed_scale_ + step) * own_v)) conflict_if_faster = true;
  }
  step_timer_s_ += dt_s;
  if (step_timer_s_ >= step_period_s_) {
    step_timer_s_ = 0.0;
    if (conflict) speed_scale_ = std::max(0.0, speed_scale_ - step);
    else if (!conflict_if_faster) speed_scale_ = std::min(1.0, speed_scale_ + step);
  }
  if (conflict || speed_scale_ < 1.0) active_ = true;
  out_.speed_mps *= speed_scale_;
  if (conflict && conflict_at_rest && speed_scale_ == 0.0) {
    // Coming straight at us: leave at 45° off the bearing from the obstacle.
    const math::Vec2 away = p - obstacles_[worst].centre_ned_m;
    const double across = obstacles_[worst].vel_ned_mps.x() * away.y() - obstacles_[worst].vel_ned_mps.y() * away.x();
    out_.heading_rad = math::wrap_pi(math::bearing_of(away) + (across >= 0.0 ? 1.0 : -1.0) * 0.25 * math::kPi);
    out_.speed_mps = in_.speed_mps;
  }
}

void ObstacleAvoidance::do_snapshot(StateWriter& out) const {
  for (const Memory& m : memory_) out.put(m.id), out.put(m.used), out.put(m.side), out.put(m.k1), out.put(m.last_distance);
  out.put(active_), out.put(emergency_), out.put(min_clearance_), out.put(speed_scale_), out.put(step_timer_s_);
}

RestoreResult ObstacleAvoidance::do_restore(StateReader& in) noexcept {
  std::array<Memory, kMaxObstacles> memory{};
  bool fits = true;
  for (Memory& m : memory) {
    m.id = static_cast<std::uint32_t>(in.integer(0, 0xffffffffLL));
    m.used = in.flag();
    m.side = in.real(), m.k1 = in.real(), m.last_distance = in.real();
    fits = fits && (m.side == -1.0 || m.side == 0.0 || m.side == 1.0) && std::isfinite(m.k1) && !std::isnan(m.last_distance);
  }
  const bool active = in.flag(), emergency = in.flag();
  const double min_clearance = in.real(), speed_scale = in.real(), step_timer = in.real();
  if (!fits || !(speed_scale >= 0.0 && speed_scale <= 1.0) || !std::isfinite(step_timer)) in.reject();
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  memory_ = memory;
  active_ = active, emergency_ = emergency, min_clearance_ = min_clearance, speed_scale_ = speed_scale, step_timer_s_ = step_timer;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
