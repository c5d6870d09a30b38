#include "gannet/engine/executor.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "test_nets.hpp"

namespace gannet::engine {
namespace {

using testing::chain;

/// Records everything the executor reports.
struct Recorder : ExecutorObserver {
  std::vector<TransitionId> fired;
  std::vector<std::uint64_t> seqs;
  std::vector<std::tuple<PlaceId, Tokens, Tokens>> changes;
  std::vector<LabelId> dropped;
  std::vector<std::string> failures;
  std::uint64_t livelocks = 0;
  void on_fired(TransitionId t, std::uint64_t seq) noexcept override {
    fired.push_back(t);
    seqs.push_back(seq);
  }
  void on_marking_changed(PlaceId p, Tokens before, Tokens after) noexcept override {
    changes.emplace_back(p, before, after);
  }
  void on_event_dropped(LabelId e) noexcept override { dropped.push_back(e); }
  void on_action_failed(TransitionId, LabelId, const char* what) noexcept override { failures.emplace_back(what); }
  void on_livelock(std::uint64_t) noexcept override { ++livelocks; }
};

/// A host whose guards answer from a table and whose actions are logged (and may throw).
struct Host : ExecutorHost {
  std::vector<bool> guard_value;
  std::vector<std::pair<LabelId, TransitionId>> actions;
  LabelId throwing = kNoLabel;
  bool guard(LabelId g, TransitionId) override { return g < guard_value.size() && guard_value[g]; }
  void action(LabelId a, TransitionId t) override {
    actions.emplace_back(a, t);
    if (a == throwing) throw std::runtime_error("thruster driver refused");
  }
};

TEST(Executor, FiresToQuiescenceInOneStep) {
  const Net net = chain(5);
  Executor ex(net);
  Recorder rec;
  ex.add_observer(&rec);
  const StepResult r = ex.step();
  EXPECT_EQ(r.firings, 5u);
  EXPECT_FALSE(r.livelock);
  EXPECT_EQ(rec.fired, (std::vector<TransitionId>{0, 1, 2, 3, 4}));
  EXPECT_EQ(rec.seqs, (std::vector<std::uint64_t>{1, 2, 3, 4, 5}));
  EXPECT_EQ(ex.tokens(*net.find_place("p5")), 1u);
  EXPECT_EQ(ex.step().firings, 0u);
}

TEST(Executor, RespectsArcWeights) {
  NetBuilder b;
  const PlaceId src = b.add_place("src", 5);
  const PlaceId dst = b.add_place("dst");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, src, 2);
  b.add_output(t, dst, 3);
  const Net net = b.build();
  Executor ex(net);
  EXPECT_EQ(ex.step().firings, 2u);  // 5 -> 3 -> 1: a third firing needs 2
  EXPECT_EQ(ex.tokens(src), 1u);
  EXPECT_EQ(ex.tokens(dst), 6u);
}

TEST(Executor, ReadArcTestsWithoutConsuming) {
  NetBuilder b;
  const PlaceId armed = b.add_place("armed", 1);
  const PlaceId work = b.add_place("work", 3);
  const PlaceId done = b.add_place("done");
  const TransitionId t = b.add_transition("t");
  b.add_read(t, armed);
  b.add_input(t, work);
  b.add_output(t, done);
  const Net net = b.build();
  Executor ex(net);
  EXPECT_EQ(ex.step().firings, 3u);
  EXPECT_EQ(ex.tokens(armed), 1u);
  EXPECT_EQ(ex.tokens(done), 3u);
}

TEST(Executor, InhibitorArcBlocksWhileThresholdReached) {
  NetBuilder b;
  const PlaceId src = b.add_place("src", 10);
  const PlaceId buf = b.add_place("buf");
  const TransitionId t = b.add_transition("fill");
  b.add_input(t, src);
  b.add_output(t, buf);
  b.add_inhibitor(t, buf, 3);  // fires only while buf < 3
  const Net net = b.build();
  Executor ex(net);
  EXPECT_EQ(ex.step().firings, 3u);
  EXPECT_EQ(ex.tokens(buf), 3u);
  EXPECT_FALSE(ex.enabled(t));
}

TEST(Executor, HigherPriorityWinsThenLowerIndex) {
  NetBuilder b;
  const PlaceId p = b.add_place("p", 1);
  std::vector<PlaceId> out;
  for (int i = 0; i < 4; ++i) out.push_back(b.add_place("o" + std::to_string(i)));
  const std::int32_t prio[] = {0, 2, 2, 1};
  for (int i = 0; i < 4; ++i) {
    const TransitionId t = b.add_transition("t" + std::to_string(i), prio[i]);
    b.add_input(t, p);
    b.add_output(t, out[static_cast<std::size_t>(i)]);
  }
  const Net net = b.build();
  Executor ex(net);
  ex.step();
  // t1 and t2 share the top priority; the stable order picks the lower index.
  EXPECT_EQ(ex.tokens(out[1]), 1u);
  EXPECT_EQ(ex.tokens(out[2]) + ex.tokens(out[0]) + ex.tokens(out[3]), 0u);
}

Net event_net() {
  NetBuilder b("events");
  const PlaceId idle = b.add_place("idle", 1);
  const PlaceId running = b.add_place("running");
  const TransitionId go = b.add_transition("go");
  b.add_input(go, idle);
  b.add_output(go, running);
  b.set_event(go, "start");
  const TransitionId stop = b.add_transition("stop");
  b.add_input(stop, running);
  b.add_output(stop, idle);
  b.set_event(stop, "halt");
  return b.build();
}

TEST(Executor, EventIsRequiredAndConsumed) {
  const Net net = event_net();
  Executor ex(net);
  const LabelId start = *net.find_label("start");
  EXPECT_EQ(ex.step().firings, 0u);
  EXPECT_TRUE(ex.post(start));
  EXPECT_TRUE(ex.latched(start));
  EXPECT_EQ(ex.step().firings, 1u);
  EXPECT_FALSE(ex.latched(start));
  EXPECT_EQ(ex.tokens(*net.find_place("running")), 1u);
}

TEST(Executor, UnconsumedEventIsDroppedAtEndOfStep) {
  const Net net = event_net();
  Executor ex(net);
  Recorder rec;
  ex.add_observer(&rec);
  const LabelId halt = *net.find_label("halt");
  EXPECT_TRUE(ex.post(halt));  // nothing is running: halt cannot be used now
  EXPECT_EQ(ex.step().firings, 0u);
  EXPECT_EQ(rec.dropped, std::vector<LabelId>{halt});
  EXPECT_FALSE(ex.latched(halt));
  // ... and does not linger to stop the next run.
  ex.post(*net.find_label("start"));
  ex.step();
  EXPECT_EQ(ex.tokens(*net.find_place("running")), 1u);
}

TEST(Executor, PostingTwiceBeforeAStepIsIdempotent) {
  const Net net = event_net();
  Executor ex(net);
  const LabelId start = *net.find_label("start");
  ex.post(start);
  ex.post(start);
  EXPECT_EQ(ex.step().firings, 1u);
}

TEST(Executor, PostOfEventNobodyListensToIsRefused) {
  NetBuilder b;
  const TransitionId t = b.add_transition("t");
  b.add_action(t, "log");  // a label, but no transition waits for it as an event
  const Net net = b.build();
  Executor ex(net);
  EXPECT_FALSE(ex.post(*net.find_label("log")));
  EXPECT_FALSE(ex.post(12345));
}

TEST(Executor, OneEventFiresOneTransition) {
  NetBuilder b;
  const PlaceId a = b.add_place("a", 1), c = b.add_place("c", 1);
  const PlaceId a2 = b.add_place("a2"), c2 = b.add_place("c2");
  const TransitionId t1 = b.add_transition("t1");
  b.add_input(t1, a);
  b.add_output(t1, a2);
  b.set_event(t1, "go");
  const TransitionId t2 = b.add_transition("t2");
  b.add_input(t2, c);
  b.add_output(t2, c2);
  b.set_event(t2, "go");
  const Net net = b.build();
  Executor ex(net);
  ex.post(*net.find_label("go"));
  EXPECT_EQ(ex.step().firings, 1u);
  EXPECT_EQ(ex.tokens(a2), 1u);
  EXPECT_EQ(ex.tokens(c2), 0u);
}

TEST(Executor, FalseGuardLetsTheNextTransitionFire) {
  NetBuilder b;
  const PlaceId p = b.add_place("p", 1);
  const PlaceId left = b.add_place("left"), right = b.add_place("right");
  const TransitionId tl = b.add_transition("go_left", 1);
  b.add_input(tl, p);
  b.add_output(tl, left);
  b.set_guard(tl, "battery_ok");
  const TransitionId tr = b.add_transition("go_right", 0);
  b.add_input(tr, p);
  b.add_output(tr, right);
  const Net net = b.build();
  Host host;
  host.guard_value.assign(net.labels().size(), false);
  Executor ex(net, &host);
  ex.step();
  EXPECT_EQ(ex.tokens(right), 1u);

  Executor again(net, &host);
  host.guard_value[*net.find_label("battery_ok")] = true;
  again.step();
  EXPECT_EQ(again.tokens(left), 1u);
}

TEST(Executor, GuardIsAskedAgainInLaterSteps) {
  NetBuilder b;
  const PlaceId p = b.add_place("p", 1), q = b.add_place("q");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p);
  b.add_output(t, q);
  b.set_guard(t, "ready");
  const Net net = b.build();
  Host host;
  host.guard_value.assign(net.labels().size(), false);
  Executor ex(net, &host);
  EXPECT_EQ(ex.step().firings, 0u);
  host.guard_value[*net.find_label("ready")] = true;
  EXPECT_EQ(ex.step().firings, 1u);
}

