#include "gannet/engine/analyser.hpp"

#include <gtest/gtest.h>

#include <random>

#include "test_nets.hpp"

namespace gannet::engine {
namespace {

using testing::chain;

TEST(Analyser, ChainHasOneStatePerPositionAndEndsInADeadlock) {
  const Net net = chain(4);
  const AnalysisResult r = analyse(net);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.bounded, std::optional<bool>(true));
  EXPECT_EQ(r.states, 5u);
  EXPECT_EQ(r.edges, 4u);
  EXPECT_EQ(r.deadlocks, 1u);
  EXPECT_EQ(format_trace(net, r.deadlock_trace), "t0 t1 t2 t3");
  EXPECT_EQ(r.one_safe, true);
  EXPECT_EQ(r.live, std::optional<bool>(false));
  EXPECT_EQ(r.quasi_live, std::optional<bool>(true));
  EXPECT_FALSE(r.deadlock_free());
}

TEST(Analyser, RingIsLiveAndDeadlockFree) {
  const AnalysisResult r = analyse(chain(6, /*ring=*/true));
  EXPECT_EQ(r.states, 6u);
  EXPECT_EQ(r.deadlocks, 0u);
  EXPECT_EQ(r.live, std::optional<bool>(true));
  EXPECT_TRUE(r.deadlock_free());
}

// Two processes, each needing both resources, taking them in opposite orders.
Net crossed_locks() {
  NetBuilder b("crossed");
  const PlaceId r1 = b.add_place("r1", 1), r2 = b.add_place("r2", 1);
  const PlaceId a0 = b.add_place("a0", 1), a1 = b.add_place("a1"), a2 = b.add_place("a2");
  const PlaceId b0 = b.add_place("b0", 1), b1 = b.add_place("b1"), b2 = b.add_place("b2");
  auto t = [&](const char* id, std::vector<PlaceId> in, std::vector<PlaceId> out) {
    const TransitionId x = b.add_transition(id);
    for (PlaceId p : in) b.add_input(x, p);
    for (PlaceId p : out) b.add_output(x, p);
  };
  t("a_take1", {a0, r1}, {a1});
  t("a_take2", {a1, r2}, {a2});
  t("a_release", {a2}, {a0, r1, r2});
  t("b_take2", {b0, r2}, {b1});
  t("b_take1", {b1, r1}, {b2});
  t("b_release", {b2}, {b0, r1, r2});
  return b.build();
}

TEST(Analyser, FindsTheDeadlockOfCrossedLocksWithAShortestTrace) {
  const Net net = crossed_locks();
  const AnalysisResult r = analyse(net);
  EXPECT_EQ(r.deadlocks, 1u);
  EXPECT_EQ(r.deadlock_trace.size(), 2u);
  EXPECT_EQ(format_trace(net, r.deadlock_trace), "a_take1 b_take2");
  EXPECT_EQ(r.live, std::optional<bool>(false));
  // P-invariants: each process has one token; each lock is free or held.
  EXPECT_TRUE(r.invariants.covers_all());
  EXPECT_EQ(r.max_tokens_place, 1u);
}

TEST(Analyser, DetectsUnboundedNetAndStopsWithACoveringTrace) {
  NetBuilder b("pump");
  const PlaceId on = b.add_place("on", 1), water = b.add_place("water");
  const TransitionId pump = b.add_transition("pump");
  b.add_input(pump, on);
  b.add_output(pump, on);
  b.add_output(pump, water);
  const Net net = b.build();
  const AnalysisResult r = analyse(net);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.bounded, std::optional<bool>(false));
  EXPECT_EQ(format_trace(net, r.unbounded_trace), "pump");
  EXPECT_FALSE(r.invariants.bounds[water].has_value());
  EXPECT_EQ(r.live, std::nullopt);
}

