#pragma once
// The run log: one SQLite connection to a Gannet database (plans, runs, events, telemetry,
// checkpoints).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gannet/storage/records.hpp"
#include "gannet/storage/storage_error.hpp"

namespace gannet::storage {

/// How hard a commit tries to survive power loss (SQLite `PRAGMA synchronous` in WAL mode).
enum class Durability {
  /// fsync on every commit: a committed batch survives power loss. The default.
  Full,
  /// fsync only at WAL checkpoints: survives a process crash (kill -9) exactly, but power loss
  /// may roll back the last commits (the log stays consistent: checkpoint and its events go
  /// together). Several times faster per commit.
  Normal,
};

/// Options of Database::open.
struct OpenOptions {
  Durability durability = Durability::Full;
  /// How long a write waits for another connection's write lock before failing with
  /// StorageError::Kind::Busy.
  int busy_timeout_ms = 5000;
};

/// One connection to a Gannet run-log database.
///
/// Open it on the thread that uses it and use it from one thread at a time (it may be moved
/// between threads). Several connections (the runtime, its LogWriter, the web server, another
/// process) may use the same file: it is in WAL mode, so readers never block the writer.
/// Every statement is prepared once at open. Every method may throw StorageError; none is
/// meant for the real-time loop (that is LogWriter's job).
class Database {
 public:
  /// The schema version this build writes; open() migrates older files up to it.
  static constexpr int kSchemaVersion = 2;

  /// Opens or creates the database at `path` and migrates it to kSchemaVersion, in WAL mode
  /// with foreign keys on. Throws StorageError with a clear message (and kind) when the file
  /// cannot be opened or created, is not an SQLite or Gannet database, was written by a newer
  /// schema, or is read-only.
  static Database open(const std::string& path, const OpenOptions& options = {});

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  const std::string& path() const noexcept;
  /// The schema version of the open file (kSchemaVersion after open()).
  int schema_version() const;

  /// Stores a plan; does nothing if a plan with this hash is already stored (the first
  /// stored_wall_ms is kept).
  void put_plan(const PlanRecord& plan);
  std::optional<PlanRecord> plan(const std::string& hash) const;
  /// Every stored plan ordered by stored_wall_ms then hash, WITHOUT the big fields:
  /// plan_json and net_pnml are empty (fetch one with plan()).
  std::vector<PlanRecord> plans() const;

  /// Starts a run of a stored plan and returns its id (ids increase and are never reused).
  /// `run.id`, `run.ended_wall_ms` and `run.outcome` are ignored: a new run is "running".
  /// Throws StorageError (Constraint) if the plan is not stored.
  std::int64_t begin_run(const RunRecord& run);
  /// Ends a running run with `outcome` "completed", "aborted" or "failed". Throws StorageError
  /// if the outcome is not one of these (InvalidArgument), the run does not exist or has
  /// already ended (Constraint). Records may still be committed to an ended run (a LogWriter
  /// flushing after end_run).
  void end_run(std::int64_t run, const std::string& outcome, std::int64_t wall_ms);
  std::optional<RunRecord> run(std::int64_t id) const;
  /// Every run, by increasing id.
  std::vector<RunRecord> runs() const;
  /// The most recent run still "running": the one to resume after a crash or kill -9.
  std::optional<RunRecord> unfinished_run() const;

  /// Writes, in ONE transaction: events, telemetry and (optionally) a checkpoint. This is how
  /// the log stays consistent after a crash: a checkpoint is committed together with exactly
  /// the events up to its last_seq, so resuming from it loses nothing and duplicates nothing.
  ///
  /// Rules, checked inside the transaction (a breach throws StorageError Constraint and
  /// commits nothing of the batch): the run exists; event seqs strictly increase, starting
  /// above last_seq(run); `checkpoint->last_seq` equals the run's last seq after the batch's
  /// events (the checkpoint covers exactly the events stored). Any failure rolls the whole
  /// batch back.
  void commit_batch(std::int64_t run, std::span<const EventRecord> events,
                    std::span<const TelemetryRecord> telemetry, const Checkpoint* checkpoint);
  /// The run's latest checkpoint (the only one kept), if any.
  std::optional<Checkpoint> last_checkpoint(std::int64_t run) const;

  /// Up to `limit` events of `run` with seq > after_seq, by increasing seq. To page on, pass the
  /// last returned seq. This is what the shore station mirrors by.
  std::vector<EventRecord> events_after(std::int64_t run, std::uint64_t after_seq,
                                        std::size_t limit) const;
  /// Up to `limit` telemetry rows of `run` with from_s <= sim_time_s <= to_s, by increasing
  /// time (then insertion order). To page on, pass
  /// from_s = std::nextafter(last.sim_time_s, INFINITY).
  std::vector<TelemetryRecord> telemetry(std::int64_t run, double from_s, double to_s,
                                         std::size_t limit) const;
  /// The run's highest stored event seq; 0 if it has none.
  std::uint64_t last_seq(std::int64_t run) const;

  /// The checkpoint to resume `run` from, after dropping anything the log holds past it:
  /// events with seq > its last_seq and telemetry later than its sim_time_s (both exist only
  /// if records were committed without a checkpoint, by LogWriter::flush() or an orderly
  /// shutdown, before the crash). Returns nullopt (and drops nothing) if the run has no
  /// checkpoint. One transaction. Added for the runtime's resume path.
  std::optional<Checkpoint> rewind_to_checkpoint(std::int64_t run);

 private:
  struct Impl;
  explicit Database(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gannet::storage
