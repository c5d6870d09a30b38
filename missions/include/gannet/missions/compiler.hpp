#pragma once
// Compiles a validated plan into one Petri net built from the primitives' templates, and keeps
// the source map from every place and transition back to the step and JSON pointer.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gannet/engine/net.hpp"
#include "gannet/missions/plan.hpp"

namespace gannet::missions {

/// Where a place or transition came from.
struct SourceRef {
  int step = -1;        ///< index into CompiledMission::steps; -1 for mission-level nodes
  std::string pointer;  ///< JSON pointer of the step (or "" for the mission)
  /// Transitions: what it does for its step (template roles, and Begin/End of composites).
  primitives::TransitionRole role = primitives::TransitionRole::None;
};

/// One step as compiled: the net nodes the runtime and the verifier need.
struct CompiledStep {
  std::string id;
  std::string pointer;
  const PlanStep* plan = nullptr;       ///< into the Plan the mission was compiled from
  bool in_abort = false;                ///< part of on_abort
  std::optional<engine::PlaceId> ready;
  std::optional<engine::PlaceId> running;          ///< Tasks lifecycle
  std::vector<engine::TransitionId> starts;        ///< firing one of these starts the step
  std::vector<engine::PlaceId> places;             ///< all places of the step
};

/// The compiled mission: net, source map, steps, and the mission-level places.
struct CompiledMission {
  std::shared_ptr<const Plan> plan;  ///< the plan it was compiled from (steps point into it)
  engine::Net net;
  std::vector<CompiledStep> steps;
  std::vector<SourceRef> place_source;       ///< by PlaceId
  std::vector<SourceRef> transition_source;  ///< by TransitionId
  struct Places {
    engine::PlaceId idle, active, paused, abort_requested, completed, aborted, actuators;
  } places{};
  /// Events the operator and the supervisors raise (labels of the net).
  std::vector<std::string> control_events;
  /// Transitions labelled with control_events (abort, pause, resume, supervisors).
  std::vector<engine::TransitionId> control_transitions;
  /// Signal name -> its place.
  std::vector<std::pair<std::string, engine::PlaceId>> signals;

  [[nodiscard]] const CompiledStep* step_by_id(const std::string& id) const;
};

/// Operator and supervisor events of every compiled mission.
inline constexpr const char* kEventStart = "start";
inline constexpr const char* kEventAbort = "abort";
inline constexpr const char* kEventPause = "pause";
inline constexpr const char* kEventResume = "resume";
/// Safety supervisors: each preempts the mission and hands over to on_abort. The *.fault
/// events are the runtime's task faults (navigation filters, controllers, actuator drivers).
inline constexpr const char* kSupervisorEvents[] = {"geofence.breach", "mission.time_exceeded", "link.lost",
                                                    "battery.low",     "navigation.fault",      "control.fault",
                                                    "actuators.fault", "navigation.degraded"};

/// True when step `step`'s `done` ends the mission: no path of the net from the places its
/// Finish transitions mark leads to the Start of a motion step (what follows is the mission's
/// end, `mission.completed`, or the end of on_abort, `mission.aborted`, with at most
/// non-motion steps between, such as a signal). Conservative: the net's arcs are followed
/// whatever else a transition needs, so the last step of a repeat's body is not terminal (it
/// may iterate), and a step that is not a primitive (or never finishes) is not. Load time
/// (allocates).
[[nodiscard]] bool step_ends_mission(const CompiledMission& mission, std::size_t step);

/// Compiles a plan that parsed without errors (callers check first; a plan without steps
/// throws std::invalid_argument). The result shares ownership of the plan.
[[nodiscard]] CompiledMission compile_plan(std::shared_ptr<const Plan> plan);

}  // namespace gannet::missions
