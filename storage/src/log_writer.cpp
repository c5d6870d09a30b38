#include "gannet/storage/log_writer.hpp"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <iterator>
#include <mutex>
#include <pthread.h>
#include <span>
#include <thread>
#include <utility>
#include <vector>

namespace gannet::storage {

namespace {

// The control loop may run at real-time priority and the writer below it: with a plain mutex,
// a writer preempted while holding it (for a buffer swap) would stall the loop behind
// medium-priority threads. This one lends the waiter's priority to the holder.
class PriorityInheritingMutex {
 public:
  PriorityInheritingMutex() noexcept {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    pthread_mutex_init(&mutex_, &attr);
    pthread_mutexattr_destroy(&attr);
  }
  ~PriorityInheritingMutex() { pthread_mutex_destroy(&mutex_); }
  PriorityInheritingMutex(const PriorityInheritingMutex&) = delete;
  PriorityInheritingMutex& operator=(const PriorityInheritingMutex&) = delete;
  void lock() noexcept { pthread_mutex_lock(&mutex_); }
  void unlock() noexcept { pthread_mutex_unlock(&mutex_); }
  bool try_lock() noexcept { return pthread_mutex_trylock(&mutex_) == 0; }

 private:
  pthread_mutex_t mutex_;
};

// Records in push order, split into the two record kinds, with the latest checkpoint and where
// it fell. Only the latest matters: the writer commits everything up to the last checkpoint it
// holds in one transaction, which supersedes any earlier checkpoint in the same batch.
struct Buffer {
  struct Mark {
    Checkpoint checkpoint;
    std::size_t events = 0;     // events pushed before the checkpoint
    std::size_t telemetry = 0;  // telemetry rows pushed before it
  };
  std::vector<EventRecord> events;
  std::vector<TelemetryRecord> telemetry;
  std::optional<Mark> mark;

  void reserve(std::size_t n) {
    events.reserve(n);
    telemetry.reserve(n);
  }
  std::size_t records() const noexcept { return events.size() + telemetry.size(); }
  bool empty() const noexcept { return records() == 0 && !mark; }
  void clear() noexcept {
    events.clear();
    telemetry.clear();
    mark.reset();
  }
  // Moves `other`'s records after ours (no allocation: we reserved the queue capacity).
  void append(Buffer& other) {
    if (other.mark) {
      mark = Mark{std::move(other.mark->checkpoint), events.size() + other.mark->events,
                  telemetry.size() + other.mark->telemetry};
    }
    std::move(other.events.begin(), other.events.end(), std::back_inserter(events));
    std::move(other.telemetry.begin(), other.telemetry.end(), std::back_inserter(telemetry));
    other.clear();
  }
  void erase_front(std::size_t n_events, std::size_t n_telemetry) {
    events.erase(events.begin(), events.begin() + static_cast<std::ptrdiff_t>(n_events));
    telemetry.erase(telemetry.begin(),
                    telemetry.begin() + static_cast<std::ptrdiff_t>(n_telemetry));
  }
};

}  // namespace

struct LogWriter::State {
  std::string path;
  std::int64_t run;
  Options options;

  mutable PriorityInheritingMutex mutex;
  std::condition_variable_any wake;  // the writer waits on it
  std::condition_variable_any done;  // the constructor and flushers wait on it
  // Guarded by mutex:
  Buffer front;
  std::size_t held_records = 0;  // events + telemetry swapped out but not committed
  std::uint64_t flush_requested = 0;
  std::uint64_t flush_completed = 0;
  bool stopping = false;
  bool opened = false;
  bool dead = false;  // no database: every push is refused
  std::optional<std::string> error;
  Stats stats;
  // The writer thread's own:
  Buffer back;
  Buffer work;

  std::thread thread;

  void run_writer();
  void commit(Database& db, bool everything);
  bool commit_prefix(Database& db, std::size_t n_events, std::size_t n_telemetry,
                     bool with_checkpoint);
};

bool LogWriter::State::commit_prefix(Database& db, std::size_t n_events,
                                     std::size_t n_telemetry, bool with_checkpoint) {
  const Checkpoint* checkpoint = with_checkpoint ? &work.mark->checkpoint : nullptr;
  if (n_events == 0 && n_telemetry == 0 && checkpoint == nullptr) return true;
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<std::string> failure;
  try {
    db.commit_batch(run, std::span<const EventRecord>(work.events).first(n_events),
                    std::span<const TelemetryRecord>(work.telemetry).first(n_telemetry),
                    checkpoint);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  const double commit_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!failure) {
    work.erase_front(n_events, n_telemetry);
    if (with_checkpoint) work.mark.reset();
  }
  std::lock_guard lock(mutex);
  if (failure) {
    ++stats.failed_batches;
    error = std::move(failure);
    return false;
  }
  ++stats.batches;
  stats.events += n_events;
  stats.telemetry += n_telemetry;
  stats.checkpoints += with_checkpoint ? 1 : 0;
  if (commit_ms > stats.max_commit_ms) stats.max_commit_ms = commit_ms;
  held_records = work.records();
  return true;
}

void LogWriter::State::commit(Database& db, bool everything) {
  // Up to the checkpoint, with it: the consistency point. Then, only when flushing, the rest
  // without a checkpoint (a second transaction: a checkpoint must cover exactly its events).
  if (work.mark && !commit_prefix(db, work.mark->events, work.mark->telemetry, true)) return;
  if (everything) commit_prefix(db, work.events.size(), work.telemetry.size(), false);
}

void LogWriter::State::run_writer() {
  std::optional<Database> db;
  try {
    db.emplace(Database::open(path, OpenOptions{options.durability}));
    if (!db->run(run)) {
      throw StorageError(path, "no run " + std::to_string(run) + " to write to",
                         StorageError::Kind::Constraint);
    }
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex);
    error = e.what();
    dead = true;
  }
  {
    std::lock_guard lock(mutex);
    opened = true;
  }
  done.notify_all();
  if (!db) return;