TEST(Analyser, MaxStatesBoundReportsIncompleteInsteadOfFailing) {
  AnalysisOptions options;
  options.max_states = 10;
  const AnalysisResult r = analyse(chain(100), options);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.states, 10u);
  EXPECT_EQ(r.bounded, std::nullopt);
  EXPECT_EQ(r.live, std::nullopt);
  EXPECT_EQ(r.quasi_live, std::nullopt);
}

TEST(Analyser, WidensPackedFieldsForPlacesWithoutStructuralBound) {
  // `count` is on no invariant (only produced) and stops at 300 by an inhibitor arc: its
  // field starts at 8 bits and must widen to hold 300.
  NetBuilder b("counter");
  const PlaceId count = b.add_place("count");
  const TransitionId tick = b.add_transition("tick");
  b.add_output(tick, count);
  b.add_inhibitor(tick, count, 300);
  const Net net = b.build();
  const AnalysisResult r = analyse(net);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.states, 301u);
  EXPECT_EQ(r.max_tokens_place, 300u);
  EXPECT_EQ(r.deadlocks, 1u);
  EXPECT_GE(r.marking_bits, 9u);
}

TEST(Analyser, HandlesTokenCountsBeyond32Bits) {
  NetBuilder b("big");
  const Tokens big = Tokens{1} << 40;
  const PlaceId src = b.add_place("src", big), dst = b.add_place("dst");
  const TransitionId all = b.add_transition("all");
  b.add_input(all, src, big);
  b.add_output(all, dst, big);
  const AnalysisResult r = analyse(b.build());
  EXPECT_EQ(r.states, 2u);
  EXPECT_EQ(r.max_tokens_place, big);
  EXPECT_EQ(r.max_tokens_marking, big);
}

TEST(Analyser, UnconditionalHigherPriorityTransitionPreemptsLowerOnes) {
  NetBuilder b("prio");
  const PlaceId p = b.add_place("p", 1), hi = b.add_place("hi"), lo = b.add_place("lo");
  const TransitionId th = b.add_transition("high", 5);
  b.add_input(th, p);
  b.add_output(th, hi);
  const TransitionId tl = b.add_transition("low", 0);
  b.add_input(tl, p);
  b.add_output(tl, lo);
  const Net net = b.build();
  const AnalysisResult r = analyse(net);
  EXPECT_EQ(r.states, 2u);  // only `high` can fire
  EXPECT_EQ(r.dead_transitions, std::vector<TransitionId>{tl});
  EXPECT_EQ(r.quasi_live, std::optional<bool>(false));
}

TEST(Analyser, EventLabelledHighPriorityTransitionDoesNotPreempt) {
  // Whether `abort` fires depends on the environment, so `low` may fire too.
  NetBuilder b("event-prio");
  const PlaceId p = b.add_place("p", 1), hi = b.add_place("hi"), lo = b.add_place("lo");
  const TransitionId th = b.add_transition("abort", 5);
  b.add_input(th, p);
  b.add_output(th, hi);
  b.set_event(th, "abort");
  const TransitionId tl = b.add_transition("low", 0);
  b.add_input(tl, p);
  b.add_output(tl, lo);
  const AnalysisResult r = analyse(b.build());
  EXPECT_EQ(r.states, 3u);
  EXPECT_TRUE(r.dead_transitions.empty());
}

TEST(Analyser, ReadAndInhibitorArcsRestrictTheStateSpace) {
  NetBuilder b("gate");
  const PlaceId gate = b.add_place("gate_open"), src = b.add_place("src", 2), dst = b.add_place("dst");
  const TransitionId pass = b.add_transition("pass");
  b.add_read(pass, gate);
  b.add_input(pass, src);
  b.add_output(pass, dst);
  const TransitionId open = b.add_transition("open");
  b.add_inhibitor(open, gate, 1);
  b.add_output(open, gate);
  const AnalysisResult r = analyse(b.build());
  // gate closed: {src2}; open: {gate, src2} -> {gate, src1, dst1} -> {gate, dst2}.
  EXPECT_EQ(r.states, 4u);
  EXPECT_EQ(r.edges, 3u);
  EXPECT_EQ(r.deadlocks, 1u);
}

