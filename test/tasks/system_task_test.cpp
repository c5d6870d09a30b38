#include "gannet/tasks/system_task.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"

namespace gannet::tasks {
namespace {

/// A minimal task: counts updates, raises Done after `steps`, Fault on demand.
class CountingTask final : public SystemTask {
 public:
  std::string_view name() const noexcept override { return "test.counter"; }
  const ParamSchema& schema() const noexcept override {
    static const ParamSchema s{{"steps", ParamType::Integer, "1", std::int64_t{3}, 1.0, 100.0, "updates until done"},
                               {"limit", ParamType::Real, "1", 10.0, 0.0, 100.0, "must exceed steps"}};
    return s;
  }
  int updates = 0;
  bool inject_fault = false;

 private:
  math::Diagnostics do_validate(const ParamSet& p) const override {
    if (param_real(p, "limit", 0) <= static_cast<double>(param_integer(p, "steps", 0))) {
      return {{"counter.limit", "/limit", "limit must exceed steps", {}}};
    }
    return {};
  }
  void do_configure(const ParamSet& p) override { steps_ = param_integer(p, "steps", 3); }
  void do_start(math::Time) noexcept override { updates = 0; }
  void do_update(math::Time now, math::Duration) noexcept override {
    if (++updates == steps_) raise(TaskEventKind::Done, now);
    set_health(inject_fault ? HealthLevel::Fault : HealthLevel::Ok, inject_fault ? "counter.fault" : "", now);
  }
  std::int64_t steps_ = 0;
};

TEST(SystemTask, RefusesToStartUnconfigured) {
  CountingTask t;
  EXPECT_FALSE(t.start(math::Time{}));
  EXPECT_EQ(t.state(), TaskState::Unconfigured);
}

TEST(SystemTask, ConfigureReportsSchemaAndTaskErrorsWithSource) {
  CountingTask t;
  auto d = t.configure({{"steps", 2.5}});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "param.type");
  EXPECT_EQ(d[0].source, "test.counter");
  d = t.configure({{"steps", std::int64_t{20}}});  // limit default 10 ≤ 20
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].code, "counter.limit");
  EXPECT_EQ(t.state(), TaskState::Unconfigured);
}

TEST(SystemTask, LifecycleRaisesEventsInOrder) {
  CountingTask t;
  ASSERT_TRUE(t.configure({}).empty());
  EXPECT_TRUE(t.start(math::time_at(1.0)));
  EXPECT_FALSE(t.configure({}).empty());  // "task.running"
  for (int i = 0; i < 3; ++i) t.update(math::time_at(1.0 + i), std::chrono::seconds(1));
  t.inject_fault = true;
  t.update(math::time_at(5.0), std::chrono::seconds(1));
  t.inject_fault = false;
  t.update(math::time_at(6.0), std::chrono::seconds(1));
  t.stop(math::time_at(7.0));
  t.update(math::time_at(8.0), std::chrono::seconds(1));  // ignored when stopped
  EXPECT_EQ(t.updates, 5);
  std::vector<TaskEventKind> kinds;
  TaskEvent e;
  while (t.poll_event(e)) kinds.push_back(e.kind);
  const std::vector<TaskEventKind> expected{TaskEventKind::Started, TaskEventKind::Done, TaskEventKind::Fault,
                                            TaskEventKind::FaultCleared, TaskEventKind::Stopped};
  EXPECT_EQ(kinds, expected);
  EXPECT_EQ(t.health().level, HealthLevel::Stopped);
}

TEST(SystemTask, UpdateAndEventsDoNotAllocate) {
  CountingTask t;
  ASSERT_TRUE(t.configure({}).empty());
  t.start(math::Time{});
  test::AllocationCounter counter;
  TaskEvent e;
  for (int i = 0; i < 1000; ++i) {
    t.inject_fault = (i / 10) % 2 == 1;
    t.update(math::time_at(i), std::chrono::seconds(1));
    while (t.poll_event(e)) {
    }
  }
  EXPECT_EQ(counter.count(), 0u);
}

TEST(SystemTask, AStatelessTaskSnapshotsNothingAndRefusesState) {
  CountingTask t;
  ASSERT_TRUE(t.configure({}).empty());
  EXPECT_EQ(t.restore({}), RestoreResult::NotRunning);
  ASSERT_TRUE(t.start(math::Time{}));
  const TaskSnapshot s = t.snapshot();
  EXPECT_EQ(s.version, 0u);
  EXPECT_TRUE(s.values.empty());
  EXPECT_EQ(t.restore(s), RestoreResult::Ok);
  EXPECT_EQ(t.restore(TaskSnapshot{.version = 1, .values = {1.0}}), RestoreResult::WrongVersion);
  EXPECT_EQ(t.restore(TaskSnapshot{.version = 0, .values = {1.0}}), RestoreResult::WrongSize);
  EXPECT_EQ(restore_result_name(RestoreResult::WrongSize), "task.state_size");
}

TEST(StateReader, ReadsBackWhatWasWrittenAndFlagsMisfits) {
  std::vector<double> v;
  StateWriter w(v);
  w.put(true), w.put(std::int64_t{42}), w.put(math::Time::max()), w.put(math::Time{} + std::chrono::nanoseconds(123456789));
  w.put_matrix(math::Vec2(1.5, -2.5));
  StateReader r(v);
  EXPECT_TRUE(r.flag());
  EXPECT_EQ(r.integer(0, 100), 42);
  EXPECT_EQ(r.time(), math::Time::max());
  EXPECT_EQ(r.time().time_since_epoch().count(), 123456789);
  math::Vec2 m;
  r.matrix(m);
  EXPECT_EQ(m, math::Vec2(1.5, -2.5));
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.result(), RestoreResult::Ok);
  (void)r.real();  // past the end
  EXPECT_EQ(r.result(), RestoreResult::WrongSize);
  StateReader range(v);
  (void)range.flag();
  (void)range.integer(0, 10);  // 42 is out of range
  EXPECT_EQ(range.result(), RestoreResult::WrongSize);  // and not all read
  const std::vector<double> half{0.5};
  StateReader bad(half);
  (void)bad.flag();  // neither 0 nor 1
  EXPECT_EQ(bad.result(), RestoreResult::BadValue);
}

}  // namespace
}  // namespace gannet::tasks
