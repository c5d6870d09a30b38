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

namespace gannet::missions {

/// The verdicts of the analyser on the compiled net (docs/plans.md, "Verification").
struct Verification {
  bool ran = false;                 ///< false when the plan had errors (nothing to verify)
  /// "exhaustive": every reachable marking of the compiled net was explored;
  /// "compositional": the net was too large, so the plan's synchronisation skeleton (main
  /// mission and on_abort, docs/plans.md) was explored exhaustively instead.
  std::string method;
  bool complete = false;            ///< the whole state space was explored
  std::uint64_t states = 0;         ///< reachable markings of the compiled net
  bool bounded = false;
  bool one_safe = false;
  bool deadlock_free = false;       ///< no reachable dead end but "completed" and "aborted"
  bool can_always_finish = false;   ///< from every reachable marking, completed or aborted is reachable
  bool abort_always_reachable = false;  ///< from every running marking, aborted is reachable
  bool can_complete = false;        ///< the mission can complete without an abort
  bool single_actuator_owner = false;   ///< P-invariant: actuators + running motion steps = 1
  std::vector<std::string> dead_steps;  ///< steps that can never start
  std::vector<std::string> deadlock_trace;  ///< transitions leading to the first dead end
  double seconds = 0;

  [[nodiscard]] bool passed() const noexcept {
    return ran && complete && bounded && one_safe && deadlock_free && can_always_finish && abort_always_reachable &&
           can_complete && single_actuator_owner && dead_steps.empty();
  }
};

/// Estimated from the plan geometry and the vehicle's speeds.
struct PlanStats {
  std::size_t steps = 0;
  double length_m = 0;
  double duration_s = 0;
  std::size_t survey_lines = 0;
};

struct CheckOptions {
  enum class Method : std::uint8_t { Auto, Exhaustive, Compositional };
  /// Auto: exhaustive up to `exhaustive_states`, compositional beyond.
  Method method = Method::Auto;
  std::uint64_t exhaustive_states = 20'000;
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