TEST(Analyser, SeparatesFinalMarkingsFromRealDeadlocks) {
  const Net net = chain(3);
  const PlaceId end = *net.find_place("p3");
  AnalysisOptions options;
  options.is_final = [end](std::span<const Tokens> m) { return m[end] > 0; };
  const AnalysisResult r = analyse(net, options);
  EXPECT_EQ(r.deadlocks, 1u);
  EXPECT_EQ(r.final_deadlocks, 1u);
  EXPECT_TRUE(r.deadlock_free());
  EXPECT_TRUE(r.deadlock_trace.empty());
}

TEST(Analyser, AlwaysEventuallyQueryFindsTrapsWithTrace) {
  // From `start` the vehicle either finishes or drifts into `lost`, which never finishes.
  NetBuilder b("trap");
  const PlaceId start = b.add_place("start", 1), done = b.add_place("done"), lost = b.add_place("lost");
  const PlaceId spin = b.add_place("spin");
  const TransitionId finish = b.add_transition("finish");
  b.add_input(finish, start);
  b.add_output(finish, done);
  const TransitionId drift = b.add_transition("drift");
  b.add_input(drift, start);
  b.add_output(drift, lost);
  const TransitionId loop1 = b.add_transition("loop1");
  b.add_input(loop1, lost);
  b.add_output(loop1, spin);
  const TransitionId loop2 = b.add_transition("loop2");
  b.add_input(loop2, spin);
  b.add_output(loop2, lost);
  const Net net = b.build();
  AnalysisOptions options;
  options.queries.push_back({"can_finish", {}, [done](std::span<const Tokens> m) { return m[done] > 0; }});
  options.queries.push_back({"from_start", [start](std::span<const Tokens> m) { return m[start] > 0; },
                             [start](std::span<const Tokens> m) { return m[start] > 0; }});
  const AnalysisResult r = analyse(net, options);
  ASSERT_EQ(r.queries.size(), 2u);
  EXPECT_EQ(r.queries[0].holds, std::optional<bool>(false));
  EXPECT_EQ(r.queries[0].violations, 2u);  // lost and spin
  EXPECT_EQ(format_trace(net, r.queries[0].trace), "drift");
  EXPECT_EQ(r.queries[1].holds, std::optional<bool>(true));
  EXPECT_EQ(r.live, std::optional<bool>(false));
}

TEST(Analyser, SweepsAndComponentsGiveTheSameVerdicts) {
  // Liveness and queries via the fast backward sweeps and via strongly connected components
  // must agree, on nets with and without traps.
  for (std::uint32_t seed = 1; seed <= 150; ++seed) {
    const Net net = testing::random_net(seed, 5, 6);
    AnalysisOptions fast, exact;
    fast.max_states = exact.max_states = 3000;
    exact.closure_sweeps = 0;
    for (AnalysisOptions* o : {&fast, &exact}) {
      o->queries.push_back({"p0_marked", {}, [](std::span<const Tokens> m) { return m[0] > 0; }});
      o->queries.push_back({"p1_empty", [](std::span<const Tokens> m) { return m[2] > 0; },
                            [](std::span<const Tokens> m) { return m[1] == 0; }});
    }
    const AnalysisResult a = analyse(net, fast), b = analyse(net, exact);
    ASSERT_EQ(a.complete, b.complete);
    EXPECT_EQ(a.live, b.live) << "seed " << seed;
    for (std::size_t q = 0; q < 2; ++q) {
      EXPECT_EQ(a.queries[q].holds, b.queries[q].holds) << "seed " << seed;
      EXPECT_EQ(a.queries[q].violations, b.queries[q].violations) << "seed " << seed;
      EXPECT_EQ(a.queries[q].trace, b.queries[q].trace) << "seed " << seed;
    }
  }
}

