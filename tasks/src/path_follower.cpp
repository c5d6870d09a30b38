#include "gannet/tasks/path_follower.hpp"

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

bool PathFollower::set_path(Path path) {
  if (running() || !path.validate().empty()) return false;
  path_ = std::move(path);
  return true;
}

void PathFollower::do_configure(const ParamSet& p) {
  switch_distance_m_ = param_real(p, "switch_distance_m", switch_distance_m_);
  arrival_radius_m_ = param_real(p, "arrival_radius_m", arrival_radius_m_);
  speed_override_ = param_real(p, "speed_mps", speed_override_);
  configure_law(p);
}

void PathFollower::do_start(math::Time now) noexcept {
  tracker_.reset();
  done_ = failed_ = false;
  progress_ = {};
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
  cmd_.stamp = now;
}

}  // namespace gannet::tasks
