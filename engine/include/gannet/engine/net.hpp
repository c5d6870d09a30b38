#pragma once
// The Petri net model: places, transitions, weighted arcs, read and inhibitor arcs,
// priorities and the host-facing labels (event, guard, actions). Immutable once built;
// build it with NetBuilder.

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace gannet::engine {

using PlaceId = std::uint32_t;
using TransitionId = std::uint32_t;
/// Token counts are 64-bit: PNML allows markings and weights beyond 2^32.
using Tokens = std::uint64_t;
/// Interned label (event, guard or action name) of a net; index into Net::labels().
using LabelId = std::uint32_t;
inline constexpr LabelId kNoLabel = std::numeric_limits<LabelId>::max();

/// One arc end: a place and the weight of the arc.
struct Arc {
  PlaceId place = 0;
  Tokens weight = 1;
  friend bool operator==(const Arc&, const Arc&) = default;
};

/// A place: a stable id (unique in the net), an optional display name, the initial marking.
struct Place {
  std::string id;
  std::string name;
  Tokens initial = 0;
};

/// A transition with its arcs and host labels.
///
/// Enabling (REFERENCE.md §1; docs/engine.md): t is enabled in marking M iff
///   M(p) >= w for every input arc (p, w) and every read arc (p, w), and
///   M(p) <  w for every inhibitor arc (p, w) (an inhibitor of weight 1 tests p empty).
/// Firing removes input weights and adds output weights; read and inhibitor arcs only test.
/// Higher `priority` wins. `event` (if any) must be latched in the executor for t to fire;
/// `guard` (if any) is a host predicate; `actions` are host callbacks run on firing.
/// The analyser treats events and guards as free choices of the environment.
struct Transition {
  std::string id;
  std::string name;
  std::int32_t priority = 0;
  std::vector<Arc> inputs;
  std::vector<Arc> outputs;
  std::vector<Arc> reads;
  std::vector<Arc> inhibitors;
  LabelId event = kNoLabel;
  LabelId guard = kNoLabel;
  std::vector<LabelId> actions;

  /// True when the transition has no event and no guard: whether it fires depends on
  /// the marking alone.
  [[nodiscard]] bool unconditional() const noexcept { return event == kNoLabel && guard == kNoLabel; }
};

/// An immutable place/transition net. Ids are dense indices in insertion order.
class Net {
 public:
  Net() = default;

  [[nodiscard]] std::string_view name() const noexcept { return name_; }
  [[nodiscard]] std::span<const Place> places() const noexcept { return places_; }
  [[nodiscard]] std::span<const Transition> transitions() const noexcept { return transitions_; }
  [[nodiscard]] const Place& place(PlaceId p) const { return places_.at(p); }
  [[nodiscard]] const Transition& transition(TransitionId t) const { return transitions_.at(t); }
  [[nodiscard]] std::size_t place_count() const noexcept { return places_.size(); }
  [[nodiscard]] std::size_t transition_count() const noexcept { return transitions_.size(); }

  /// All interned label names (events, guards, actions share one table).
  [[nodiscard]] std::span<const std::string> labels() const noexcept { return labels_; }
  [[nodiscard]] std::string_view label(LabelId l) const { return labels_.at(l); }
  [[nodiscard]] std::optional<LabelId> find_label(std::string_view name) const;

  [[nodiscard]] std::optional<PlaceId> find_place(std::string_view id) const;
  [[nodiscard]] std::optional<TransitionId> find_transition(std::string_view id) const;

  /// The initial marking, one entry per place.
  [[nodiscard]] std::vector<Tokens> initial_marking() const;

  /// True when the net uses only plain P/T features (no read/inhibitor arcs, priorities,
  /// events or guards): the class the Model Checking Contest nets belong to.
  [[nodiscard]] bool is_plain_pt() const noexcept;

 private:
  friend class NetBuilder;
  std::string name_;
  std::vector<Place> places_;
  std::vector<Transition> transitions_;
  std::vector<std::string> labels_;
  std::unordered_map<std::string, PlaceId> place_index_;
  std::unordered_map<std::string, TransitionId> transition_index_;
  std::unordered_map<std::string, LabelId> label_index_;
};

/// Error thrown by NetBuilder when a net is malformed (duplicate id, unknown place, ...).
/// Building happens at start-up or in offline tools, never on the real-time path.
class NetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds a Net incrementally and composes nets from templates.
///
/// Ids must be unique among all nodes (a place and a transition cannot share one, as in PNML). Subnets are added under a
/// prefix ("step3" + "." + id) with optional place fusion, so a template net can be
/// instantiated many times and glued to places that already exist.
class NetBuilder {
 public:
  explicit NetBuilder(std::string net_name = {});

  PlaceId add_place(std::string id, Tokens initial = 0, std::string name = {});
  TransitionId add_transition(std::string id, std::int32_t priority = 0, std::string name = {});

  /// p -> t, consuming `weight` tokens.
  void add_input(TransitionId t, PlaceId p, Tokens weight = 1);
  /// t -> p, producing `weight` tokens.
  void add_output(TransitionId t, PlaceId p, Tokens weight = 1);
  /// Test arc: t needs M(p) >= weight and leaves it unchanged.
  void add_read(TransitionId t, PlaceId p, Tokens weight = 1);
  /// Inhibitor arc: t needs M(p) < weight.
  void add_inhibitor(TransitionId t, PlaceId p, Tokens weight = 1);

  void set_event(TransitionId t, std::string_view event);
  void set_guard(TransitionId t, std::string_view guard);
  void add_action(TransitionId t, std::string_view action);
  void set_priority(TransitionId t, std::int32_t priority);
  void set_initial(PlaceId p, Tokens tokens);

  /// Interns a label name (event, guard or action).
  LabelId intern(std::string_view label);

  [[nodiscard]] std::optional<PlaceId> find_place(std::string_view id) const;
  [[nodiscard]] std::optional<TransitionId> find_transition(std::string_view id) const;
  [[nodiscard]] std::size_t place_count() const noexcept { return net_.places_.size(); }
  [[nodiscard]] std::size_t transition_count() const noexcept { return net_.transitions_.size(); }

  /// Maps from a subnet's ids to the ids they received in this builder.
  struct SubnetMap {
    std::vector<PlaceId> places;            ///< indexed by the subnet's PlaceId
    std::vector<TransitionId> transitions;  ///< indexed by the subnet's TransitionId
  };

  /// Adds a copy of `sub` with every id prefixed by "prefix." (no dot if prefix is empty).
  /// Places whose sub-id appears in `fuse` are not copied but merged into the given existing
  /// place (place fusion); their initial markings add up. Labels are re-interned by name.
  SubnetMap add_subnet(const Net& sub, std::string_view prefix,
                       const std::unordered_map<std::string, PlaceId>& fuse = {});
  /// Same, renaming every label (event, guard, action) of the subnet through `rename_label`
  /// (e.g. the template's event "done" becomes "step3.done").
  SubnetMap add_subnet(const Net& sub, std::string_view prefix, const std::unordered_map<std::string, PlaceId>& fuse,
                       const std::function<std::string(std::string_view)>& rename_label);

  /// Finishes the net. Arcs to the same place of the same kind on one transition are merged
  /// (weights summed). The builder is left empty.
  [[nodiscard]] Net build();

 private:
  Transition& tr(TransitionId t);
  void check_place(PlaceId p) const;
  Net net_;
};

}  // namespace gannet::engine