TEST(Analyser, QueriesAreUnknownWithoutTheGraph) {
  AnalysisOptions options;
  options.liveness = false;
  options.queries.push_back({"any", {}, [](std::span<const Tokens>) { return true; }});
  const AnalysisResult r = analyse(chain(3), options);
  EXPECT_EQ(r.queries[0].holds, std::nullopt);
  EXPECT_EQ(r.live, std::nullopt);
  EXPECT_EQ(r.states, 4u);
}

TEST(Analyser, AgreesWithBruteForceOnRandomNets) {
  // Independent check of the packed, batched explorer: a plain std::set BFS.
  for (std::uint32_t seed = 1; seed <= 150; ++seed) {
    const Net net = testing::random_net(seed, 5, 6);
    AnalysisOptions options;
    options.max_states = 5000;
    const AnalysisResult r = analyse(net, options);
    std::set<std::vector<Tokens>> seen{net.initial_marking()};
    std::vector<std::vector<Tokens>> queue{net.initial_marking()};
    std::uint64_t edges = 0;
    bool overflow = false;
    for (std::size_t i = 0; i < queue.size() && !overflow; ++i) {
      const auto m = queue[i];
      std::int32_t bar = std::numeric_limits<std::int32_t>::min();
      for (const Transition& t : net.transitions())
        if (testing::enabled_by_definition(t, m)) bar = std::max(bar, t.priority);
      for (const Transition& t : net.transitions()) {
        if (!testing::enabled_by_definition(t, m) || t.priority < bar) continue;
        auto next = m;
        for (const Arc& a : t.inputs) next[a.place] -= a.weight;
        for (const Arc& a : t.outputs) next[a.place] += a.weight;
        ++edges;
        if (seen.insert(next).second) queue.push_back(next);
        if (seen.size() > 5000) overflow = true;
      }
    }
    if (overflow) {
      // More than 5000 states: the analyser stopped too, and never claims "bounded".
      EXPECT_FALSE(r.complete) << "seed " << seed;
      EXPECT_NE(r.bounded, std::optional<bool>(true)) << "seed " << seed;
      continue;
    }
    // Finite state space: no false "unbounded" from the covering check.
    ASSERT_TRUE(r.complete) << "seed " << seed;
    EXPECT_EQ(r.bounded, std::optional<bool>(true)) << "seed " << seed;
    EXPECT_EQ(r.states, seen.size()) << "seed " << seed;
    EXPECT_EQ(r.edges, edges) << "seed " << seed;
  }
}

// The analyser's firing rule, from scratch: enabled, and no enabled unconditional transition
// of higher priority.
bool firable_by_definition(const Net& net, TransitionId t, const std::vector<Tokens>& m) {
  if (!testing::enabled_by_definition(net.transition(t), m)) return false;
  for (const Transition& u : net.transitions())
    if (u.unconditional() && u.priority > net.transition(t).priority && testing::enabled_by_definition(u, m)) return false;
  return true;
}