  for (;;) {
    std::unique_lock lock(mutex);
    wake.wait(lock, [this] {
      return stopping || front.mark.has_value() || flush_requested > flush_completed;
    });
    const bool stop = stopping;
    const bool everything = stop || flush_requested > flush_completed;
    const std::uint64_t ticket = flush_requested;
    std::swap(front, back);
    held_records += back.records();
    lock.unlock();

    work.append(back);
    commit(*db, everything);

    lock.lock();
    if (everything) flush_completed = ticket;
    if (stop && (!work.empty() || !front.empty())) {
      error = "storage: " + path + ": " + std::to_string(work.records() + front.records()) +
              " records were not committed at shutdown (last error: " +
              error.value_or("none") + ")";
    }
    lock.unlock();
    done.notify_all();
    if (stop) return;
  }
}

LogWriter::LogWriter(std::string db_path, std::int64_t run)
    : LogWriter(std::move(db_path), run, Options{}) {}

LogWriter::LogWriter(std::string db_path, std::int64_t run, Options options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = std::move(db_path);
  s.run = run;
  s.options = options;
  s.front.reserve(options.queue_capacity);
  s.back.reserve(options.queue_capacity);
  s.work.reserve(options.queue_capacity);
  s.thread = std::thread([&s] { s.run_writer(); });
  std::unique_lock lock(s.mutex);
  s.done.wait(lock, [&s] { return s.opened; });
}

LogWriter::~LogWriter() {
  State& s = *state_;
  {
    std::lock_guard lock(s.mutex);
    s.stopping = true;
  }
  s.wake.notify_one();
  s.thread.join();
}

bool LogWriter::push(EventRecord event) {
  State& s = *state_;
  std::lock_guard lock(s.mutex);
  const std::size_t depth = s.front.records() + s.held_records;
  if (s.dead || depth >= s.options.queue_capacity) {
    ++s.stats.refused;
    return false;
  }
  s.front.events.push_back(std::move(event));
  if (depth + 1 > s.stats.max_queue_depth) s.stats.max_queue_depth = depth + 1;
  return true;
}

bool LogWriter::push(TelemetryRecord telemetry) {
  State& s = *state_;
  std::lock_guard lock(s.mutex);
  const std::size_t depth = s.front.records() + s.held_records;
  if (s.dead || depth >= s.options.queue_capacity) {
    ++s.stats.refused;
    return false;
  }
  s.front.telemetry.push_back(std::move(telemetry));
  if (depth + 1 > s.stats.max_queue_depth) s.stats.max_queue_depth = depth + 1;
  return true;
}

bool LogWriter::push(Checkpoint checkpoint) {
  State& s = *state_;
  {
    std::lock_guard lock(s.mutex);
    if (s.dead) {
      ++s.stats.refused;
      return false;
    }
    s.front.mark =
        Buffer::Mark{std::move(checkpoint), s.front.events.size(), s.front.telemetry.size()};
  }
  s.wake.notify_one();
  return true;
}

void LogWriter::flush() {
  State& s = *state_;
  std::unique_lock lock(s.mutex);
  if (s.dead) return;
  const std::uint64_t ticket = ++s.flush_requested;
  s.wake.notify_one();
  s.done.wait(lock, [&s, ticket] { return s.flush_completed >= ticket; });
}

bool LogWriter::flush_for(std::chrono::milliseconds timeout) {
  State& s = *state_;
  std::unique_lock lock(s.mutex);
  if (s.dead) return true;
  const std::uint64_t ticket = ++s.flush_requested;
  s.wake.notify_one();
  return s.done.wait_for(lock, timeout, [&s, ticket] { return s.flush_completed >= ticket; });
}

LogWriter::Stats LogWriter::stats() const {
  std::lock_guard lock(state_->mutex);
  return state_->stats;
}

std::optional<std::string> LogWriter::error() const {
  std::lock_guard lock(state_->mutex);
  return state_->error;
}

}  // namespace gannet::storage
