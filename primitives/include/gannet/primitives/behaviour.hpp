#pragma once
// What a primitive does while its step runs: it owns the system tasks of its composition
// (primitive.hpp, PrimitiveKind::tasks), feeds them the navigation state and the target's
// track, and turns their events into the step's outcome (Done -> `<step>.done`, Failed ->
// `<step>.failed`). Lifecycle in the style of BehaviorTree.CPP's StatefulActionNode: the
// runtime builds each step's behaviour once, when the mission is loaded (every parameter
// parsed, every task configured, all storage reserved), calls start() when the step's Start
// transition fires (again for each retry, repeat or restore), update() at the guidance period
// while the step runs, and stops calling it when Finish/Fail/Timeout/Preempt fires.

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/math/signals.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/param_schema.hpp"
#include "gannet/tasks/system_task.hpp"
#include "gannet/tasks/target_tracker.hpp"
#include "gannet/tasks/turn_rate_curve.hpp"

namespace gannet::primitives {

/// A target some other task already tracks: its position and velocity over the ground (NED)
/// now, and when it was last reported.
struct TargetEstimate {
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  math::Vec2 vel_ned_mps = math::Vec2::Zero();
  math::Time last_report{};
};

/// Where a dock or intercept step's target is sensed from. Never truth. Two kinds:
/// - a sensor (tracked() false): observations the step's own `track.target` filters. The
///   simulated plant scripts a vessel and reports range and bearing with the sensor's noise
///   (REFERENCE.md §3: σr 10 m limited to 10 % of range, σα 1°);
/// - a contact (tracked() true): a vessel of the contact picture (AIS, the API), which
///   `track.contacts` already filters; the step takes its estimate.
/// Called on the control thread; noexcept and allocation-free.
class TargetSource {
 public:
  virtual ~TargetSource() = default;
  /// The next observation due at or before `now`, taken from `own` (the vehicle's estimated
  /// state: the observation's own_pos_ned_m is where the vehicle believes it is). False when
  /// none is due.
  virtual bool observe(math::Time now, const math::NavState& own, tasks::TargetObservation& out) noexcept = 0;
  /// Whether the target comes tracked (estimate()) rather than observed (observe()).
  [[nodiscard]] virtual bool tracked() const noexcept { return false; }
  /// A tracked target's estimate at `now`; false while it has never been reported.
  virtual bool estimate(math::Time now, TargetEstimate& out) noexcept {
    (void)now, (void)out;
    return false;
  }
};

/// One vertex of a step's path: a generated survey path marks its turns and transits, which
/// are flown but not scored as straight lines.
struct PathVertex {
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  bool turn = false;
};

/// A step's arguments, resolved and independent of the plan format: what the plan set (plan
/// units, as in the step's schema: degrees, m/s, s), the path the planner generated for it
/// (survey_grid), each task's parameters (resolved: schema defaults, the vehicle file, the
/// step's bound parameters, the step's own "tasks" overrides) and the target source.
struct StepArgs {
  std::string id;
  std::map<std::string, double, std::less<>> numbers;
  std::map<std::string, std::string, std::less<>> texts;
  std::map<std::string, std::vector<math::Vec2>, std::less<>> points;
  std::vector<PathVertex> generated_path;
  std::map<std::string, tasks::ParamSet, std::less<>> task_params;  ///< by task name
  TargetSource* target = nullptr;

