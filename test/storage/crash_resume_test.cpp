// The kill -9 guarantee: a child process streams a run through LogWriter and dies mid-stream
// (SIGKILL from itself or from the parent, or _exit without destructors); the parent then
// finds exactly the events up to the last committed checkpoint, and resumes the run from it.
#include "gannet/storage/log_writer.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>

#include "temp_dir.hpp"

namespace gannet::storage {
namespace {

using test::event;
using test::raw_scalar;
using test::sample_plan;
using test::sample_run;
using test::telemetry_at;
using test::TempDir;

constexpr std::uint64_t kEventsPerCheckpoint = 10;

double time_of(std::uint64_t seq) { return 0.02 * static_cast<double>(seq); }

// A binary runtime state that names the seq it was taken at (NULs and high bytes included).
std::string state_for(std::uint64_t seq) {
  std::string s("exec\0", 5);
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((seq >> (8 * i)) & 0xff));
  s += "\xff tasks rng";
  return s;
}

enum class Death {
  SelfKillWithTail,         // raise(SIGKILL) right after pushing events past a checkpoint
  ExitAfterCheckpoint,      // _exit(0) right after pushing a checkpoint: no destructor, no flush
  KilledByParentMidStream,  // the parent sends SIGKILL while the child keeps streaming
};

// The child: never returns, never touches gtest.
[[noreturn]] void child_stream(const std::string& path, std::int64_t run, Death death,
                               std::uint64_t checkpoints, std::uint64_t tail, int ready_fd) {
  LogWriter writer(path, run, LogWriter::Options{.queue_capacity = 4096});
  if (writer.error()) _exit(3);
  std::uint64_t seq = 0;
  auto push_event = [&] {
    ++seq;
    const EventRecord e = event(seq);
    while (!writer.push(EventRecord(e))) writer.flush();
    while (!writer.push(telemetry_at(time_of(seq)))) writer.flush();
  };
  auto push_checkpoint = [&] { writer.push(Checkpoint{seq, time_of(seq), state_for(seq)}); };
  for (std::uint64_t c = 1;; ++c) {
    for (std::uint64_t i = 0; i < kEventsPerCheckpoint; ++i) push_event();
    push_checkpoint();
    if (c == 1) writer.flush();  // at least one checkpoint is certainly committed
    if (death == Death::KilledByParentMidStream) {
      if (c == checkpoints) {
        const char byte = 'k';
        if (write(ready_fd, &byte, 1) != 1) _exit(5);
      }
      if (c > 100000) _exit(4);  // the parent never killed us
      continue;
    }
    if (c == checkpoints) break;
  }
  if (death == Death::ExitAfterCheckpoint) _exit(0);
  for (std::uint64_t i = 0; i < tail; ++i) push_event();
  raise(SIGKILL);
  _exit(6);
}

// Checks the log of `run`: events 1..N without gaps or duplicates, N the last checkpoint's
// last_seq, the checkpoint's state readable, telemetry exactly the rows pushed before it.
std::uint64_t expect_consistent(const std::string& path, std::int64_t run) {
  EXPECT_EQ(raw_scalar(path, "PRAGMA integrity_check"), "ok");
  auto db = Database::open(path);
  const auto checkpoint = db.last_checkpoint(run);
  if (!checkpoint) {
    ADD_FAILURE() << "no checkpoint survived";
    return 0;
  }
  const std::uint64_t n = checkpoint->last_seq;
  EXPECT_GE(n, kEventsPerCheckpoint);
  EXPECT_EQ(n % kEventsPerCheckpoint, 0u);
  EXPECT_EQ(db.last_seq(run), n);
  EXPECT_EQ(checkpoint->state, state_for(n));
  EXPECT_EQ(checkpoint->sim_time_s, time_of(n));
  const auto events = db.events_after(run, 0, 10'000'000);
  EXPECT_EQ(events.size(), n);
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (events[i] != event(i + 1)) {
      ADD_FAILURE() << "event " << i + 1 << " has seq " << events[i].seq;
      break;
    }
  }
  const auto telemetry = db.telemetry(run, -1.0, 1e9, 10'000'000);
  EXPECT_EQ(telemetry.size(), n);
  if (!telemetry.empty()) {
    EXPECT_EQ(telemetry.back().sim_time_s, time_of(n));
  }
  return n;
}

struct CrashCase {
  Death death;
  std::uint64_t checkpoints;
  std::uint64_t tail;
};

class CrashResume : public ::testing::TestWithParam<CrashCase> {};

TEST_P(CrashResume, LogHoldsExactlyTheCheckpointedEventsAndTheRunResumes) {
  const CrashCase param = GetParam();
  TempDir dir;
  const auto path = dir.file("log.db");
  std::int64_t run = 0;
  {
    // Closed before fork: a connection must not cross into the child.
    auto db = Database::open(path);
    db.put_plan(sample_plan());
    run = db.begin_run(sample_run());
  }
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0) << std::strerror(errno);
  if (pid == 0) {
    close(pipe_fds[0]);
    child_stream(path, run, param.death, param.checkpoints, param.tail, pipe_fds[1]);
  }
  close(pipe_fds[1]);
  if (param.death == Death::KilledByParentMidStream) {
    char byte = 0;
    ASSERT_EQ(read(pipe_fds[0], &byte, 1), 1);
    kill(pid, SIGKILL);
  }
  close(pipe_fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  if (param.death == Death::ExitAfterCheckpoint) {
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  } else {
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  }

  const std::uint64_t n = expect_consistent(path, run);
  ASSERT_GT(n, 0u);

  // Resume: the run is still unfinished; continue the log after the checkpoint with a
  // `resumed` event, as the runtime will.
  {
    auto db = Database::open(path);
    ASSERT_TRUE(db.unfinished_run());
    EXPECT_EQ(db.unfinished_run()->id, run);
    EXPECT_EQ(db.rewind_to_checkpoint(run)->last_seq, n);  // nothing to drop
    EXPECT_EQ(db.last_seq(run), n);
  }
  {
    LogWriter writer(path, run);
    ASSERT_TRUE(writer.push(EventRecord{n + 1, time_of(n), 0, "resumed", "resume", "", "{}"}));
    for (std::uint64_t seq = n + 2; seq <= n + 10; ++seq) ASSERT_TRUE(writer.push(event(seq)));
    ASSERT_TRUE(writer.push(Checkpoint{n + 10, time_of(n + 10), state_for(n + 10)}));
  }
  auto db = Database::open(path);
  const auto events = db.events_after(run, 0, 10'000'000);
  ASSERT_EQ(events.size(), n + 10);
  int resumed = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    resumed += events[i].kind == "resumed" ? 1 : 0;
  }
  EXPECT_EQ(resumed, 1);
  EXPECT_EQ(events[n].kind, "resumed");
  EXPECT_EQ(db.last_checkpoint(run)->last_seq, n + 10);
}

INSTANTIATE_TEST_SUITE_P(
    Deaths, CrashResume,
    ::testing::Values(CrashCase{Death::SelfKillWithTail, 30, 7},
                      CrashCase{Death::SelfKillWithTail, 5, 0},
                      CrashCase{Death::ExitAfterCheckpoint, 30, 0},
                      CrashCase{Death::ExitAfterCheckpoint, 2, 0},
                      CrashCase{Death::KilledByParentMidStream, 20, 0},
                      CrashCase{Death::KilledByParentMidStream, 200, 0}));

}  // namespace
}  // namespace gannet::storage
