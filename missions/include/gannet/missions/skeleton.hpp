#pragma once
// The synchronisation skeleton of a plan: the net that keeps only what can block a mission —
// signals, forks and joins, repeats — and collapses every run of other steps between two such
// points into one place. Used to verify plans whose full net has too many states.
//
// Why this is sound for deadlocks and completion: a primitive step with tasks only waits for
// its own task events and for the actuators, which it holds only while running and gives back
// when it ends (no hold-and-wait, so the actuators alone cannot deadlock); it leaves its run
// either forwards or into the abort path, which is terminal for the plan's own logic. So the
// plan can block only at a wait_signal or a join, and those are kept exactly.

#include <optional>
#include <string>
#include <vector>

#include "gannet/engine/net.hpp"
#include "gannet/missions/compiler.hpp"
#include "gannet/missions/plan.hpp"

namespace gannet::missions {

struct Skeleton {
  engine::Net net;
  engine::PlaceId completed = 0;
  /// on_abort skeletons only: marked when a step's failure ends the abort sequence (the
  /// compiler's `fail_end`: the mission is aborted, other branches are left where they are).
  std::optional<engine::PlaceId> ended_by_failure;
  /// Per wait_signal step: the place that holds the token while it waits.
  std::vector<std::pair<const PlanStep*, engine::PlaceId>> waits;
  /// Per primitive step: the skeleton place whose marking means "the run containing it is
  /// underway or next" (a step is reachable iff its place is).
  std::vector<std::pair<const PlanStep*, engine::PlaceId>> positions;
};

/// Builds the skeleton of the main mission (`plan.steps`).
[[nodiscard]] Skeleton build_skeleton(const Plan& plan);

/// Builds the skeleton of `on_abort` (given as the steps of `plan`). There a failing step
/// (on_fail abort, or retries exhausted) ends the sequence at once, so each such step keeps
/// its own place, with a way on and a way out to `ended_by_failure`; the rest is collapsed as
/// in the main skeleton.
[[nodiscard]] Skeleton build_abort_skeleton(const Plan& plan);

/// One per-plan check of a property of the compiled net that the skeleton argument rests on.
struct ArgumentCheck {
  /// Stable name: `abort_enabled_while_active`, `one_phase_token`, `drain_completes`,
  /// `steps_as_instantiated` (docs/plans.md, "Verification").
  std::string name;
  bool holds = false;
  std::string detail;  ///< on failure: the node of the net that breaks it and how
};

/// Checks, on the compiled net of this plan and in time linear in it, each compiler guarantee
/// the compositional method needs to carry the skeleton's verdicts over to the full net:
/// - `abort_enabled_while_active`: the operator's abort and every supervisor transition need
///   exactly `mission.active` (no read or inhibitor arcs) and produce `abort_requested`; with
///   the environment free they are enabled in every marking that marks `mission.active`.
/// - `one_phase_token`: `idle + active + abort_requested` holds one token at the start and no
///   transition adds to it, so at most one of them is marked (abort is requested once, and the
///   mission is no longer active then).
/// - `drain_completes`: while `abort_requested` is marked, only the drain transitions can
///   fire (every other transition of the top priority needs `mission.active`); each drain
///   removes one token from one main-mission place and adds none but the actuators, so the
///   drain ends; every place outside the global and on_abort places has a drain; then
///   `abort_begin` is the only transition enabled and starts on_abort, whose places are empty
///   until then and whose transitions never feed the main mission.
/// - `steps_as_instantiated`: every primitive step as instantiated takes its entry token and
///   (motion) the actuators in one firing and nothing else (no hold-and-wait: a step waiting
///   for the actuators holds nothing), waits for nothing but its own task events, always
///   hands the actuators back on leaving `running`, and moves exactly one control token per
///   firing (so it is one-safe whenever its entry place is).
[[nodiscard]] std::vector<ArgumentCheck> check_skeleton_argument(const CompiledMission& mission);

/// `failure_exits`, which the reduced method (checker.hpp) needs besides: every transition of
/// the main mission that requests the abort and is not the operator's or a supervisor's is a
/// failure exit — it takes one step's failure token and `mission.active`, tests nothing else,
/// adds only `abort_requested` — and nothing below the drain's priority takes or tests that
/// failure token. So once a failure exit is enabled it stays enabled until it fires or the
/// mission completes, and no run through it reaches a dead end of the running phase.
[[nodiscard]] ArgumentCheck check_failure_exits(const CompiledMission& mission);

}  // namespace gannet::missions
