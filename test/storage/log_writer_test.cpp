#include "gannet/storage/log_writer.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "alloc_counter.hpp"
#include "temp_dir.hpp"

namespace gannet::storage {
namespace {

using namespace std::chrono_literals;
using test::event;
using test::sample_plan;
using test::sample_run;
using test::telemetry_at;
using test::TempDir;

constexpr auto kWriterTimeout = 10s;

// Waits (bounded) for the writer thread to reach a state it reports through stats().
template <typename Pred>
bool wait_for_writer(const LogWriter& writer, Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + kWriterTimeout;
  while (!pred(writer.stats())) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

class LogWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto db = Database::open(path_);
    db.put_plan(sample_plan());
    run_ = db.begin_run(sample_run());
  }
  TempDir dir_;
  std::string path_ = dir_.file("log.db");
  std::int64_t run_ = 0;
};

TEST_F(LogWriterTest, RecordsSurviveTheWriterAndTheTailIsCommittedOnDestruction) {
  {
    LogWriter writer(path_, run_);
    EXPECT_FALSE(writer.error());
    for (std::uint64_t seq = 1; seq <= 100; ++seq) {
      ASSERT_TRUE(writer.push(event(seq)));
      ASSERT_TRUE(writer.push(telemetry_at(0.02 * static_cast<double>(seq))));
      if (seq % 25 == 0) {
        ASSERT_TRUE(writer.push(Checkpoint{seq, 0.02 * double(seq), "cp"}));
      }
    }
    ASSERT_TRUE(writer.push(event(101)));  // after the last checkpoint
  }
  auto db = Database::open(path_);
  const auto events = db.events_after(run_, 0, 1000);
  ASSERT_EQ(events.size(), 101u);
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i], event(i + 1));
  EXPECT_EQ(db.telemetry(run_, 0, 100, 1000).size(), 100u);
  ASSERT_TRUE(db.last_checkpoint(run_));
  EXPECT_EQ(db.last_checkpoint(run_)->last_seq, 100u);
}

TEST_F(LogWriterTest, CommitsOnlyAtCheckpointsUntilFlushed) {
  LogWriter writer(path_, run_);
  auto reader = Database::open(path_);
  for (std::uint64_t seq = 1; seq <= 3; ++seq) ASSERT_TRUE(writer.push(event(seq)));
  ASSERT_TRUE(writer.push(telemetry_at(0.05)));
  ASSERT_TRUE(writer.push(Checkpoint{3, 0.06, "three"}));
  ASSERT_TRUE(writer.push(event(4)));  // after the checkpoint: waits
  ASSERT_TRUE(writer.push(telemetry_at(0.08)));
  ASSERT_TRUE(wait_for_writer(writer, [](const auto& s) { return s.checkpoints >= 1; }));
  EXPECT_EQ(reader.last_seq(run_), 3u);
  EXPECT_EQ(reader.last_checkpoint(run_)->state, "three");
  EXPECT_EQ(reader.telemetry(run_, 0, 1, 10).size(), 1u);

  ASSERT_TRUE(writer.flush_for(kWriterTimeout));
  EXPECT_EQ(reader.last_seq(run_), 4u);
  EXPECT_EQ(reader.last_checkpoint(run_)->last_seq, 3u);  // flush adds no checkpoint
  EXPECT_EQ(reader.telemetry(run_, 0, 1, 10).size(), 2u);
  const auto stats = writer.stats();
  EXPECT_EQ(stats.events, 4u);
  EXPECT_EQ(stats.telemetry, 2u);
  EXPECT_EQ(stats.checkpoints, 1u);
  EXPECT_EQ(stats.batches, 2u);
  // 3 events + 1 telemetry before the first commit, plus the tail if pushed before the swap.
  EXPECT_GE(stats.max_queue_depth, 4u);
  EXPECT_LE(stats.max_queue_depth, 6u);
  EXPECT_GT(stats.max_commit_ms, 0.0);
  EXPECT_EQ(stats.refused, 0u);
  EXPECT_FALSE(writer.error());
}

TEST_F(LogWriterTest, FlushAfterACheckpointWithATailCommitsBothConsistently) {
  LogWriter writer(path_, run_);
  ASSERT_TRUE(writer.push(event(1)));
  ASSERT_TRUE(writer.push(Checkpoint{1, 0.02, "one"}));
  ASSERT_TRUE(writer.push(event(2)));
  writer.flush();
  EXPECT_FALSE(writer.error()) << *writer.error();
  auto reader = Database::open(path_);
  EXPECT_EQ(reader.last_seq(run_), 2u);
  EXPECT_EQ(reader.last_checkpoint(run_)->last_seq, 1u);
}

TEST_F(LogWriterTest, AFullQueueRefusesEventsAndTelemetryButNotCheckpoints) {
  LogWriter writer(path_, run_, LogWriter::Options{.queue_capacity = 8});
  for (std::uint64_t seq = 1; seq <= 6; ++seq) ASSERT_TRUE(writer.push(event(seq)));
  ASSERT_TRUE(writer.push(telemetry_at(0.1)));
  ASSERT_TRUE(writer.push(telemetry_at(0.2)));
  // Nothing can have been committed (no checkpoint yet): the queue holds 8.
  EXPECT_FALSE(writer.push(event(7)));
  EXPECT_FALSE(writer.push(telemetry_at(0.3)));
  EXPECT_EQ(writer.stats().refused, 2u);
  EXPECT_EQ(writer.stats().max_queue_depth, 8u);
  // A checkpoint can always be pushed, and drains the queue.
  ASSERT_TRUE(writer.push(Checkpoint{6, 0.2, "six"}));
  ASSERT_TRUE(writer.flush_for(kWriterTimeout));
  EXPECT_TRUE(writer.push(event(7)));  // the refused seq is reused: no gap
  ASSERT_TRUE(writer.flush_for(kWriterTimeout));
  EXPECT_FALSE(writer.error());
  auto reader = Database::open(path_);
  EXPECT_EQ(reader.events_after(run_, 0, 100).size(), 7u);
  EXPECT_EQ(reader.last_checkpoint(run_)->last_seq, 6u);
}