TEST(Executor, ActionsRunInOrderOnFiring) {
  NetBuilder b;
  const PlaceId p = b.add_place("p", 1), q = b.add_place("q");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p);
  b.add_output(t, q);
  b.add_action(t, "start_nav");
  b.add_action(t, "start_guidance");
  const Net net = b.build();
  Host host;
  Executor ex(net, &host);
  ex.step();
  ASSERT_EQ(host.actions.size(), 2u);
  EXPECT_EQ(net.label(host.actions[0].first), "start_nav");
  EXPECT_EQ(net.label(host.actions[1].first), "start_guidance");
  EXPECT_EQ(host.actions[0].second, t);
}

TEST(Executor, ThrowingActionBecomesFaultEventNotACrash) {
  NetBuilder b;
  const PlaceId idle = b.add_place("idle", 1), run = b.add_place("run"), faulted = b.add_place("faulted");
  const TransitionId start = b.add_transition("start");
  b.add_input(start, idle);
  b.add_output(start, run);
  b.add_action(start, "start_thrusters");
  const TransitionId fault = b.add_transition("on_fault");
  b.add_input(fault, run);
  b.add_output(fault, faulted);
  b.set_event(fault, "fault");
  const Net net = b.build();
  Host host;
  host.throwing = *net.find_label("start_thrusters");
  Executor::Options options;
  options.fault_event = *net.find_label("fault");
  Executor ex(net, &host, options);
  Recorder rec;
  ex.add_observer(&rec);
  const StepResult r = ex.step();
  EXPECT_EQ(r.firings, 2u);
  EXPECT_EQ(ex.tokens(faulted), 1u);
  ASSERT_EQ(rec.failures.size(), 1u);
  EXPECT_EQ(rec.failures[0], "thruster driver refused");
}