  [[nodiscard]] double number(std::string_view name, double fallback = 0.0) const;
  [[nodiscard]] std::string_view text(std::string_view name) const;
  [[nodiscard]] const tasks::ParamSet& params_of(std::string_view task) const;
};

/// What a behaviour knows of the vehicle, and of its step's place in the mission, when it is
/// built (when the mission is loaded).
struct BehaviourSetup {
  double max_speed_mps = 1.0;             ///< the model's top speed through the water
  double speed_lag_per_s = 0.5;           ///< k of the speed response u' = k (u_d − u)
  /// The turn rate the vehicle can sustain (its yaw damping against the full differential
  /// moment); the turn-rate laws of REFERENCE.md §3 are limited to half of it.
  double max_turn_rate_rps = 0.5;
  /// The heading loop's sustainable turn rate against speed (control.heading's
  /// max_turn_rate_at); unknown when not set.
  tasks::TurnRateCurve turn_rate;
  /// The deceleration, m/s², a path that ends the mission plans to come to rest at its end
  /// with (the path followers' `stop_decel_mps2`); 0: none known (the path runs on at speed).
  double stop_decel_mps2 = 0.0;
  /// The step's `done` ends the mission (missions::step_ends_mission): nothing moves the
  /// vehicle after it, so a path step comes to rest at its end instead of running on into the
  /// hold at cruise speed.
  bool ends_mission = false;
};

/// What a behaviour learns when its step starts: only what is known at run time.
struct BehaviourStart {
  math::Time now{};
  math::NavState nav;                     ///< the estimate at the start (may be invalid)
  math::Vec2 fallback_pos_ned_m = math::Vec2::Zero();  ///< where to start from if nav is invalid
  /// After a restart: the path segment that was being flown (path_segment() of the earlier
  /// process); a path behaviour then flies straight to that segment's end and on.
  std::optional<std::size_t> resume_segment;
  /// Started again after a restore (the step was already running in the earlier process).
  bool resumed = false;
};

/// One guidance period's inputs.
struct BehaviourInput {
  math::Time now{};
  double dt_s = 0.0;          ///< since the previous update (the guidance period)
  double step_time_s = 0.0;   ///< how long the step has run (frozen while paused)
  const math::NavState* nav = nullptr;
};

/// A step's behaviour, built when the mission is loaded. start() and update() are the
/// real-time path: noexcept, no allocation.
class Behaviour {
 public:
  enum class Status : std::uint8_t { Running, Done, Failed };
  virtual ~Behaviour() = default;
  Behaviour(const Behaviour&) = delete;
  Behaviour& operator=(const Behaviour&) = delete;

  /// The step starts (or starts again: a retry, a repeat, a restore): forget any earlier run,
  /// fill in what is known only now (where the vehicle is). Its tasks start at the first update.
  virtual void start(const BehaviourStart& s) noexcept { (void)s; }
  /// One guidance period: fills `out` (motion behaviours) and says whether the step is over.
  virtual Status update(const BehaviourInput& in, tasks::GuidanceCommand& out) noexcept = 0;
  /// Moves the vehicle (holds the actuators token).
  [[nodiscard]] virtual bool motion() const noexcept { return true; }
  /// Why it failed: a static code such as "path.empty" ("" while not failed).
  [[nodiscard]] virtual std::string_view failure() const noexcept { return {}; }
  /// The system tasks it runs, for health and timing.
  [[nodiscard]] virtual std::span<tasks::SystemTask* const> tasks() const noexcept { return {}; }

  // What observers read (scoring, live status); none of these steer.
  /// Signed cross-track error of `pos` from the straight leg being flown (+ to starboard);
  /// nullopt where not scored (turns, transits, not a path).
  [[nodiscard]] virtual std::optional<double> cross_track_at(const math::Vec2& pos) const noexcept {
    (void)pos;
    return std::nullopt;
  }
  [[nodiscard]] virtual double progress() const noexcept { return 0.0; }  ///< 0..1 of the step's path
  [[nodiscard]] virtual std::optional<std::size_t> path_segment() const noexcept { return std::nullopt; }
  /// Dock: the docking guidance's stage (1..4); 0 when not docking.
  [[nodiscard]] virtual int dock_stage() const noexcept { return 0; }
  /// The path still to fly, from the vehicle's projection on the leg being flown, over at most
  /// `distance_m`: writes at most out.size() points, returns how many (0: not a path step).
  /// What collision avoidance tests (the path ahead, not the heading ray).
  [[nodiscard]] virtual std::size_t path_ahead(double distance_m, std::span<math::Vec2> out) const noexcept {
    (void)distance_m, (void)out;
    return 0;
  }

 protected:
  Behaviour() = default;
};

/// The parameters of `use`'s task for a step: the schema's defaults, then `vehicle` (the
/// vehicle file's values for this task), then the step's bound parameters, then `overrides`
/// (the step's "tasks" entry). Validates against the schema: every problem is returned, with
/// pointers relative to the params object. Allocates (plan check and mission load only).
math::Diagnostics resolve_task_params(const struct TaskUse& use, const StepArgs& step, const tasks::ParamSet& vehicle,
                                      const tasks::ParamSet& overrides, tasks::ParamSet& out);

}  // namespace gannet::primitives
