#pragma once
// Explicit-state analysis of a Net: reachability graph, deadlocks, bounds, liveness,
// "always eventually" queries, with a memory bound.

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gannet/engine/invariants.hpp"
#include "gannet/engine/net.hpp"

namespace gannet::engine {

/// A predicate over a marking (one token count per place).
using MarkingPredicate = std::function<bool(std::span<const Tokens>)>;

/// "From every reachable marking satisfying `from`, some marking satisfying `to` is
/// reachable" (CTL: AG(from -> EF to)). An empty `from` means every marking.
struct ReachQuery {
  std::string name;
  MarkingPredicate from;
  MarkingPredicate to;
};

struct ReachQueryResult {
  std::string name;
  std::optional<bool> holds;          ///< nullopt when the exploration was incomplete
  std::uint64_t violations = 0;       ///< reachable `from` markings that cannot reach `to`
  std::vector<TransitionId> trace;    ///< shortest firing sequence to one violation
};

struct AnalysisOptions {
  /// Stop exploring after this many states and report complete = false.
  std::uint64_t max_states = 50'000'000;
  /// Keep the reachability graph (successor lists): needed for liveness and queries.
  /// Costs 4 bytes per edge + 8 per state.
  bool liveness = true;
  /// Markings that count as proper ends (e.g. mission completed or aborted): deadlocks in
  /// them are reported separately from the others.
  MarkingPredicate is_final;
  std::vector<ReachQuery> queries;
  /// Liveness and queries first try this many cheap backward sweeps over the graph and fall
  /// back to strongly connected components if they do not converge (0: components only).
  int closure_sweeps = 12;
  /// Bound on intermediate rows of the invariant computation.
  std::size_t invariant_rows = 20000;
  /// Compute P-invariants (reported in AnalysisResult::invariants, and used for the packed
  /// marking widths). The Farkas computation can cost far more than the exploration on large
  /// nets whose structure the caller already knows (a compiled plan); without it, fields start
  /// at `initial_width_bits` and widen on demand, and `invariants` is left empty and marked
  /// incomplete.
  bool compute_invariants = true;
  /// Starting width of a packed field where no invariant bounds the place.
  std::uint32_t initial_width_bits = 8;
  /// Look for a new marking that strictly covers a BFS ancestor and whose growth provably
  /// repeats (see analyse()), proving the net unbounded. Costs a walk up the BFS tree per new
  /// state; skipped where the P-invariants already bound every place.
  bool detect_unbounded = true;
  /// Partial-order reduction for the deadlock question: from each marking fire only the
  /// enabled transitions of a stubborn set (see analyse()). Every reachable dead marking is
  /// still found, with its count, but the graph is smaller and every other verdict becomes
  /// unknown. Applied only to nets without priorities (AnalysisResult::reduced says whether it
  /// was); `liveness` and `queries` are then ignored.
  bool reduce_deadlocks = false;
  /// Keep the graph (also a reduced one) to decide AnalysisResult::acyclic.
  bool decide_acyclic = false;
};

/// Everything the analyser found. Counters are 64-bit. Optional booleans are nullopt when the
/// answer is unknown (exploration incomplete, or the property needs the graph).
struct AnalysisResult {
  std::size_t places = 0;
  std::size_t transitions = 0;
  bool complete = false;              ///< the whole (reduced, if `reduced`) state space was explored
  /// States and edges are those of the stubborn-set reduced graph: deadlocks are exact, and
  /// every verdict but deadlock freedom is unknown (nullopt) or a lower bound.
  bool reduced = false;
  std::optional<bool> bounded;        ///< false: a reachable marking strictly covers an ancestor
  std::uint64_t states = 0;
  std::uint64_t edges = 0;            ///< (marking, transition) firings: MCC's TRANSITIONS
  std::uint64_t deadlocks = 0;        ///< reachable markings where nothing can fire
  std::uint64_t final_deadlocks = 0;  ///< ... of which satisfy AnalysisOptions::is_final
  std::vector<TransitionId> deadlock_trace;  ///< shortest sequence to a non-final deadlock
  std::vector<TransitionId> unbounded_trace; ///< sequence to a marking covering an ancestor
  Tokens max_tokens_place = 0;
  Tokens max_tokens_marking = 0;
  std::vector<Tokens> place_max;      ///< per place: most tokens seen in a reachable marking
  /// false as soon as a reachable marking with two tokens in a place is seen; true only when
  /// the exploration was complete; nullopt otherwise.
  std::optional<bool> one_safe;
  std::optional<bool> live;
  /// With `decide_acyclic` and a complete exploration: no reachable marking can be reached
  /// again from itself (every run is finite). Exact on a stubborn-set reduced graph too: the
  /// reduction keeps an infinite run from every marking that has one (Valmari's D1 and D2 let
  /// a run's first stubborn transition move to the front, or the key transition go first), and
  /// a reduced graph is a subgraph of the full one.
  std::optional<bool> acyclic;
  std::optional<bool> quasi_live;
  std::vector<TransitionId> dead_transitions;  ///< never fire (meaningful when complete)
  InvariantAnalysis invariants;
  std::vector<ReachQueryResult> queries;
  double seconds = 0;
  std::uint64_t state_bytes = 0;      ///< bytes for stored markings + hash table at the end
  std::uint64_t graph_bytes = 0;      ///< bytes for parents and successor lists
  std::uint32_t marking_bits = 0;     ///< packed marking width

