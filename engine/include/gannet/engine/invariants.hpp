#pragma once
// Place invariants (P-semiflows) of a net and the structural place bounds they give.

#include <cstdint>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "gannet/engine/net.hpp"

namespace gannet::engine {

/// A semi-positive place invariant y >= 0 with y^T C = 0 (C the incidence matrix): for every
/// reachable marking M, sum_p y_p M(p) = `value` (= y . M0). Read and inhibitor arcs do not
/// change tokens, so invariants hold for every net this engine supports.
struct PInvariant {
  std::vector<std::pair<PlaceId, std::uint64_t>> weights;  ///< support, sorted by place
  std::uint64_t value = 0;                                 ///< y . M0 (saturates at 2^64-1)
};

/// The result of the Farkas computation.
struct InvariantAnalysis {
  /// Minimal-support generators of the semi-positive invariants (every semi-positive
  /// invariant is a non-negative rational combination of them), when `complete`.
  std::vector<PInvariant> invariants;
  /// Structural bound per place: min over invariants covering p of floor(value / y_p);
  /// nullopt where no invariant covers the place.
  std::vector<std::optional<Tokens>> bounds;
  /// False when the computation hit its row limit or a coefficient overflow: `invariants`
  /// is then a valid but possibly partial set (bounds stay sound).
  bool complete = true;
  /// True when every place is covered by some invariant (the net is structurally bounded).
  [[nodiscard]] bool covers_all() const noexcept;
};

/// Computes minimal semi-positive P-invariants with the Farkas (Fourier–Motzkin) algorithm
/// on sparse rows, eliminating one transition column at a time (cheapest column first).
/// `max_rows` bounds the intermediate row set; beyond it the result is marked incomplete.
[[nodiscard]] InvariantAnalysis compute_p_invariants(const Net& net, std::size_t max_rows = 20000);

/// The outcome of checking one given weight vector y as a place invariant.
struct InvariantCheck {
  bool invariant = false;     ///< y^T C = 0: no transition changes sum_p y_p M(p)
  std::uint64_t value = 0;    ///< y . M0 (saturates at 2^64-1)
  /// The first transition (lowest id) whose firing changes the weighted sum, when not invariant.
  std::optional<TransitionId> violated_by;
};

/// Checks a known vector directly against the incidence matrix: O(places + arcs), no Farkas
/// elimination. Use it when the construction of the net already says which invariant must
/// hold (a compiled plan's actuator token); `compute_p_invariants` finds invariants nobody
/// named. Places not in `weights` have weight 0; a place listed twice has its weights added.
/// Read and inhibitor arcs move no tokens and do not enter the sum.
[[nodiscard]] InvariantCheck check_p_invariant(const Net& net, std::span<const std::pair<PlaceId, std::uint64_t>> weights);

}  // namespace gannet::engine