TEST(Analyser, UnboundedVerdictsOnNetsWithInhibitorsAndPrioritiesCarryAPumpingWitness) {
  // Whenever the analyser says "unbounded" on a random net with inhibitor arcs and priorities,
  // its trace must contain a segment that fires again and again from where it ends, each time
  // growing the marking: replayed here 20 times with the firing rule evaluated from scratch.
  int unbounded = 0, unknown = 0, bounded = 0;
  for (std::uint32_t seed = 1; seed <= 400; ++seed) {
    const Net net = testing::random_net(seed, 5, 6);
    AnalysisOptions options;
    options.max_states = 3000;
    options.liveness = false;
    const AnalysisResult r = analyse(net, options);
    if (r.bounded == true) {
      ++bounded;
      EXPECT_TRUE(r.complete) << "seed " << seed;
      continue;
    }
    if (r.bounded == std::nullopt) {
      ++unknown;
      EXPECT_FALSE(r.complete) << "seed " << seed;
      continue;
    }
    ++unbounded;
    // Markings along the trace.
    std::vector<std::vector<Tokens>> ms{net.initial_marking()};
    for (TransitionId t : r.unbounded_trace) {
      ASSERT_TRUE(firable_by_definition(net, t, ms.back())) << "seed " << seed;
      auto next = ms.back();
      for (const Arc& a : net.transition(t).inputs) next[a.place] -= a.weight;
      for (const Arc& a : net.transition(t).outputs) next[a.place] += a.weight;
      ms.push_back(next);
    }
    bool pumps = false;
    for (std::size_t a = 0; a + 1 < ms.size() && !pumps; ++a) {
      const auto& from = ms[a];
      const auto& to = ms.back();
      bool ge = true;
      for (std::size_t p = 0; p < from.size(); ++p) ge = ge && to[p] >= from[p];
      if (!ge || to == from) continue;
      std::vector<Tokens> m = to;
      bool ok = true;
      for (int round = 0; round < 20 && ok; ++round) {
        const std::vector<Tokens> before = m;
        for (std::size_t k = a; k < r.unbounded_trace.size() && ok; ++k) {
          const TransitionId t = r.unbounded_trace[k];
          ok = firable_by_definition(net, t, m);
          for (const Arc& arc : net.transition(t).inputs) m[arc.place] -= arc.weight;
          for (const Arc& arc : net.transition(t).outputs) m[arc.place] += arc.weight;
        }
        bool grew = false;
        for (std::size_t p = 0; p < m.size(); ++p) grew = grew || m[p] > before[p];
        ok = ok && grew;
      }
      pumps = ok;
    }
    EXPECT_TRUE(pumps) << "seed " << seed << ": " << format_trace(net, r.unbounded_trace);
  }
  // The sample exercises all three answers.
  EXPECT_GT(unbounded, 20);
  EXPECT_GT(bounded, 20);
  EXPECT_GT(unknown, 0);
}

TEST(Analyser, DetectsUnboundednessPastAnInhibitorArcOnAnotherPlace) {
  NetBuilder b("guarded_pump");
  const PlaceId on = b.add_place("on", 1), water = b.add_place("water"), stop = b.add_place("stop");
  const TransitionId pump = b.add_transition("pump");
  b.add_input(pump, on);
  b.add_output(pump, on);
  b.add_output(pump, water);
  b.add_inhibitor(pump, stop);  // `stop` never fills: the pump runs forever
  const Net net = b.build();
  const AnalysisResult r = analyse(net);
  EXPECT_EQ(r.bounded, std::optional<bool>(false));
  EXPECT_EQ(format_trace(net, r.unbounded_trace), "pump");
}

TEST(Analyser, InhibitorOnTheGrowingPlaceIsNotMistakenForUnboundedness) {
  // tick covers its ancestor each time, but the inhibitor on `count` stops it at 5.
  NetBuilder b("capped");
  const PlaceId count = b.add_place("count");
  const TransitionId tick = b.add_transition("tick");
  b.add_output(tick, count);
  b.add_inhibitor(tick, count, 5);
  const AnalysisResult r = analyse(b.build());
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.bounded, std::optional<bool>(true));
  EXPECT_EQ(r.max_tokens_place, 5u);
}

TEST(Analyser, HigherPriorityConsumerIsNotMistakenForUnboundedness) {
  // `make` (priority 0) puts a token in `p`, which covers the empty start; but `take`
  // (priority 1, unconditional) empties `p` before `make` can fire again.
  NetBuilder b("drained");
  const PlaceId p = b.add_place("p");
  const TransitionId make = b.add_transition("make", 0);
  b.add_output(make, p);
  const TransitionId take = b.add_transition("take", 1);
  b.add_input(take, p);
  const AnalysisResult r = analyse(b.build());
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.bounded, std::optional<bool>(true));
  EXPECT_EQ(r.states, 2u);
}

