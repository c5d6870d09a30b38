#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

math::Diagnostics SystemTask::configure(const ParamSet& params) {
  const std::string source(name());
  if (state_ == TaskState::Running) {
    return {{"task.running", "", "cannot configure a running task; stop it first", source}};
  }
  math::Diagnostics diags = schema().validate(params);
  if (diags.empty()) {
    const ParamSet resolved = schema().with_defaults(params);
    diags = do_validate(resolved);
    if (diags.empty()) {
      do_configure(resolved);
      state_ = TaskState::Configured;
    }
  }
  for (auto& d : diags) {
    if (d.source.empty()) d.source = source;
  }
  return diags;
}

bool SystemTask::start(math::Time now) noexcept {
  if (state_ != TaskState::Configured) return false;
  state_ = TaskState::Running;
  health_ = {HealthLevel::Ok, {}, now};
  do_start(now);
  raise(TaskEventKind::Started, now);
  return true;
}

void SystemTask::stop(math::Time now) noexcept {
  if (state_ != TaskState::Running) return;
  do_stop(now);
  state_ = TaskState::Configured;
  health_ = {HealthLevel::Stopped, {}, now};
  raise(TaskEventKind::Stopped, now);
}

void SystemTask::update(math::Time now, math::Duration dt) noexcept {
  if (state_ != TaskState::Running) return;
  do_update(now, dt);
}

bool SystemTask::poll_event(TaskEvent& out) noexcept {
  if (events_.empty()) return false;
  out = events_.front();
  events_.pop();
  return true;
}

void SystemTask::raise(TaskEventKind kind, math::Time time, std::string_view code) noexcept {
  if (!events_.push({kind, time, code})) ++dropped_events_;
}

TaskSnapshot SystemTask::snapshot() const {
  TaskSnapshot s;
  if (state_ != TaskState::Running) return s;
  s.version = do_state_version();
  if (s.version == 0) return s;
  StateWriter out(s.values);
  do_snapshot(out);
  return s;
}

RestoreResult SystemTask::restore(const TaskSnapshot& s) noexcept {
  if (state_ != TaskState::Running) return RestoreResult::NotRunning;
  if (s.version != do_state_version()) return RestoreResult::WrongVersion;
  StateReader in(s.values);
  if (s.version == 0) return in.result();
  return do_restore(in);
}

std::string_view restore_result_name(RestoreResult r) noexcept {
  switch (r) {
    case RestoreResult::Ok: return "ok";
    case RestoreResult::NotRunning: return "task.not_running";
    case RestoreResult::WrongVersion: return "task.state_version";
    case RestoreResult::WrongSize: return "task.state_size";
    case RestoreResult::BadValue: return "task.state_value";
  }
  return "?";
}

std::string_view health_level_name(HealthLevel level) noexcept {
  switch (level) {
    case HealthLevel::Ok: return "ok";
    case HealthLevel::Degraded: return "degraded";
    case HealthLevel::Fault: return "fault";
    case HealthLevel::Stopped: return "stopped";
  }
  return "?";
}

void SystemTask::set_health(HealthLevel level, std::string_view reason, math::Time now) noexcept {
  const HealthLevel old = health_.level;
  if (old == level && health_.reason == reason) return;
  health_ = {level, reason, now};
  if (old == level) return;
  if (level == HealthLevel::Fault) {
    raise(TaskEventKind::Fault, now, reason);
  } else if (old == HealthLevel::Fault) {
    raise(TaskEventKind::FaultCleared, now, reason);
  }
  if (level == HealthLevel::Degraded) {
    raise(TaskEventKind::Degraded, now, reason);
  } else if (old == HealthLevel::Degraded && level == HealthLevel::Ok) {
    raise(TaskEventKind::Recovered, now, reason);
  }
}

}  // namespace gannet::tasks
