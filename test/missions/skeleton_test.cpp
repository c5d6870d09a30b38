#include "gannet/missions/skeleton.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "gannet/missions/checker.hpp"
#include "gannet/missions/report_json.hpp"

namespace gannet::missions {
namespace {

using engine::NetBuilder;
using engine::PlaceId;
using engine::TransitionId;
using nlohmann::json;

const VehicleLookup kVehicles = [](const std::string&) { return std::optional<VehicleLimits>(VehicleLimits{2.0, 5.0}); };

/// A plan with what the argument has to cover: parallel branches, signals, a repeat, a retry,
/// on_fail continue and an on_abort with a motion step and a wait for its own signal.
const char* kPlan = R"({"gannet_plan": 1, "name": "t", "vehicle": "testboat",
  "steps": [
    {"id": "go", "do": "goto", "to": {"n": 10, "e": 0}, "speed_mps": 1, "on_fail": "retry:2"},
    {"id": "p", "parallel": [
      [{"id": "a1", "do": "signal", "name": "s"}, {"id": "a2", "do": "wait", "duration_s": 1, "on_fail": "continue"}],
      [{"id": "r", "repeat": 2, "steps": [{"id": "b1", "do": "wait_signal", "name": "s"},
                                          {"id": "b2", "do": "goto", "to": {"n": 0, "e": 5}, "speed_mps": 1}]}]]}],
  "on_abort": [{"id": "raise", "do": "signal", "name": "home"}, {"id": "wait_home", "do": "wait_signal", "name": "home"},
               {"id": "back", "do": "goto", "to": {"n": 0, "e": 0}, "speed_mps": 1}]})";

CompiledMission compile(const std::string& text) {
  CheckOptions o;
  o.method = CheckOptions::Method::Compositional;
  CheckReport r = check_plan(text, "t.json", kVehicles, o);
  EXPECT_TRUE(r.valid());
  return std::move(*r.mission);
}

/// The mission with its net rebuilt and changed by `tweak` (places and transitions keep their ids).
CompiledMission tweaked(const CompiledMission& m, const std::function<void(NetBuilder&)>& tweak) {
  CompiledMission out = m;
  const engine::Net& net = m.net;
  NetBuilder b(std::string(net.name()));
  for (const engine::Place& p : net.places()) b.add_place(p.id, p.initial, p.name);
  for (const engine::Transition& tr : net.transitions()) {
    const TransitionId n = b.add_transition(tr.id, tr.priority, tr.name);
    for (const auto& a : tr.inputs) b.add_input(n, a.place, a.weight);
    for (const auto& a : tr.outputs) b.add_output(n, a.place, a.weight);
    for (const auto& a : tr.reads) b.add_read(n, a.place, a.weight);
    for (const auto& a : tr.inhibitors) b.add_inhibitor(n, a.place, a.weight);
    if (tr.event != engine::kNoLabel) b.set_event(n, net.label(tr.event));
    if (tr.guard != engine::kNoLabel) b.set_guard(n, net.label(tr.guard));
    for (auto a : tr.actions) b.add_action(n, net.label(a));
  }
  tweak(b);
  out.net = b.build();
  out.place_source.resize(out.net.place_count());
  out.transition_source.resize(out.net.transition_count());
  return out;
}

const ArgumentCheck& find(const std::vector<ArgumentCheck>& checks, const std::string& name) {
  for (const ArgumentCheck& c : checks)
    if (c.name == name) return c;
  throw std::runtime_error("no check " + name);
}

/// Exactly the named check fails (others may too only if listed in `also`), with `detail`.
void expect_fails(const CompiledMission& m, const std::string& name, const std::string& detail) {
  const auto checks = check_skeleton_argument(m);
  const ArgumentCheck& c = find(checks, name);
  EXPECT_FALSE(c.holds) << name;
  EXPECT_NE(c.detail.find(detail), std::string::npos) << c.detail;
}

TransitionId t(const CompiledMission& m, const std::string& id) { return *m.net.find_transition(id); }
PlaceId p(const CompiledMission& m, const std::string& id) { return *m.net.find_place(id); }

TEST(SkeletonArgument, HoldsForACompiledPlanWithEveryConstruct) {
  const CompiledMission m = compile(kPlan);
  const auto checks = check_skeleton_argument(m);
  ASSERT_EQ(checks.size(), 4u);
  for (const ArgumentCheck& c : checks) EXPECT_TRUE(c.holds) << c.name << ": " << c.detail;
}

/// Every shipped example compiled for the test boat.
void for_each_example(const std::function<void(const std::string& path, const CompiledMission&)>& fn) {
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(GANNET_SOURCE_DIR) / "missions/examples")) {
    std::ifstream in(e.path());
    std::stringstream ss;
    ss << in.rdbuf();
    json plan = json::parse(ss.str());
    plan["vehicle"] = "testboat";
    const CheckReport r = check_plan(plan.dump(), e.path().string(), kVehicles);
    if (r.mission) fn(e.path().string(), *r.mission);
  }
}

TEST(SkeletonArgument, HoldsForEveryShippedExample) {
  for_each_example([](const std::string& path, const CompiledMission& m) {
    for (const ArgumentCheck& c : check_skeleton_argument(m)) EXPECT_TRUE(c.holds) << path << " " << c.name << ": " << c.detail;
  });
}

TEST(SkeletonArgument, AbortThatNeedsMoreThanActiveFails) {
  const CompiledMission m = compile(kPlan);
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_inhibitor(t(m, "mission.abort"), p(m, "go.running")); }),
               "abort_enabled_while_active", "`mission.abort`");
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_read(t(m, "supervisor.link.lost"), p(m, "signal.s")); }),
               "abort_enabled_while_active", "`supervisor.link.lost`");
}

