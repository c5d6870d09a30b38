#include "gannet/tasks/path_follower.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"

namespace gannet::tasks {

ParamSpec PathFollower::switch_distance_spec() {
  return {"switch_distance_m", ParamType::Real, "m", 0.0, 0.0, 1000.0,
          "switch to the next segment this far before the end of the current one"};
}
ParamSpec PathFollower::arrival_radius_spec() {
  return {"arrival_radius_m", ParamType::Real, "m", 2.0, 0.0, 1000.0, "the path is complete within this of its end"};
}
ParamSpec PathFollower::speed_spec() {
  return {"speed_mps", ParamType::Real, "m/s", 0.0, 0.0, 20.0, "speed to hold; 0 = the path's speed profile"};
}

ParamSpec PathFollower::corner_radius_spec() {
  return {"corner_radius_m", ParamType::Real, "m", 1.5, 0.0, 1000.0,
          "capture law: overshoot allowed turning onto the next leg (speed limited before corners, on curves and "
          "by the heading error still to turn, and scaled by its cosine); 0 = off"};
}
ParamSpec PathFollower::corner_turn_rate_spec() {
  return {"corner_turn_rate_rps", ParamType::Real, "rad/s", 0.15, 0.01, 5.0,
          "capture law: the turn rate counted on in a corner (the heading controller's max_turn_rate_rps)"};
}
ParamSpec PathFollower::corner_decel_spec() {
  // REFERENCE.md §2.1: Morvarid coasts at (du u + du2 u² + du3 u³) / m11 = 0.098 m/s² from
  // 0.8 m/s. Planning that much leaves both thrusters at zero, where any yaw moment reverses
  // one; half of it keeps half the drag as thrust to steer with.
  return {"corner_decel_mps2", ParamType::Real, "m/s^2", 0.05, 0.01, 10.0,
          "capture law: deceleration planned before a corner (below coasting, so both thrusters stay ahead)"};
}

ParamSpec PathFollower::stop_decel_spec() {
  return {"stop_decel_mps2", ParamType::Real, "m/s^2", 0.0, 0.0, 10.0,
          "capture law: come to rest at the end of the path, braking at this deceleration (set by the runtime for a "
          "path whose end ends the mission: half the vehicle's astern thrust over its surge mass); 0 = run on at "
          "speed into what follows"};
}

double PathFollower::capture_speed(double speed_mps, bool& stopping) const noexcept {
  stopping = false;
  if (corner_radius_m_ <= 0.0 || !(speed_mps > 0.0)) return speed_mps;
  // Far off the bow, the heading error's cosine slows the vehicle so that it turns first
  // instead of running away from the leg it is to capture: GuidanceCommand::turn_first, applied
  // by the speed controller to the heading actually executed.
  double u = speed_mps;
  // On a sampled curve of curvature κ the turn needs U κ of yaw rate: keep half of the rate
  // counted on in reserve for the heading loop's corrections.
  auto curve_limit = [&](std::size_t k) {
    const double kappa = std::abs(path_.curvature(k));
    return kappa > 1e-9 ? 0.5 * corner_turn_rate_rps_ / kappa : std::numeric_limits<double>::infinity();
  };
  const std::size_t i = progress_.segment;
  // A current against the leg is added to the limits below: they are meant over the ground
  // (the overshoot, the braking distance and a curve's turn rate are the ground track's) and
  // the command is through the water, so a head current stronger than a corner's speed would
  // otherwise hold the vehicle short of the corner for ever (0.3 m/s against a 123° corner's
  // 0.15 m/s: the harbour survey's return route, PathInTheLoop in primitives_loop_test). A
  // current along the leg is not taken off: the limits stay through the water, as they were
  // tuned (taking it off too, so that the vehicle coasts into a corner with the current,
  // measured a worse overshoot: harbour survey max 4.06 against 3.66 m, Morvarid, 20 seeds).
  // Without a current estimate the limits are through the water.
  const double a = path_.segment_angle(i);
  const double along_current = nav_.current_valid ? nav_.current_ned_mps.dot(math::Vec2{std::cos(a), std::sin(a)}) : 0.0;
  auto through_water = [&](double ground) { return ground - std::min(0.0, along_current); };
  u = std::min(u, through_water(curve_limit(i)));
  if (i + 1 < path_.segments()) {
    // Turning onto a leg at speed U and rate r overshoots it by about R (1 − cos Δ), R = U / r:
    // the corner speed keeps that within corner_radius_m; before the corner (or a tighter
    // curve) the vehicle brakes along v² = v_c² + 2 a d.
    const double turn = std::abs(math::angle_difference(path_.segment_angle(i + 1), path_.segment_angle(i)));
    const double overshoot_per_m = 1.0 - std::cos(turn);
    double next = curve_limit(i + 1);
    if (overshoot_per_m > 1e-6) next = std::min(next, corner_turn_rate_rps_ * corner_radius_m_ / overshoot_per_m);
    const double to_go = std::max(0.0, path_.segment_length(i) - progress_.along_segment_m);
    u = std::min(u, through_water(std::sqrt(next * next + 2.0 * corner_decel_mps2_ * to_go)));
  }
  if (stop_decel_mps2_ > 0.0) {
    // The end of a path that ends the mission is a corner with nothing after it: the step ends
    // on the arrival circle, to be crossed at the speed from which braking at a stops within
    // the overshoot a corner allows, v_e² = 2 a corner_radius_m; before it the vehicle brakes
    // along v² = v_e² + 2 a d, over the ground. Here the current along the leg is taken off as
    // well as a head current added: a current astern would carry it on past the end.
    const double to_circle = std::max(0.0, path_.length() - progress_.along_path_m - arrival_radius_m_);
    const double stop = std::sqrt(2.0 * stop_decel_mps2_ * (to_circle + corner_radius_m_)) - along_current;
    if (stop < u) u = stop, stopping = true;
  }
  return u;
}

bool PathFollower::set_path(Path path) {
  if (running() || !path.validate().empty()) return false;
  path_ = std::move(path);
  return true;
}

bool PathFollower::refill_path(std::span<const PathPoint> points) {
  if (running()) return false;
  path_.assign(points);
  return path_.validate().empty();
}

void PathFollower::do_configure(const ParamSet& p) {
  switch_distance_m_ = param_real(p, "switch_distance_m", switch_distance_m_);
  arrival_radius_m_ = param_real(p, "arrival_radius_m", arrival_radius_m_);
  speed_override_ = param_real(p, "speed_mps", speed_override_);
  corner_radius_m_ = param_real(p, "corner_radius_m", corner_radius_m_);
  corner_turn_rate_rps_ = param_real(p, "corner_turn_rate_rps", corner_turn_rate_rps_);
  corner_decel_mps2_ = param_real(p, "corner_decel_mps2", corner_decel_mps2_);
  stop_decel_mps2_ = param_real(p, "stop_decel_mps2", stop_decel_mps2_);
  configure_law(p);
}

void PathFollower::do_start(math::Time now) noexcept {
  tracker_.reset();
  done_ = failed_ = false;
  progress_ = {};
  turn_segment_ = SIZE_MAX;
  turning_ = false;
  cmd_ = {now, GuidanceCommand::Mode::Idle};
  start_law(now);
}

void PathFollower::do_update(math::Time now, math::Duration dt) noexcept {
  if (path_.segments() == 0) {
    cmd_ = {now, GuidanceCommand::Mode::Stop};
    if (!failed_) raise(TaskEventKind::Failed, now, "path.empty");
    failed_ = true;
    return;
  }
  if (!nav_.valid) {
    cmd_ = {now, GuidanceCommand::Mode::Idle};
    set_health(HealthLevel::Degraded, "path.nav_invalid", now);
    return;
  }
  set_health(HealthLevel::Ok, "", now);
  progress_ = tracker_.update(path_, nav_.pos_ned_m, switch_distance_m_, arrival_radius_m_);
  if (progress_.finished && !done_) {
    done_ = true;
    raise(TaskEventKind::Done, now, "path.complete");
  }
  if (done_ && !law_handles_end()) {
    cmd_ = {now, GuidanceCommand::Mode::Stop};
    return;
  }
  cmd_ = guide(nav_, progress_, math::to_seconds(dt));
  if (cmd_.mode == GuidanceCommand::Mode::Setpoint) {
    bool stopping = false;
    cmd_.speed_mps = capture_speed(cmd_.speed_mps, stopping);
    cmd_.brake = stopping;  // the profile may fall faster than the speed loop's usual slew
    cmd_.turn_first = corner_radius_m_ > 0.0;
    if (progress_.segment != turn_segment_) turn_segment_ = progress_.segment, turning_ = true;
    if (cmd_.turn_first && turning_) {
      // The turn still to make overshoots by about (U / r)(1 − cos e), e the heading error: the
      // corner speed rule applied to it, so that the vehicle does not gather speed on the way
      // out of a corner (or a run-in) before it has turned. Only until it has (the limit no
      // longer binds): later heading errors are the avoidance's, which must not slow it.
      const double left = 1.0 - std::cos(math::angle_difference(cmd_.heading_rad, nav_.heading_rad));
      const double limit = left > 1e-9 ? corner_turn_rate_rps_ * corner_radius_m_ / left : cmd_.speed_mps;
      if (limit >= cmd_.speed_mps) turning_ = false;
      cmd_.speed_mps = std::min(cmd_.speed_mps, limit);
    }
  }
  cmd_.stamp = now;
}

void PathFollower::do_snapshot(StateWriter& out) const {
  out.put(done_), out.put(failed_);
  save_law(out);
}

RestoreResult PathFollower::do_restore(StateReader& in) noexcept {
  const bool done = in.flag(), failed = in.flag();
  load_law(in);
  if (const RestoreResult r = in.result(); r != RestoreResult::Ok) return r;
  done_ = done, failed_ = failed;
  return RestoreResult::Ok;
}

}  // namespace gannet::tasks