TEST_F(LogWriterTest, AnUnwritablePathIsReportedNotThrown) {
  { std::ofstream(dir_.file("plain-file")) << "x"; }
  const auto bad = dir_.file("plain-file") + "/log.db";
  LogWriter writer(bad, 1);
  const auto error = writer.error();
  ASSERT_TRUE(error);
  EXPECT_NE(error->find("storage: " + bad + ": cannot open"), std::string::npos) << *error;
  EXPECT_FALSE(writer.push(event(1)));
  EXPECT_FALSE(writer.push(telemetry_at(0.0)));
  EXPECT_FALSE(writer.push(Checkpoint{}));
  EXPECT_TRUE(writer.flush_for(kWriterTimeout));  // returns at once
  EXPECT_EQ(writer.stats().refused, 3u);
}

TEST_F(LogWriterTest, AnUnknownRunIsReported) {
  LogWriter writer(path_, run_ + 5);
  ASSERT_TRUE(writer.error());
  EXPECT_NE(writer.error()->find("no run " + std::to_string(run_ + 5)), std::string::npos);
  EXPECT_FALSE(writer.push(event(1)));
}

TEST_F(LogWriterTest, AFailedBatchIsReportedKeptAndRetried) {
  LogWriter writer(path_, run_);
  ASSERT_TRUE(writer.push(event(1)));
  ASSERT_TRUE(writer.push(event(2)));
  ASSERT_TRUE(writer.push(Checkpoint{5, 0.1, "wrong"}));  // claims events the log lacks
  ASSERT_TRUE(writer.flush_for(kWriterTimeout));
  ASSERT_TRUE(writer.error());
  EXPECT_NE(writer.error()->find("checkpoint last_seq 5 differs from the last event seq 2"),
            std::string::npos)
      << *writer.error();
  EXPECT_GE(writer.stats().failed_batches, 1u);
  auto reader = Database::open(path_);
  EXPECT_EQ(reader.last_seq(run_), 0u);  // nothing of the failed batch
  // The records were kept: a correct checkpoint supersedes the wrong one and commits them.
  ASSERT_TRUE(writer.push(event(3)));
  ASSERT_TRUE(writer.push(Checkpoint{3, 0.1, "right"}));
  ASSERT_TRUE(writer.flush_for(kWriterTimeout));
  EXPECT_EQ(reader.last_seq(run_), 3u);
  EXPECT_EQ(reader.last_checkpoint(run_)->state, "right");
  EXPECT_EQ(writer.stats().events, 3u);
}

TEST_F(LogWriterTest, PushDoesNotAllocate) {
  LogWriter writer(path_, run_, LogWriter::Options{.queue_capacity = 4096});
  EventRecord e = event(1);
  e.detail_json = std::string(200, 'd');  // built (allocated) by the caller, moved in
  TelemetryRecord t = telemetry_at(0.0);
  Checkpoint c{1, 0.0, std::string(300, 's')};
  gannet::test::AllocationCounter counter;
  EXPECT_TRUE(writer.push(std::move(e)));
  EXPECT_TRUE(writer.push(std::move(t)));
  EXPECT_TRUE(writer.push(std::move(c)));
  for (std::uint64_t seq = 2; seq < 1000; ++seq) {
    EXPECT_TRUE(writer.push(EventRecord{seq, 0.0, 0, "fired", "t", "s1", "{}"}));
  }
  EXPECT_EQ(counter.count(), 0u);
  writer.flush();
  EXPECT_FALSE(writer.error());
  EXPECT_EQ(writer.stats().events, 999u);
}

TEST_F(LogWriterTest, ManyPushingThreadsLoseNothing) {
  constexpr std::uint64_t kPerThread = 2000;
  {
    LogWriter writer(path_, run_);
    // Events carry seqs and must come from one producer; telemetry may come from several.
    std::vector<std::thread> producers;
    for (int p = 0; p < 3; ++p) {
      producers.emplace_back([&writer, p] {
        for (std::uint64_t i = 0; i < kPerThread; ++i) {
          while (!writer.push(telemetry_at(p * 1000.0 + static_cast<double>(i) * 0.01))) {
            writer.flush();
          }
        }
      });
    }
    for (std::uint64_t seq = 1; seq <= kPerThread; ++seq) {
      ASSERT_TRUE(writer.push(event(seq)));
      if (seq % 100 == 0) {
        ASSERT_TRUE(writer.push(Checkpoint{seq, 0.0, "cp"}));
      }
    }
    for (auto& t : producers) t.join();
  }
  auto db = Database::open(path_);
  EXPECT_EQ(db.last_seq(run_), kPerThread);
  EXPECT_EQ(db.events_after(run_, 0, 100000).size(), kPerThread);
  EXPECT_EQ(db.telemetry(run_, -1, 1e9, 100000).size(), 3 * kPerThread);
}

}  // namespace
}  // namespace gannet::storage
