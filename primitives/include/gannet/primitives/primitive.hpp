#pragma once
// Vehicle primitives (REFERENCE.md §1): parameterised elementary vehicle operations — go to a
// point, hold a heading, follow a path, survey a grid, keep station, dock, intercept, wait,
// raise or wait for a signal. Each kind declares, in one place (CORAL's Vehicle Primitive):
//   (1) the parameter schema the plan validator, the UI and the docs use;
//   (2) the Petri-net template the plan compiler instantiates per step, with every
//       transition's role as a typed value;
//   (3) its composition: the system tasks it starts (tasks/), how step parameters feed their
//       parameter schemas, and the behaviour that turns their events into the step's outcome.
// The compiler and the runtime know primitives only through this registry: adding one
// touches this folder.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/engine/net.hpp"
#include "gannet/tasks/param_schema.hpp"

namespace gannet::primitives {

/// What a plan parameter holds. Plan units (degrees, metres, m/s, seconds) are in the names.
enum class ParamKind : std::uint8_t {
  Number,     ///< JSON number, `unit`, optional [min, max]
  Integer,    ///< JSON integer
  Text,       ///< JSON string
  Choice,     ///< JSON string, one of `choices`
  Point,      ///< {"n": m, "e": m} or {"lat": deg, "lon": deg}
  PointList,  ///< array of points, at least `min_items`
  TargetRef,  ///< name of an entry of the plan's "targets"
  SignalName, ///< a signal name (letters, digits, '_', '-', '.')
  Boolean,    ///< JSON true/false (stored as 1/0 among the step's numbers)
};

/// One parameter of a primitive, as written in a plan step.
struct PrimitiveParam {
  std::string name;
  ParamKind kind = ParamKind::Number;
  std::string unit;                   ///< "m", "m/s", "deg", "s" (plan units); "" if none
  bool required = true;
  std::optional<double> default_number;
  std::optional<std::string> default_text;
  std::optional<double> min;          ///< Number/Integer: inclusive bounds
  std::optional<double> max;
  bool exclusive_min = false;         ///< min is exclusive (e.g. spacing > 0)
  std::vector<std::string> choices;   ///< Choice
  std::size_t min_items = 0;          ///< PointList
  std::string description;
};

/// The net lifecycle a primitive uses. Every template has the interface places `ready`
/// (token: the step may start), `done` and `failed` (its outcomes), and `paused`,
/// `abort_requested` (read/inhibit only) fused by the compiler with the mission's places.
enum class Lifecycle : std::uint8_t {
  /// ready -start-> running; running -[<step>.done]-> done; -[<step>.failed]-> failed;
  /// -[<step>.timeout]-> failed; running is preempted on abort. Started/stopped through the
  /// actions start_step / stop_step, which the runtime binds to the primitive's tasks.
  Tasks,
  /// ready -> done at once, raising the signal named by the step (a place `signal`).
  RaiseSignal,
  /// ready -> done once the signal (place `signal`) is raised.
  WaitSignal,
};

/// What a template transition does for its step: the compiler and the runtime act on these,
/// never on transition ids.
enum class TransitionRole : std::uint8_t {
  None,
  Start,    ///< ready -> running: the step's tasks start (action start_step)
  Finish,   ///< running -> done on `<step>.done`
  Fail,     ///< running -> failed on `<step>.failed`
  Timeout,  ///< running -> failed on `<step>.timeout`
  Preempt,  ///< running stopped by an abort
  Raise,    ///< signal raised (ready -> done at once)
  Pass,     ///< signal waited for (ready -> done)
  Begin,    ///< a composite step (parallel fork, repeat) begins (compiler)
  End,      ///< a composite step ends (parallel join, repeat end) (compiler)
};
/// "start", "finish", ... for messages and docs.
std::string_view role_name(TransitionRole role) noexcept;
/// True for roles that begin a step (Start, Raise, Pass, Begin).
constexpr bool starts_step(TransitionRole r) noexcept {
  return r == TransitionRole::Start || r == TransitionRole::Raise || r == TransitionRole::Pass || r == TransitionRole::Begin;
}

/// A step parameter that feeds a task parameter (composition): `task_param` of the task gets
/// the step's `step_param` times `scale` (e.g. degrees to radians).
struct ParamBinding {
  std::string step_param;
  std::string task_param;
  double scale = 1.0;
};

/// A system task a primitive starts while its step runs.
struct TaskUse {
  std::string task;                   ///< the task's name(), e.g. "guidance.dock"
  const tasks::ParamSchema* schema = nullptr;  ///< its parameter schema (the task's static_schema())
  std::vector<ParamBinding> from_step{};
  /// The primitive's own defaults for the task, over the task's (e.g. a target tracker tuned
  /// for ships rather than for the thesis's torpedo); the vehicle file and the step override them.
  tasks::ParamSet defaults{};
  /// Started only when the step's Choice parameter `when_param` equals `when_value` ("":
  /// always), e.g. follow_path's guidance law.
  std::string when_param{};
  std::string when_value{};
};

class Behaviour;
struct StepArgs;
struct BehaviourSetup;
/// Builds a step's behaviour when the mission is loaded (allocates; never in the loop: the
/// runtime start()s the same behaviour each time the step starts). Null for kinds the net
/// alone carries out (signals).
using BehaviourFactory = std::unique_ptr<Behaviour> (*)(const StepArgs& args, const BehaviourSetup& setup);

/// A registered primitive kind.
struct PrimitiveKind {
  std::string name;          ///< plan "do" value
  std::string description;
  std::vector<PrimitiveParam> params;
  Lifecycle lifecycle = Lifecycle::Tasks;
  /// Owns the actuators while running: its template takes and returns the `actuators` token
  /// (one token in the mission), so at most one motion step runs at a time — a P-invariant
  /// of every compiled mission.
  bool motion = false;

