#include "gannet/engine/net.hpp"

#include <gtest/gtest.h>

namespace gannet::engine {
namespace {

TEST(NetBuilder, RejectsDuplicateAndEmptyIds) {
  NetBuilder b;
  b.add_place("p");
  EXPECT_THROW(b.add_place("p"), NetError);
  EXPECT_THROW(b.add_place(""), NetError);
  b.add_transition("t");
  EXPECT_THROW(b.add_transition("t"), NetError);
  // Ids are unique across places and transitions, as PNML requires.
  EXPECT_THROW(b.add_transition("p"), NetError);
  EXPECT_THROW(b.add_place("t"), NetError);
}

TEST(NetBuilder, RejectsArcsToUnknownNodes) {
  NetBuilder b;
  const PlaceId p = b.add_place("p");
  const TransitionId t = b.add_transition("t");
  EXPECT_THROW(b.add_input(t, p + 1), NetError);
  EXPECT_THROW(b.add_output(t + 1, p), NetError);
  EXPECT_THROW(b.add_inhibitor(t, p, 0), NetError);
}

TEST(NetBuilder, MergesParallelArcsAndDropsZeroWeights) {
  NetBuilder b;
  const PlaceId p = b.add_place("p"), q = b.add_place("q");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p, 2);
  b.add_input(t, p, 3);
  b.add_output(t, q, 0);
  b.add_inhibitor(t, q, 4);
  b.add_inhibitor(t, q, 2);
  b.add_read(t, q, 1);
  b.add_read(t, q, 5);
  const Net net = b.build();
  const Transition& tr = net.transition(t);
  EXPECT_EQ(tr.inputs, (std::vector<Arc>{{p, 5}}));
  EXPECT_TRUE(tr.outputs.empty());
  EXPECT_EQ(tr.inhibitors, (std::vector<Arc>{{q, 2}}));  // the tighter test wins
  EXPECT_EQ(tr.reads, (std::vector<Arc>{{q, 5}}));       // the stronger test wins
}

TEST(NetBuilder, InternsLabelsOnce) {
  NetBuilder b;
  const TransitionId t1 = b.add_transition("t1"), t2 = b.add_transition("t2");
  b.set_event(t1, "abort");
  b.set_event(t2, "abort");
  b.set_guard(t2, "battery_ok");
  b.add_action(t1, "stop_thrusters");
  const Net net = b.build();
  EXPECT_EQ(net.labels().size(), 3u);
  EXPECT_EQ(net.transition(t1).event, net.transition(t2).event);
  EXPECT_EQ(net.label(net.transition(t2).guard), "battery_ok");
  EXPECT_FALSE(net.transition(t2).unconditional());
  EXPECT_FALSE(net.is_plain_pt());
}

/// A primitive-like template: idle -> running -> done, started by an event.
Net step_template() {
  NetBuilder b("template");
  const PlaceId idle = b.add_place("idle"), running = b.add_place("running"), done = b.add_place("done");
  const TransitionId start = b.add_transition("start");
  b.add_input(start, idle);
  b.add_output(start, running);
  b.add_action(start, "start_tasks");
  const TransitionId finish = b.add_transition("finish");
  b.add_input(finish, running);
  b.add_output(finish, done);
  b.set_event(finish, "task.done");
  return b.build();
}

TEST(NetBuilder, ComposesSubnetsUnderPrefixesWithPlaceFusion) {
  const Net tpl = step_template();
  NetBuilder b("mission");
  const PlaceId begin = b.add_place("begin", 1);
  const auto s1 = b.add_subnet(tpl, "s1", {{"idle", begin}});
  // The second step starts where the first ends: fuse its idle with s1.done.
  const auto s2 = b.add_subnet(tpl, "s2", {{"idle", s1.places[*tpl.find_place("done")]}});
  const Net net = b.build();

  EXPECT_EQ(net.place_count(), 1u + 2u + 2u);  // begin, s1.running, s1.done, s2.running, s2.done
  EXPECT_TRUE(net.find_place("s1.running"));
  EXPECT_TRUE(net.find_place("s2.done"));
  EXPECT_FALSE(net.find_place("s2.idle"));
  EXPECT_EQ(s2.places[*tpl.find_place("idle")], *net.find_place("s1.done"));
  ASSERT_TRUE(net.find_transition("s2.start"));
  const Transition& start2 = net.transition(*net.find_transition("s2.start"));
  EXPECT_EQ(start2.inputs, (std::vector<Arc>{{*net.find_place("s1.done"), 1}}));
  EXPECT_EQ(net.label(start2.actions.at(0)), "start_tasks");
  EXPECT_EQ(net.label(net.transition(s1.transitions[1]).event), "task.done");
  EXPECT_EQ(net.initial_marking(), (std::vector<Tokens>{1, 0, 0, 0, 0}));
}

TEST(NetBuilder, FusedInitialMarkingsAdd) {
  NetBuilder tb;
  tb.add_place("x", 2);
  const Net sub = tb.build();
  NetBuilder b;
  const PlaceId x = b.add_place("x", 3);
  b.add_subnet(sub, "a", {{"x", x}});
  EXPECT_THROW(b.add_subnet(sub, "", {}), NetError);  // "x" again without a prefix: duplicate
  const Net net = b.build();
  EXPECT_EQ(net.place(x).initial, 5u);
}

}  // namespace
}  // namespace gannet::engine