TEST(Executor, LivelockIsBoundedAndReported) {
  const Net net = chain(3, /*ring=*/true);
  Executor::Options options;
  options.max_firings_per_step = 1000;
  Executor ex(net, nullptr, options);
  Recorder rec;
  ex.add_observer(&rec);
  const StepResult r = ex.step();
  EXPECT_TRUE(r.livelock);
  EXPECT_EQ(r.firings, 1000u);
  EXPECT_EQ(rec.livelocks, 1u);
}

TEST(Executor, ReportsEachChangedPlaceOnceWithNetChange) {
  NetBuilder b;
  const PlaceId p = b.add_place("p", 2), q = b.add_place("q"), loop = b.add_place("loop", 1);
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p, 2);
  b.add_output(t, q);
  b.add_input(t, loop);
  b.add_output(t, loop);  // self-loop: no change, no report
  const Net net = b.build();
  Executor ex(net);
  Recorder rec;
  ex.add_observer(&rec);
  ex.step();
  EXPECT_EQ(rec.changes, (std::vector<std::tuple<PlaceId, Tokens, Tokens>>{{p, 2, 0}, {q, 0, 1}}));
}

TEST(Executor, MatchesReferenceSemanticsOnRandomNets) {
  // The incremental enabled set must pick exactly what the from-scratch definition picks.
  for (std::uint32_t seed = 1; seed <= 300; ++seed) {
    const Net net = testing::random_net(seed);
    Executor::Options options;
    options.max_firings_per_step = 200;
    Executor ex(net, nullptr, options);
    Recorder rec;
    ex.add_observer(&rec);
    std::vector<Tokens> m = net.initial_marking();
    const auto expected = testing::reference_step(net, m, 200);
    ex.step();
    ASSERT_EQ(rec.fired, expected) << "seed " << seed;
    ASSERT_EQ(std::vector<Tokens>(ex.marking().begin(), ex.marking().end()), m) << "seed " << seed;
  }
}

