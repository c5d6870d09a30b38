#pragma once
// The run-log writer thread: the control loop pushes records, a background thread commits them
// to the database in batched transactions.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "gannet/storage/database.hpp"
#include "gannet/storage/records.hpp"

namespace gannet::storage {

/// Writes one run's events, telemetry and checkpoints on its own thread, so that the control
/// loop never waits on disk.
///
/// Consistency: records are committed only together with a checkpoint. Everything pushed
/// before a checkpoint, plus that checkpoint, goes into ONE transaction (Database::
/// commit_batch), so after a crash the database holds exactly the events up to the last
/// committed checkpoint's last_seq. Records pushed after the last checkpoint wait for a later
/// checkpoint, or for flush() or the destructor, which commit them without one.
///
/// Threads: push(), flush(), stats() and error() may be called from any thread (they take
/// one mutex, held by the writer only to swap buffers). The constructor blocks until the
/// writer has opened its database (start-up, not the loop).
class LogWriter {
 public:
  struct Options {
    /// The most events + telemetry rows held uncommitted (pushed, not yet committed). Space
    /// for this many is reserved up front in each buffer (three buffers), so push() never
    /// grows a vector; the memory is mostly virtual until used.
    std::size_t queue_capacity = 65536;
    Durability durability = Durability::Full;
  };

  /// Starts the writer thread, which opens its own Database connection to `db_path` and
  /// writes into run `run` (which must exist). If the database cannot be opened, error() says
  /// why and every push() returns false.
  LogWriter(std::string db_path, std::int64_t run, Options options);
  LogWriter(std::string db_path, std::int64_t run);
  /// Commits everything pushed (as flush()) and joins the writer thread.
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  /// Queues a record for the writer. Non-blocking apart from one short mutex; never allocates
  /// (the record, with its strings, is moved into reserved space: the only allocations are the
  /// caller's own, building the record's strings). Returns false, and keeps nothing, if the
  /// queue already holds queue_capacity uncommitted events + telemetry rows, or if the writer
  /// has no database (error()). The caller must then raise an alarm: nothing is dropped
  /// silently. Give a refused event's seq to the next event (seqs must strictly increase and
  /// the runtime's log should have no gaps).
  bool push(EventRecord event);
  bool push(TelemetryRecord telemetry);
  /// Marks a consistency point (see the class comment) and wakes the writer. Checkpoints do
  /// not count against queue_capacity, so one can always be pushed to drain a full queue;
  /// returns false only if the writer has no database. `checkpoint.last_seq` must equal the seq
  /// of the last event pushed (or the run's last stored seq if none was pushed), or the batch
  /// fails (error()).
  bool push(Checkpoint checkpoint);

  /// Blocks until every record pushed before the call is committed (or the commit failed:
  /// see error()). Not for the control loop.
  void flush();
  /// As flush(), giving up after `timeout`: returns false if it timed out.
  bool flush_for(std::chrono::milliseconds timeout);

  struct Stats {
    std::uint64_t batches = 0;      ///< transactions committed
    std::uint64_t events = 0;       ///< events committed
    std::uint64_t telemetry = 0;    ///< telemetry rows committed
    std::uint64_t checkpoints = 0;  ///< checkpoints committed (superseded ones not counted)
    std::uint64_t max_queue_depth = 0;  ///< most uncommitted events + telemetry seen
    double max_commit_ms = 0.0;     ///< longest commit_batch, wall time
    std::uint64_t refused = 0;      ///< pushes that returned false
    std::uint64_t failed_batches = 0;  ///< commits that failed (and will be retried)
  };
  Stats stats() const;
  /// The last write failure (the file could not be opened, disk full, a rule of commit_batch
  /// broken), if any: reported here, never thrown on the loop, and kept (not cleared by a
  /// later success; Stats::failed_batches counts them). A failed batch is kept and retried
  /// with the next checkpoint or flush; while it fails the queue fills and push() returns
  /// false. What the destructor's last attempt cannot commit is lost, and said so here.
  std::optional<std::string> error() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace gannet::storage