  /// The system tasks it starts (composition), and its behaviour's factory.
  std::vector<TaskUse> tasks;
  BehaviourFactory make_behaviour = nullptr;

  [[nodiscard]] const PrimitiveParam* find_param(std::string_view n) const noexcept;
  [[nodiscard]] const TaskUse* find_task(std::string_view task) const noexcept;
  /// The template net (see Lifecycle). Built on demand; ids are local ("ready", "start", ...).
  [[nodiscard]] engine::Net make_template() const;
  /// The role of each template transition, by its TransitionId in make_template().
  [[nodiscard]] std::vector<TransitionRole> transition_roles() const;
};

/// Action labels the templates use; the runtime binds them to the step's tasks.
inline constexpr std::string_view kActionStart = "start_step";
inline constexpr std::string_view kActionStop = "stop_step";
/// Local event names in templates; the compiler renames them to "<step id>.<event>".
inline constexpr std::string_view kEventDone = "done";
inline constexpr std::string_view kEventFailed = "failed";
inline constexpr std::string_view kEventTimeout = "timeout";
/// Priority of transitions that react to an abort (they preempt everything else).
inline constexpr std::int32_t kAbortPriority = 10;

/// The registry of primitive kinds.
class PrimitiveRegistry {
 public:
  /// The built-in kinds of plan format 1: goto, hold_heading, follow_path, survey_grid,
  /// station_keep, dock, intercept, wait, signal, wait_signal.
  static const PrimitiveRegistry& builtin();

  [[nodiscard]] const PrimitiveKind* find(std::string_view name) const noexcept;
  [[nodiscard]] std::span<const PrimitiveKind> kinds() const noexcept { return kinds_; }
  /// "goto, hold_heading, ..." for messages.
  [[nodiscard]] std::string names() const;

  void add(PrimitiveKind kind);

 private:
  std::vector<PrimitiveKind> kinds_;
};

}  // namespace gannet::primitives
