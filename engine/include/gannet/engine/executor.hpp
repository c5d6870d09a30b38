#pragma once
// The real-time executor of a Net: latched events in, transitions fired, host actions out.

#include <cstdint>
#include <span>
#include <vector>

#include "gannet/engine/net.hpp"

namespace gannet::engine {

/// Host callbacks: guards are evaluated and actions run by the application (the runtime binds
/// them to system tasks). Called on the executor's thread, inside step().
class ExecutorHost {
 public:
  virtual ~ExecutorHost() = default;
  /// Evaluates the guard `guard` of transition `t`. Must not throw; a throwing guard counts as
  /// false and is reported to observers as an action failure.
  virtual bool guard(LabelId guard, TransitionId t) = 0;
  /// Runs action `action` of transition `t`, which has just fired. May throw: the executor
  /// catches, reports it and latches the fault event (Executor::Options::fault_event).
  virtual void action(LabelId action, TransitionId t) = 0;
};

/// Receives what the executor does. All hooks are called synchronously inside step()/post()
/// on the executor's thread, so they must be quick and must not call back into the executor.
/// Storage and the web server subscribe through this (the engine never logs or stores).
class ExecutorObserver {
 public:
  virtual ~ExecutorObserver() = default;
  /// Transition `t` fired; `seq` counts firings since construction (starting at 1).
  virtual void on_fired(TransitionId t, std::uint64_t seq) noexcept { (void)t, (void)seq; }
  /// Place `p` changed from `before` to `after` tokens (after on_fired for that firing).
  virtual void on_marking_changed(PlaceId p, Tokens before, Tokens after) noexcept {
    (void)p, (void)before, (void)after;
  }
  /// `event` was latched by post() and not consumed by the end of the step.
  virtual void on_event_dropped(LabelId event) noexcept { (void)event; }
  /// An action threw (what() is copied only for the duration of the call), or a guard threw.
  virtual void on_action_failed(TransitionId t, LabelId label, const char* what) noexcept {
    (void)t, (void)label, (void)what;
  }
  /// The step hit Options::max_firings_per_step: the net can fire without new input.
  virtual void on_livelock(std::uint64_t firings) noexcept { (void)firings; }
};

/// What one step() did.
struct StepResult {
  std::uint64_t firings = 0;  ///< transitions fired in this step
  bool livelock = false;      ///< stopped at the per-step firing bound with transitions still enabled
};

/// Exact, restorable executor state: the marking and the latched (not yet consumed) events.
struct ExecutorSnapshot {
  std::vector<Tokens> marking;
  std::vector<LabelId> latched_events;
  std::uint64_t firings = 0;
  friend bool operator==(const ExecutorSnapshot&, const ExecutorSnapshot&) = default;
};

/// Deterministic executor of a Net (semantics in docs/engine.md).
///
/// - post(e) latches event e (idempotent: posting an already latched event changes nothing).
/// - step() repeatedly fires the first transition in (priority descending, transition index
///   ascending) order that is enabled by the marking, has its event latched (if it has one) and
///   whose guard holds (if it has one), until none remains. Firing a transition with an event
///   consumes that event. Events still latched when the step ends are dropped and reported.
///   Same net + same posts + same guard answers => same firing sequence, always.
/// - A step fires at most Options::max_firings_per_step transitions; reaching that bound with
///   transitions still enabled is a livelock, reported in StepResult and to observers.
///
/// Real-time contract: post() and step() are noexcept and allocate nothing after
/// construction (observers and the host must not allocate either, if that matters to them).
/// Enabling is incremental: after a firing only transitions that read a changed place are
/// re-examined. Not thread-safe: one thread owns an executor.
class Executor {
 public:
  struct Options {
    std::uint64_t max_firings_per_step = 100000;
    /// Event latched when an action throws (kNoLabel: none). Typically the net's "fault".
    LabelId fault_event = kNoLabel;
  };

  explicit Executor(const Net& net, ExecutorHost* host = nullptr);
  Executor(const Net& net, ExecutorHost* host, Options options);

  /// Registers an observer (set-up time; allocates). The observer must outlive the executor.
  void add_observer(ExecutorObserver* observer);

  /// Latches an event. Returns false if no transition of the net listens to it (the event is
  /// then ignored, not latched).
  bool post(LabelId event) noexcept;
  /// Runs the net to quiescence (see class comment).
  StepResult step() noexcept;

  [[nodiscard]] const Net& net() const noexcept { return *net_; }
  [[nodiscard]] std::span<const Tokens> marking() const noexcept { return marking_; }
  [[nodiscard]] Tokens tokens(PlaceId p) const noexcept { return marking_[p]; }
  [[nodiscard]] bool latched(LabelId event) const noexcept {
    return event < latched_.size() && latched_[event] != 0;
  }
  /// Total firings since construction (or as restored).
  [[nodiscard]] std::uint64_t firings() const noexcept { return firings_; }
  /// True if transition t is enabled by the marking and its event (guards not evaluated).
  [[nodiscard]] bool enabled(TransitionId t) const noexcept;

  [[nodiscard]] ExecutorSnapshot snapshot() const;
  /// Restores a snapshot taken from an executor of the same net. Throws std::invalid_argument
  /// (and changes nothing) if it does not fit the net.
  void restore(const ExecutorSnapshot& snapshot);

 private:
  struct Range {
    std::uint32_t begin = 0, end = 0;
  };
  struct CompiledTransition {
    Range inputs, outputs, reads, inhibitors, affected;
    LabelId event = kNoLabel;
    LabelId guard = kNoLabel;
    Range actions;
  };

  bool check_enabled(std::uint32_t rank) const noexcept;
  void recheck(std::uint32_t rank) noexcept;
  void recheck_all() noexcept;
  void fire(std::uint32_t rank) noexcept;
  void unlatch(LabelId event) noexcept;
  // Enabled-set bit operations on ranks (two-level bitset: words + summary of non-empty words).
  void set_bit(std::uint32_t rank) noexcept;
  void clear_bit(std::uint32_t rank) noexcept;
  [[nodiscard]] std::uint32_t find_from(std::uint32_t rank) const noexcept;

  const Net* net_;
  ExecutorHost* host_;
  Options options_;
  std::vector<ExecutorObserver*> observers_;

  std::vector<Tokens> marking_;
  std::vector<CompiledTransition> ct_;       // by rank
  std::vector<TransitionId> rank_to_id_;     // rank -> transition id
  std::vector<std::uint32_t> id_to_rank_;    // transition id -> rank
  std::vector<Arc> arcs_;                    // flat arc storage
  std::vector<std::uint32_t> affected_;      // flat rank lists
  std::vector<LabelId> actions_;             // flat action lists
  std::vector<Range> event_listeners_;       // by label id: ranks listening
  std::vector<std::uint32_t> listeners_;     // flat rank lists
  std::vector<std::uint8_t> latched_;        // by label id
  std::vector<LabelId> latched_list_;        // events posted this step, in posting order
  std::vector<std::uint8_t> listed_;         // by label id: already in latched_list_
  std::vector<std::uint64_t> words_;         // enabled bits by rank
  std::vector<std::uint64_t> summary_;       // bit i: words_[i] != 0
  std::uint64_t firings_ = 0;
};

}  // namespace gannet::engine