TEST(SkeletonArgument, TransitionThatReactivatesTheMissionFails) {
  const CompiledMission m = compile(kPlan);
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_output(t(m, "b2.finish"), m.places.active); }), "one_phase_token",
               "`b2.finish`");
}

TEST(SkeletonArgument, MainPlaceWithoutADrainFails) {
  const CompiledMission m = compile(kPlan);
  expect_fails(tweaked(m,
                       [&](NetBuilder& b) {
                         const PlaceId orphan = b.add_place("orphan");
                         b.add_output(t(m, "a2.finish"), orphan);
                       }),
               "drain_completes", "`orphan` is not drained");
}

TEST(SkeletonArgument, DrainThatRefillsTheMissionFails) {
  const CompiledMission m = compile(kPlan);
  const TransitionId drain = t(m, "drain.signal.s");
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_output(drain, p(m, "main.entry")); }), "drain_completes",
               "`drain.signal.s` produces a token in `main.entry`");
}

TEST(SkeletonArgument, OnAbortThatFeedsTheMainMissionFails) {
  const CompiledMission m = compile(kPlan);
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_output(t(m, "back.finish"), p(m, "go.try")); }), "drain_completes",
               "on_abort transition `back.finish` puts a token back into the main mission");
}

TEST(SkeletonArgument, StepThatHoldsAndWaitsFails) {
  const CompiledMission m = compile(kPlan);
  // b2 would take the actuators and a token of its sibling branch in one firing.
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_input(t(m, "b2.start"), p(m, "a2.done")); }),
               "steps_as_instantiated", "step `b2`, transition `b2.start`: also consumes `a2.done`");
}

TEST(SkeletonArgument, StepThatKeepsTheActuatorsFails) {
  const CompiledMission m = compile(kPlan);
  const TransitionId fail = t(m, "go.fail");
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_output(fail, m.places.actuators); }), "steps_as_instantiated",
               "`go.fail`: leaves `running` without handing the actuators back");
}

TEST(SkeletonArgument, StepWhoseTaskEventNeedsMoreFails) {
  const CompiledMission m = compile(kPlan);
  expect_fails(tweaked(m, [&](NetBuilder& b) { b.add_read(t(m, "back.finish"), p(m, "signal.s")); }),
               "steps_as_instantiated", "step `back`, transition `back.finish`: leaves `running` on more than its own task event");
}

TEST(FailureExits, HoldForACompiledPlanAndEveryShippedExample) {
  const ArgumentCheck c = check_failure_exits(compile(kPlan));
  EXPECT_EQ(c.name, "failure_exits");
  EXPECT_TRUE(c.holds) << c.detail;
  for_each_example([](const std::string& path, const CompiledMission& m) {
    const ArgumentCheck x = check_failure_exits(m);
    EXPECT_TRUE(x.holds) << path << ": " << x.detail;
  });
}

TEST(FailureExits, AnotherTakerOfTheFailureTokenFails) {
  // `go` retries twice; its failure exit takes `go.gave_up`. A transition that takes that
  // token elsewhere could disable the exit, and a run through the failure could then stop.
  const CompiledMission m = compile(kPlan);
  const CompiledMission broken = tweaked(m, [&](NetBuilder& b) {
    const TransitionId x = b.add_transition("steal");
    b.add_input(x, p(m, "go.gave_up"));
    b.add_output(x, p(m, "go.exit"));
  });
  const ArgumentCheck c = check_failure_exits(broken);
  EXPECT_FALSE(c.holds);
  EXPECT_NE(c.detail.find("`steal` also takes or tests `go.gave_up`"), std::string::npos) << c.detail;
  const CompiledMission inhibited = tweaked(m, [&](NetBuilder& b) { b.add_inhibitor(t(m, "b2.start"), p(m, "go.gave_up")); });
  EXPECT_FALSE(check_failure_exits(inhibited).holds);
}

TEST(FailureExits, ATriggerThatTestsMoreFails) {
  const CompiledMission m = compile(kPlan);
  const CompiledMission broken2 = tweaked(m, [&](NetBuilder& b) { b.add_read(t(m, "b2.fail_abort"), p(m, "signal.s")); });
  const ArgumentCheck c2 = check_failure_exits(broken2);
  EXPECT_FALSE(c2.holds);
  EXPECT_NE(c2.detail.find("`b2.fail_abort` requests the abort but is not a failure exit"), std::string::npos) << c2.detail;
}

TEST(SkeletonArgument, CompositionalReportsEveryCheckInTheVerificationJson) {
  CheckOptions o;
  o.method = CheckOptions::Method::Compositional;
  const CheckReport r = check_plan(kPlan, "t.json", kVehicles, o);
  ASSERT_TRUE(r.verified()) << (r.errors.empty() ? "" : r.errors[0].to_string());
  const json v = check_report_json(r)["verification"];
  EXPECT_EQ(v["method"], "compositional");
  std::vector<std::string> names;
  for (const auto& c : v["checks"]) {
    names.push_back(c["name"]);
    EXPECT_EQ(c["passed"], true) << c.dump();
  }
  EXPECT_EQ(names, (std::vector<std::string>{"abort_enabled_while_active", "one_phase_token", "drain_completes",
                                             "steps_as_instantiated", "on_abort_always_ends"}));
  o.method = CheckOptions::Method::Exhaustive;
  EXPECT_TRUE(check_report_json(check_plan(kPlan, "t.json", kVehicles, o))["verification"]["checks"].empty());
}

}  // namespace
}  // namespace gannet::missions
