#include "gannet/engine/analyser.hpp"

#include <gtest/gtest.h>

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
  EXPECT_TRUE(r.one_safe);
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
    if (overflow || !r.complete) {
      EXPECT_TRUE(overflow || r.bounded == false) << "seed " << seed;
      continue;
    }
    EXPECT_EQ(r.states, seen.size()) << "seed " << seed;
    EXPECT_EQ(r.edges, edges) << "seed " << seed;
  }
}

}  // namespace
}  // namespace gannet::engine
