#pragma once
// `gannet plan check`: parse, validate, expand, compile and verify a plan, reporting every
// problem in plan terms.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gannet/missions/compiler.hpp"
#include "gannet/missions/plan.hpp"
#include "gannet/missions/skeleton.hpp"

namespace gannet::missions {

/// The verdicts of the analyser on the compiled net (docs/plans.md, "Verification").
///
/// Each verdict is std::nullopt when it is unknown: the exploration that decides it stopped at
/// its state budget before settling it. A verdict already refuted by what was explored (a
/// deadlock found, a place seen with two tokens) is false even then. A plan passes only when
/// every verdict is known and true.
struct Verification {
  bool ran = false;                 ///< false when the plan had errors (nothing to verify)
  /// "exhaustive": every reachable marking of the compiled net was explored;
  /// "compositional": the net was too large, so the plan's synchronisation skeleton (main
  /// mission and on_abort, docs/plans.md) was explored exhaustively instead, and `checks`
  /// verified on the compiled net what carries its verdicts over;
  /// "reduced": the compiled net's running phase with stubborn sets and its abort phase in
  /// full, `checks` holding what the split needs.
  std::string method;
  bool complete = false;            ///< every exploration the method needs ran to the end
  std::uint64_t states = 0;         ///< reachable markings explored (all explorations)
  std::optional<bool> bounded;
  std::optional<bool> one_safe;
  std::optional<bool> deadlock_free;       ///< no reachable dead end but "completed" and "aborted"
  std::optional<bool> can_always_finish;   ///< from every reachable marking, completed or aborted is reachable
  std::optional<bool> abort_always_reachable;  ///< from every running marking, aborted is reachable
  std::optional<bool> can_complete;        ///< the mission can complete without an abort
  bool single_actuator_owner = false;   ///< place invariant: actuators + running motion steps = 1
  /// Steps that can never start; nullopt when the exploration was incomplete (a step not yet
  /// reached may still be reachable).
  std::optional<std::vector<std::string>> dead_steps;
  std::vector<std::string> deadlock_trace;  ///< transitions leading to the first dead end
  /// Compositional method: each per-plan check the skeleton argument needs (skeleton.hpp),
  /// plus `on_abort_always_ends` (on the on_abort skeleton: from every marking its end is
  /// reachable). Empty for the exhaustive method, which needs no argument.
  std::vector<ArgumentCheck> checks;
  double seconds = 0;

  [[nodiscard]] bool passed() const noexcept {
    return ran && complete && bounded == true && one_safe == true && deadlock_free == true &&
           can_always_finish == true && abort_always_reachable == true && can_complete == true &&
           single_actuator_owner && dead_steps.has_value() && dead_steps->empty();
  }
};

/// Estimated from the plan geometry and the vehicle's speeds.
struct PlanStats {
  std::size_t steps = 0;
  double length_m = 0;
  double duration_s = 0;
  std::size_t survey_lines = 0;
  /// The energy the plan draws (hotel load and propulsion, math/energy.hpp) and the battery's
  /// capacity; both < 0 when the vehicle has no battery in its file.
  double energy_wh = -1;
  double battery_wh = -1;
};

struct CheckOptions {
  /// Reduced: the compiled net split at the abort, its running phase explored with stubborn
  /// sets and its abort phase in full (docs/plans.md, "The reduced method").
  enum class Method : std::uint8_t { Auto, Exhaustive, Compositional, Reduced };
  /// Auto: exhaustive up to `exhaustive_states` markings and `exhaustive_place_states`
  /// markings x places of work, compositional beyond.
  Method method = Method::Auto;
  std::uint64_t exhaustive_states = 20'000;
  std::uint64_t exhaustive_place_states = 50'000'000;
  /// Bound for any single exploration (exhaustive when forced, or a skeleton).
  std::uint64_t max_states = 2'000'000;
};

struct CheckReport {
  std::shared_ptr<Plan> plan;
  Diagnostics errors;    ///< validation errors and verification failures, each {code, pointer, message}
  Diagnostics warnings;
  std::optional<CompiledMission> mission;  ///< set when the plan was valid
  Verification verification;
  PlanStats stats;

  [[nodiscard]] bool valid() const noexcept { return !invalid_; }
  [[nodiscard]] bool verified() const noexcept { return verification.passed(); }
  /// 0 valid and verified, 2 invalid, 3 verification failed.
  [[nodiscard]] int exit_code() const noexcept { return !valid() ? 2 : verified() ? 0 : 3; }

  bool invalid_ = false;
};

[[nodiscard]] CheckReport check_plan(std::string_view text, std::string_view source, const VehicleLookup& vehicles,
                                     const CheckOptions& options = {});

}  // namespace gannet::missions