TEST(Analyser, GrowthThatAnInhibitorMightStopIsReportedUnknownNotBounded) {
  // `water` grows without end, but another transition tests it with an inhibitor arc, so the
  // covering argument does not apply: the verdict must stay unknown at the state bound.
  NetBuilder b("watched_pump");
  const PlaceId on = b.add_place("on", 1), water = b.add_place("water"), dry = b.add_place("dry");
  const TransitionId pump = b.add_transition("pump");
  b.add_input(pump, on);
  b.add_output(pump, on);
  b.add_output(pump, water);
  const TransitionId alarm = b.add_transition("alarm");
  b.add_inhibitor(alarm, water);
  b.add_input(alarm, dry);
  AnalysisOptions options;
  options.max_states = 200;
  const AnalysisResult r = analyse(b.build(), options);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.bounded, std::nullopt);
  EXPECT_EQ(r.states, 200u);
}

TEST(Analyser, IncompleteExplorationLeavesEveryVerdictUnknownUnlessRefuted) {
  AnalysisOptions options;
  options.max_states = 10;
  const AnalysisResult r = analyse(chain(100), options);
  ASSERT_FALSE(r.complete);
  EXPECT_EQ(r.one_safe, std::nullopt);
  EXPECT_EQ(r.deadlock_free_verdict(), std::nullopt);
  EXPECT_FALSE(r.deadlock_free());
  EXPECT_EQ(r.bounded, std::nullopt);
  EXPECT_TRUE(r.dead_transitions.empty());

  // Two tokens seen in a place refute one-safety even in an incomplete exploration; a dead end
  // found refutes deadlock freedom.
  NetBuilder b("two");
  const PlaceId src = b.add_place("src", 2), dst = b.add_place("dst");
  const TransitionId move = b.add_transition("move");
  b.add_input(move, src);
  b.add_output(move, dst);
  for (int i = 0; i < 50; ++i) {
    const PlaceId q = b.add_place("q" + std::to_string(i), 1);
    const TransitionId flip = b.add_transition("flip" + std::to_string(i));
    b.add_input(flip, q);
  }
  options.max_states = 20;
  const AnalysisResult two = analyse(b.build(), options);
  ASSERT_FALSE(two.complete);
  EXPECT_EQ(two.one_safe, std::optional<bool>(false));
}

TEST(Analyser, DeadEndFoundBeforeTheBoundRefutesDeadlockFreedom) {
  // The dead end is the first successor of the start; the u* transitions then open 2^8
  // markings, far beyond the bound of 20.
  AnalysisOptions options;
  options.max_states = 20;
  NetBuilder b("stuck_then_wide");
  const PlaceId a = b.add_place("a", 1), dead = b.add_place("dead");
  const TransitionId t = b.add_transition("to_dead");
  b.add_input(t, a);
  b.add_output(t, dead);
  std::vector<PlaceId> c;
  for (int i = 0; i < 8; ++i) c.push_back(b.add_place("c" + std::to_string(i), 1));
  for (int i = 0; i < 8; ++i) {
    const TransitionId u = b.add_transition("u" + std::to_string(i));
    b.add_input(u, c[static_cast<std::size_t>(i)]);
    b.add_read(u, a);
  }
  // to_dead empties `a`, which every u reads: nothing can fire there.
  const AnalysisResult r = analyse(b.build(), options);
  ASSERT_FALSE(r.complete);
  EXPECT_GE(r.deadlocks, 1u);
  EXPECT_EQ(r.deadlock_free_verdict(), std::optional<bool>(false));
}