TEST(Executor, SameInputsGiveSameFiringSequence) {
  const Net net = event_net();
  auto run = [&] {
    Executor ex(net);
    Recorder rec;
    ex.add_observer(&rec);
    const LabelId start = *net.find_label("start"), halt = *net.find_label("halt");
    for (int i = 0; i < 50; ++i) {
      ex.post(i % 3 == 0 ? halt : start);
      if (i % 2 == 0) ex.post(halt);
      ex.step();
    }
    return rec.fired;
  };
  EXPECT_EQ(run(), run());
}

TEST(Executor, SnapshotRestoresExactState) {
  const Net net = event_net();
  Executor ex(net);
  ex.post(*net.find_label("start"));
  ex.step();
  ex.post(*net.find_label("halt"));  // latched, not yet stepped
  const ExecutorSnapshot snap = ex.snapshot();
  EXPECT_EQ(snap.latched_events, std::vector<LabelId>{*net.find_label("halt")});

  Executor resumed(net);
  resumed.restore(snap);
  EXPECT_EQ(resumed.snapshot(), snap);
  EXPECT_EQ(resumed.step().firings, ex.step().firings);
  EXPECT_EQ(std::vector<Tokens>(resumed.marking().begin(), resumed.marking().end()),
            std::vector<Tokens>(ex.marking().begin(), ex.marking().end()));
  EXPECT_EQ(resumed.firings(), ex.firings());
}

TEST(Executor, RestoreRejectsSnapshotOfAnotherNetAndKeepsState) {
  const Net net = event_net();
  Executor ex(net);
  ExecutorSnapshot wrong;
  wrong.marking = {1, 2, 3};
  EXPECT_THROW(ex.restore(wrong), std::invalid_argument);
  ExecutorSnapshot bad_event = ex.snapshot();
  bad_event.latched_events = {999};
  EXPECT_THROW(ex.restore(bad_event), std::invalid_argument);
  EXPECT_EQ(ex.tokens(*net.find_place("idle")), 1u);
}

TEST(Executor, PostAndStepAllocateNothing) {
  const Net net = event_net();
  Host host;
  Executor ex(net, &host);
  Recorder rec;
  rec.fired.reserve(1000);
  rec.seqs.reserve(1000);
  rec.changes.reserve(2000);
  rec.dropped.reserve(1000);
  ex.add_observer(&rec);
  const LabelId start = *net.find_label("start"), halt = *net.find_label("halt");
  gannet::test::AllocationCounter counter;
  for (int i = 0; i < 200; ++i) {
    ex.post(start);
    ex.post(halt);
    ex.step();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(rec.fired.size(), 400u);  // start then halt, each step: the loop really ran
}

}  // namespace
}  // namespace gannet::engine
