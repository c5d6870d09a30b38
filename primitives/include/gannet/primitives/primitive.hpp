#pragma once
// Vehicle primitives (REFERENCE.md §1): parameterised elementary vehicle operations — go to a
// point, hold a heading, follow a path, survey a grid, keep station, dock, intercept, wait,
// raise or wait for a signal. Each kind declares (1) the parameter schema the plan validator
// and the UI use, and (2) the Petri-net template the plan compiler instantiates per step.
// The compiler knows primitives only through this registry: adding one touches this folder.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/engine/net.hpp"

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

  [[nodiscard]] const PrimitiveParam* find_param(std::string_view n) const noexcept;
  /// The template net (see Lifecycle). Built on demand; ids are local ("ready", "start", ...).
  [[nodiscard]] engine::Net make_template() const;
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
