#pragma once
// Small nets and a reference interpreter shared by the engine tests.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "gannet/engine/net.hpp"

namespace gannet::engine::testing {

/// A chain p0 -> t0 -> p1 -> ... -> t(n-1) -> pn with one token in p0; closed into a ring when
/// `ring` (then tn-1 outputs to p0).
inline Net chain(std::size_t n, bool ring = false) {
  NetBuilder b("chain");
  std::vector<PlaceId> p;
  for (std::size_t i = 0; i <= n; ++i) {
    if (ring && i == n) break;
    p.push_back(b.add_place("p" + std::to_string(i), i == 0 ? 1 : 0));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const TransitionId t = b.add_transition("t" + std::to_string(i));
    b.add_input(t, p[i]);
    b.add_output(t, ring ? p[(i + 1) % n] : p[i + 1]);
  }
  return b.build();
}

/// A random net with weights, read and inhibitor arcs and priorities; markings stay small.
inline Net random_net(std::uint32_t seed, std::size_t places = 6, std::size_t transitions = 8) {
  std::mt19937 rng(seed);
  auto pick = [&](std::size_t n) { return static_cast<std::uint32_t>(rng() % n); };
  NetBuilder b("random" + std::to_string(seed));
  for (std::size_t i = 0; i < places; ++i) b.add_place("p" + std::to_string(i), pick(3));
  for (std::size_t i = 0; i < transitions; ++i) {
    const TransitionId t = b.add_transition("t" + std::to_string(i), static_cast<std::int32_t>(pick(3)));
    b.add_input(t, pick(places), 1 + pick(2));
    b.add_output(t, pick(places), 1 + pick(2));
    if (pick(3) == 0) b.add_read(t, pick(places), 1);
    if (pick(3) == 0) b.add_inhibitor(t, pick(places), 2 + pick(3));
  }
  return b.build();
}

/// The textbook definition, evaluated from scratch: used to check the incremental executor.
inline bool enabled_by_definition(const Transition& t, const std::vector<Tokens>& m) {
  for (const Arc& a : t.inputs)
    if (m[a.place] < a.weight) return false;
  for (const Arc& a : t.reads)
    if (m[a.place] < a.weight) return false;
  for (const Arc& a : t.inhibitors)
    if (m[a.place] >= a.weight) return false;
  return true;
}

/// Reference step for nets without events or guards: repeatedly fire the enabled transition
/// with the highest priority, lowest index first, at most `bound` times.
inline std::vector<TransitionId> reference_step(const Net& net, std::vector<Tokens>& m, std::size_t bound) {
  std::vector<TransitionId> fired;
  while (fired.size() < bound) {
    std::optional<TransitionId> best;
    for (TransitionId t = 0; t < net.transition_count(); ++t) {
      if (!enabled_by_definition(net.transition(t), m)) continue;
      if (!best || net.transition(t).priority > net.transition(*best).priority) best = t;
    }
    if (!best) break;
    for (const Arc& a : net.transition(*best).inputs) m[a.place] -= a.weight;
    for (const Arc& a : net.transition(*best).outputs) m[a.place] += a.weight;
    fired.push_back(*best);
  }
  return fired;
}

}  // namespace gannet::engine::testing