  /// True only when the whole state space was explored and every dead end is final.
  [[nodiscard]] bool deadlock_free() const noexcept { return complete && deadlocks == final_deadlocks; }
  /// The deadlock verdict as far as it is known: false once a non-final dead end was found
  /// (even in an incomplete exploration), true when complete without one, else nullopt.
  [[nodiscard]] std::optional<bool> deadlock_free_verdict() const noexcept {
    if (deadlocks != final_deadlocks) return false;
    if (complete) return true;
    return std::nullopt;
  }
};

/// Explores the reachability graph breadth first (so every trace is a shortest one).
///
/// Semantics are the executor's, with the environment free: a transition may fire when it is
/// enabled by the marking and no enabled *unconditional* transition (no event, no guard) has a
/// higher priority; events and guards are assumed to be able to take any value, and among
/// equal priorities every order is explored (so verdicts hold for any tie-break). For plain
/// P/T nets this is the standard interleaving semantics of the Model Checking Contest.
///
/// Markings are bit-packed with per-place widths taken from the structural bounds of the
/// P-invariants (widened on demand where no invariant bounds a place) and stored in an
/// open-addressing hash set.
///
/// Unboundedness: a new marking M' reached from a BFS ancestor M by the path s with M' >= M
/// and M' != M proves the net unbounded when s provably fires again from M' (and so forever,
/// each time adding M' - M). That holds in plain P/T nets always (monotonicity); with
/// inhibitor arcs and priorities it holds when no transition has an inhibitor arc on a place
/// that grew, and no unconditional transition of higher priority than a transition of s has
/// an input or read arc on one (then every transition that could preempt s, or that s needs
/// enabled, sees exactly what it saw from M). Nets unbounded in a way this misses run into
/// max_states or 2^64 tokens and are reported `bounded: nullopt` or `false`, never `true`.
[[nodiscard]] AnalysisResult analyse(const Net& net, const AnalysisOptions& options = {});

/// With `reduce_deadlocks`, the stubborn sets are built by closure (Valmari's strong stubborn
/// sets): start from one enabled transition; for an enabled transition in the set add every
/// transition it can disable or be disabled by — those taking tokens from a place it needs
/// (input or read arc), adding tokens to a place it is inhibited on, needing a place it takes
/// from, or inhibited on a place it adds to (net changes; a self-loop changes nothing); for a
/// disabled one, pick one reason — an input or read place short of tokens, or an inhibitor
/// place holding too many — and add every transition that could remove it (those adding
/// tokens there, or taking them). Then nothing outside the set can enable a disabled member
/// or disable an enabled one, so every enabled member commutes with every sequence outside
/// the set (D1) and stays enabled along it (D2), and firing only the set's enabled transitions
/// from every marking reaches every reachable dead marking (Valmari 1990; Schmidt's LoLA uses
/// the same closure for P/T nets). Priorities are not handled (a transition outside the set
/// could enable a preempting one), so nets with priorities are explored in full. Of the
/// candidate start transitions the one giving the fewest enabled transitions is kept.

/// Names of the transitions of a trace, for messages ("t1 t7 t3").
[[nodiscard]] std::string format_trace(const Net& net, std::span<const TransitionId> trace);

}  // namespace gannet::engine
