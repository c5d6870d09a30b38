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

#include <string>
#include <vector>

#include "gannet/engine/net.hpp"
#include "gannet/missions/plan.hpp"

namespace gannet::missions {

struct Skeleton {
  engine::Net net;
  engine::PlaceId completed = 0;
  /// Per wait_signal step: the place that holds the token while it waits.
  std::vector<std::pair<const PlanStep*, engine::PlaceId>> waits;
  /// Per primitive step: the skeleton place whose marking means "the run containing it is
  /// underway or next" (a step is reachable iff its place is).
  std::vector<std::pair<const PlanStep*, engine::PlaceId>> positions;
};

/// Builds the skeleton of the main mission (`plan.steps`).
[[nodiscard]] Skeleton build_skeleton(const Plan& plan);

}  // namespace gannet::missions