// A random plain P/T net (weights, no read or inhibitor arcs, no priorities).
Net plain_random_net(std::uint32_t seed) {
  std::mt19937 rng(seed);
  auto pick = [&](std::uint32_t n) { return static_cast<std::uint32_t>(rng() % n); };
  NetBuilder b("plain" + std::to_string(seed));
  const std::uint32_t places = 5 + pick(3), transitions = 5 + pick(4);
  for (std::uint32_t i = 0; i < places; ++i) b.add_place("p" + std::to_string(i), pick(3));
  for (std::uint32_t i = 0; i < transitions; ++i) {
    const TransitionId t = b.add_transition("t" + std::to_string(i));
    b.add_input(t, pick(places), 1 + pick(2));
    if (pick(2)) b.add_input(t, pick(places), 1);
    b.add_output(t, pick(places), 1 + pick(2));
    if (pick(3) == 0) b.add_output(t, pick(places), 1);
  }
  if (seed % 2 == 0) {
    // A ring that keeps single tokens moving: deadlock only once the tokens are gone.
    for (std::uint32_t i = 0; i < places; ++i) {
      const TransitionId t = b.add_transition("ring" + std::to_string(i));
      b.add_input(t, i);
      b.add_output(t, (i + 1) % places);
    }
  }
  return b.build();
}

TEST(AnalyserReduction, StubbornSetsFindEveryDeadlockOfRandomPlainNets) {
  int compared = 0, smaller = 0, with_deadlocks = 0;
  for (std::uint32_t seed = 1; seed <= 800; ++seed) {
    const Net net = plain_random_net(seed);
    AnalysisOptions full, reduced;
    full.max_states = reduced.max_states = 20'000;
    full.liveness = false;
    reduced.reduce_deadlocks = true;
    const AnalysisResult a = analyse(net, full);
    const AnalysisResult b = analyse(net, reduced);
    ASSERT_TRUE(b.reduced);
    if (!a.complete || !b.complete) continue;
    ++compared;
    EXPECT_EQ(a.deadlocks, b.deadlocks) << "seed " << seed;
    EXPECT_EQ(a.deadlock_free_verdict(), b.deadlock_free_verdict()) << "seed " << seed;
    EXPECT_LE(b.states, a.states) << "seed " << seed;
    smaller += b.states < a.states ? 1 : 0;
    with_deadlocks += a.deadlocks > 0 ? 1 : 0;
    // Only the deadlock verdict carries over from a reduced graph.
    EXPECT_EQ(b.bounded, std::nullopt);
    EXPECT_EQ(b.live, std::nullopt);
    EXPECT_NE(b.one_safe, std::optional<bool>(true));
  }
  EXPECT_GT(compared, 300);
  EXPECT_GT(smaller, 30);
  EXPECT_GT(with_deadlocks, 30);
  EXPECT_LT(with_deadlocks, compared - 30);
}

// A random net with read and inhibitor arcs on top of plain_random_net's arcs.
Net guarded_random_net(std::uint32_t seed) {
  std::mt19937 rng(seed * 7919u + 1);
  auto pick = [&](std::uint32_t n) { return static_cast<std::uint32_t>(rng() % n); };
  const Net plain = plain_random_net(seed);
  NetBuilder b("guarded" + std::to_string(seed));
  for (const Place& p : plain.places()) b.add_place(p.id, p.initial);
  const auto np = static_cast<std::uint32_t>(plain.place_count());
  for (const Transition& tr : plain.transitions()) {
    const TransitionId t = b.add_transition(tr.id);
    for (const Arc& a : tr.inputs) b.add_input(t, a.place, a.weight);
    for (const Arc& a : tr.outputs) b.add_output(t, a.place, a.weight);
    if (pick(3) == 0) b.add_read(t, pick(np), 1 + pick(2));
    if (pick(3) == 0) b.add_inhibitor(t, pick(np), 1 + pick(2));
  }
  return b.build();
}

