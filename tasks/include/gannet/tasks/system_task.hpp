#pragma once
// System tasks (REFERENCE.md §1): a parameterised algorithm that implements one basic vehicle
// function — sensor acquisition, a navigation filter, a controller, an actuator driver — and
// runs periodically on the control loop. Vehicle primitives coordinate several of them through
// a Petri net; the runtime scheduler starts, stops and updates them.
//
// Lifecycle (owned by this base class; derived tasks implement only the hooks):
//
//   Unconfigured --configure(ok)--> Configured --start--> Running --stop--> Configured
//                  configure(errors) keeps the previous state; configure while Running is refused.
//
// Threading: one thread (the control loop) calls every member. update() is the real-time
// path: noexcept, no allocation, no blocking, bounded time (see budget()).

#include <cstdint>
#include <string_view>

#include "gannet/math/diagnostic.hpp"
#include "gannet/math/static_ring.hpp"
#include "gannet/math/time.hpp"
#include "gannet/tasks/param_schema.hpp"
#include "gannet/tasks/task_state.hpp"

namespace gannet::tasks {

/// What a task tells the scheduler. The scheduler maps these onto net events such as
/// `<step>.done`, `<step>.failed`, `<step>.fault`.
enum class TaskEventKind : std::uint8_t {
  Started,
  Stopped,
  Done,          ///< finished its job (e.g. a primitive's goal reached)
  Failed,        ///< cannot continue
  Fault,         ///< detected a vehicle or sensor fault (the task may keep running)
  FaultCleared,  ///< the fault condition is gone
  Degraded,      ///< still running, with reduced quality (e.g. lost a sensor)
  Recovered,     ///< no longer degraded
};

/// One event. `code` points to a string literal with static storage (no allocation), e.g.
/// "ekf.gps_rejected_repeatedly"; empty for plain lifecycle events.
struct TaskEvent {
  TaskEventKind kind = TaskEventKind::Started;
  math::Time time{};
  std::string_view code;
};

enum class HealthLevel : std::uint8_t { Ok, Degraded, Fault, Stopped };
/// "ok", "degraded", "fault", "stopped".
std::string_view health_level_name(HealthLevel level) noexcept;

/// Current health; `reason` is a static string literal ("" when Ok).
struct TaskHealth {
  HealthLevel level = HealthLevel::Stopped;
  std::string_view reason;
  math::Time since{};
};

/// Declared rate and execution-time budget, checked by the scheduler.
struct TaskTiming {
  math::Duration period = std::chrono::milliseconds(20);
  math::Duration budget = std::chrono::microseconds(50);
};

enum class TaskState : std::uint8_t { Unconfigured, Configured, Running };

/// Base class of every system task (non-virtual interface; hooks are private virtuals).
class SystemTask {
 public:
  static constexpr std::size_t kEventCapacity = 32;

  virtual ~SystemTask() = default;
  SystemTask(const SystemTask&) = delete;
  SystemTask& operator=(const SystemTask&) = delete;

  /// Stable task name, e.g. "nav.ekf".
  virtual std::string_view name() const noexcept = 0;
  /// The parameters configure() accepts.
  virtual const ParamSchema& schema() const noexcept = 0;
  virtual TaskTiming timing() const noexcept { return {}; }

  /// Validates `params` against schema() plus the task's own cross-checks and, if there are
  /// no diagnostics, applies them (missing ones take their defaults) and becomes Configured.
  /// Returns every problem found; refused ("task.running") while Running. May allocate.
  math::Diagnostics configure(const ParamSet& params);

  /// Configured → Running: resets the task's dynamic state. False (and no change) if the task
  /// is not Configured. Raises Started.
  bool start(math::Time now) noexcept;

  /// Running → Configured. No effect otherwise. Raises Stopped.
  void stop(math::Time now) noexcept;

  /// One period of work. `dt` is the time since the previous update (zero on the first).
  /// Does nothing unless Running. noexcept, allocation-free.
  void update(math::Time now, math::Duration dt) noexcept;

  TaskState state() const noexcept { return state_; }
  bool running() const noexcept { return state_ == TaskState::Running; }
  const TaskHealth& health() const noexcept { return health_; }

  /// Takes the oldest pending event; false if none. Events beyond kEventCapacity between
  /// two drains are dropped and counted.
  bool poll_event(TaskEvent& out) noexcept;
  std::uint64_t dropped_events() const noexcept { return dropped_events_; }

  /// The task's dynamic state, to restore in a later process (a checkpoint of a run with real
  /// drivers): version 0 and no values for a stateless task, or one not Running. Allocates
  /// (checkpoint time, not the real-time path).
  [[nodiscard]] TaskSnapshot snapshot() const;
  /// Continues from `s` (a snapshot() of a task of the same kind and configuration): only
  /// while Running, typically right after start(). Checks the version, the number of values
  /// and their ranges before changing anything: on any result but Ok the task is unchanged
  /// (it goes on from its fresh start). A stateless task accepts only version 0 with no
  /// values. noexcept, allocation-free.
  RestoreResult restore(const TaskSnapshot& s) noexcept;

 protected:
  SystemTask() = default;

  /// Queues an event for the scheduler (noexcept, allocation-free).
  void raise(TaskEventKind kind, math::Time time, std::string_view code = {}) noexcept;
  /// Changes health; raises Degraded/Recovered/Fault/FaultCleared on transitions.
  void set_health(HealthLevel level, std::string_view reason, math::Time now) noexcept;

 private:
  /// Task-specific checks on already schema-valid, defaulted params; return diagnostics.
  virtual math::Diagnostics do_validate(const ParamSet& /*resolved*/) const { return {}; }
  /// Applies validated, defaulted params (may allocate; called outside the real-time path).
  virtual void do_configure(const ParamSet& resolved) = 0;
  virtual void do_start(math::Time now) noexcept = 0;
  virtual void do_stop(math::Time /*now*/) noexcept {}
  virtual void do_update(math::Time now, math::Duration dt) noexcept = 0;
  /// The state layout's version; 0 (the default): the task has no state worth restoring.
  /// Change it whenever the hooks below read or write other values.
  virtual std::uint32_t do_state_version() const noexcept { return 0; }
  virtual void do_snapshot(StateWriter& /*out*/) const {}
  /// Reads every value (StateReader: into locals first), returns in.result() and assigns only
  /// when that is Ok.
  virtual RestoreResult do_restore(StateReader& in) noexcept { return in.result(); }

  TaskState state_ = TaskState::Unconfigured;
  TaskHealth health_{};
  math::StaticRing<TaskEvent, kEventCapacity> events_;
  std::uint64_t dropped_events_ = 0;
};

}  // namespace gannet::tasks