TEST(AnalyserReduction, StubbornSetsFindEveryDeadlockOfRandomNetsWithReadAndInhibitorArcs) {
  int compared = 0, smaller = 0, with_deadlocks = 0;
  for (std::uint32_t seed = 1; seed <= 800; ++seed) {
    const Net net = guarded_random_net(seed);
    AnalysisOptions full, reduced;
    // Inhibitor arcs make many of these nets unbounded; they are skipped below, cheaply.
    full.max_states = reduced.max_states = 5'000;
    full.detect_unbounded = reduced.detect_unbounded = false;
    full.liveness = false;
    reduced.reduce_deadlocks = true;
    const AnalysisResult a = analyse(net, full);
    const AnalysisResult b = analyse(net, reduced);
    ASSERT_TRUE(b.reduced);
    if (!a.complete || !b.complete) continue;
    ++compared;
    EXPECT_EQ(a.deadlocks, b.deadlocks) << "seed " << seed;
    EXPECT_EQ(a.final_deadlocks, b.final_deadlocks) << "seed " << seed;
    EXPECT_LE(b.states, a.states) << "seed " << seed;
    smaller += b.states < a.states ? 1 : 0;
    with_deadlocks += a.deadlocks > 0 ? 1 : 0;
  }
  // Measured: 404 compared, 170 smaller, 372 with deadlocks (inhibitors stop the rings).
  EXPECT_GT(compared, 300);
  EXPECT_GT(smaller, 100);
  EXPECT_GT(with_deadlocks, 30);
  EXPECT_GT(compared - with_deadlocks, 20);
}

TEST(AnalyserReduction, IndependentChainsExploreLinearlyInsteadOfExponentially) {
  // Eight independent chains of three steps: 4^8 = 65,536 markings, one deadlock at the end.
  NetBuilder b("chains");
  for (int c = 0; c < 8; ++c) {
    PlaceId prev = b.add_place("c" + std::to_string(c) + "_0", 1);
    for (int k = 1; k <= 3; ++k) {
      const PlaceId next = b.add_place("c" + std::to_string(c) + "_" + std::to_string(k));
      const TransitionId t = b.add_transition("c" + std::to_string(c) + "_t" + std::to_string(k));
      b.add_input(t, prev);
      b.add_output(t, next);
      prev = next;
    }
  }
  const Net net = b.build();
  AnalysisOptions full;
  full.liveness = false;
  const AnalysisResult a = analyse(net, full);
  AnalysisOptions reduce;
  reduce.reduce_deadlocks = true;
  const AnalysisResult r = analyse(net, reduce);
  EXPECT_EQ(a.states, 65'536u);
  EXPECT_EQ(a.deadlocks, 1u);
  EXPECT_TRUE(r.reduced);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.deadlocks, 1u);
  EXPECT_EQ(r.states, 25u);  // one chain at a time: 8 x 3 firings + the start
}

TEST(AnalyserReduction, AcyclicityIsTheSameOnTheReducedGraph) {
  int cyclic = 0, acyclic = 0;
  for (std::uint32_t seed = 1; seed <= 400; ++seed) {
    const Net net = seed % 2 ? guarded_random_net(seed) : plain_random_net(seed);
    AnalysisOptions full, reduced;
    full.max_states = reduced.max_states = 5'000;
    full.detect_unbounded = reduced.detect_unbounded = false;
    full.liveness = false;
    full.decide_acyclic = reduced.decide_acyclic = true;
    reduced.reduce_deadlocks = true;
    const AnalysisResult a = analyse(net, full);
    const AnalysisResult b = analyse(net, reduced);
    if (!a.complete || !b.complete) {
      EXPECT_EQ(b.acyclic, std::nullopt);
      continue;
    }
    ASSERT_TRUE(a.acyclic.has_value() && b.acyclic.has_value());
    EXPECT_EQ(*a.acyclic, *b.acyclic) << "seed " << seed;
    (*a.acyclic ? acyclic : cyclic) += 1;
  }
  EXPECT_GT(cyclic, 30);
  EXPECT_GT(acyclic, 30);
}

TEST(AnalyserReduction, IsNotAppliedToNetsWithPriorities) {
  AnalysisOptions reduce;
  reduce.reduce_deadlocks = true;
  reduce.max_states = 1000;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const Net net = testing::random_net(seed);
    bool plain = true;
    for (const Transition& t : net.transitions()) plain = plain && t.priority == net.transition(0).priority;
    EXPECT_EQ(analyse(net, reduce).reduced, plain) << "seed " << seed;
  }
}

}  // namespace
}  // namespace gannet::engine
