#include "gannet/storage/database.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <thread>
#include <utility>

#include "schema.hpp"
#include "sqlite.hpp"

namespace gannet::storage {

static_assert(Database::kSchemaVersion == schema::kLatestVersion,
              "Database::kSchemaVersion must name the last migration");

StorageError::StorageError(std::string path, std::string message, Kind kind)
    : std::runtime_error("storage: " + path + ": " + message),
      path_(std::move(path)),
      message_(std::move(message)),
      kind_(kind) {}

namespace {

using sqlite::Connection;
using sqlite::ResetGuard;
using sqlite::Statement;
using sqlite::Transaction;
using Kind = StorageError::Kind;

std::int64_t now_wall_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Seeds and seqs are unsigned in the API and signed in SQLite: store the bits.
std::int64_t to_sql(std::uint64_t value) { return static_cast<std::int64_t>(value); }
std::uint64_t from_sql(std::int64_t value) { return static_cast<std::uint64_t>(value); }

std::int64_t limit_to_sql(std::size_t limit) {
  constexpr auto kMax = static_cast<std::size_t>(std::numeric_limits<std::int64_t>::max());
  return static_cast<std::int64_t>(limit > kMax ? kMax : limit);
}

bool valid_end_outcome(const std::string& outcome) {
  return outcome == "completed" || outcome == "aborted" || outcome == "failed";
}

constexpr int kOpenFlags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;

constexpr const char* kRunColumns =
    "id, plan_hash, vehicle, config_json, seed, started_wall_ms, ended_wall_ms, outcome";

// Sets the connection up and brings the file to the latest schema (one attempt).
int prepare_file_once(Connection& connection, const OpenOptions& options) {
  sqlite3* db = connection.get();
  const std::string& path = connection.path();
  if (sqlite3_db_readonly(db, "main") == 1) {
    throw StorageError(path, "database is read-only (check the file's permissions)",
                       Kind::ReadOnly);
  }
  connection.exec("PRAGMA foreign_keys = ON");
  {
    // The first statement that reads the file: a foreign file fails here with SQLITE_NOTADB.
    std::string mode;
    try {
      Statement journal(connection, "PRAGMA journal_mode = WAL");
      if (journal.step()) mode = journal.column_text(0);
    } catch (const StorageError& e) {
      if (e.kind() == Kind::NotADatabase) {
        throw StorageError(path, "not an SQLite database (" + e.message() + ")",
                           Kind::NotADatabase);
      }
      throw;
    }
    if (mode != "wal" && mode != "memory") {
      throw StorageError(path, "cannot switch to WAL journal mode (got '" + mode + "')",
                         Kind::Io);
    }
  }
  connection.exec(options.durability == Durability::Full ? "PRAGMA synchronous = FULL"
                                                         : "PRAGMA synchronous = NORMAL");

  Statement begin(connection, "BEGIN IMMEDIATE");
  Statement commit(connection, "COMMIT");
  Statement rollback(connection, "ROLLBACK");
  Transaction tx(begin, commit, rollback);
  bool has_version_table = false;
  std::int64_t other_tables = 0;
  {
    Statement tables(connection,
                     "SELECT name = 'schema_version' FROM sqlite_schema WHERE type = 'table'"
                     " AND name NOT LIKE 'sqlite_%'");
    while (tables.step()) {
      if (tables.column_int64(0) != 0) {
        has_version_table = true;
      } else {
        ++other_tables;
      }
    }
  }
  if (!has_version_table && other_tables > 0) {
    throw StorageError(path,
                       "an SQLite database but not a Gannet one (no schema_version table)",
                       Kind::NotADatabase);
  }
  connection.exec(schema::kVersionTable);
  int version = 0;
  {
    Statement read(connection, "SELECT COALESCE(MAX(version), 0) FROM schema_version");
    if (read.step()) version = static_cast<int>(read.column_int64(0));
  }
  if (version > schema::kLatestVersion) {
    throw StorageError(path,
                       "schema version " + std::to_string(version) +
                           " is newer than this build of Gannet supports (" +
                           std::to_string(schema::kLatestVersion) +
                           "); open it with a newer gannet",
                       Kind::NewerSchema);
  }
  if (version == schema::kLatestVersion) {
    return version;  // tx rolls back: nothing was written
  }
  Statement record(connection,
                   "INSERT INTO schema_version (version, applied_wall_ms, description)"
                   " VALUES (?, ?, ?)");
  for (const auto& migration : schema::kMigrations) {
    if (migration.version <= version) continue;
    try {
      connection.exec(migration.sql);
    } catch (const StorageError& e) {
      throw StorageError(path,
                         "migration to schema version " + std::to_string(migration.version) +
                             " failed: " + e.message(),
                         e.kind());
    }
    ResetGuard guard(record);
    record.bind(1, std::int64_t{migration.version});
    record.bind(2, now_wall_ms());
    record.bind_text(3, migration.description);
    record.run();
  }
  // Foreign keys can only be checked after the migrations ran (SQLite defers nothing in DDL).
  {
    Statement check(connection, "PRAGMA foreign_key_check");
    if (check.step()) {
      throw StorageError(path, "migration left dangling references (foreign_key_check)",
                         Kind::Constraint);
    }
  }
  tx.commit();
  return schema::kLatestVersion;
}

// Sets the connection up and brings the file to the latest schema. Runs before any statement
// is prepared, because statements name tables that migrations create.
//
// Two processes opening a fresh file at once (a vehicle starting while `gannet report` or a
// test polls the file) can both hold a read lock while one switches the journal to WAL or
// takes the write lock; SQLite then answers SQLITE_BUSY at once instead of calling the busy
// handler, since waiting could deadlock. One side backs off: the whole preparation is retried
// (its transaction rolled back) until the busy timeout has passed.
int prepare_file(Connection& connection, const OpenOptions& options) {
  sqlite3_busy_timeout(connection.get(), options.busy_timeout_ms);
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(std::max(options.busy_timeout_ms, 0));
  for (;;) {
    try {
      return prepare_file_once(connection, options);
    } catch (const StorageError& e) {
      if (e.kind() != Kind::Busy || std::chrono::steady_clock::now() >= give_up) throw;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

struct Database::Impl {
  Connection connection;
  int version;
  Statement begin, commit, rollback;
  Statement put_plan, get_plan, list_plans;
  Statement insert_run, end_run, get_run, list_runs, unfinished_run, run_exists;
  Statement insert_event, insert_telemetry, upsert_checkpoint, get_checkpoint;
  Statement events_after, telemetry_range, last_seq;
  Statement delete_events_after, delete_telemetry_after;

  Impl(const std::string& path, const OpenOptions& options)
      : connection(path, kOpenFlags),
        version(prepare_file(connection, options)),
        begin(connection, "BEGIN IMMEDIATE"),
        commit(connection, "COMMIT"),
        rollback(connection, "ROLLBACK"),
        put_plan(connection,
                 "INSERT INTO plans (hash, name, plan_json, net_pnml, stored_wall_ms)"
                 " VALUES (?, ?, ?, ?, ?) ON CONFLICT (hash) DO NOTHING"),
        get_plan(connection,
                 "SELECT hash, name, plan_json, net_pnml, stored_wall_ms FROM plans"
                 " WHERE hash = ?"),
        list_plans(connection,
                   "SELECT hash, name, stored_wall_ms FROM plans ORDER BY stored_wall_ms, hash"),
        insert_run(connection,
                   "INSERT INTO runs (plan_hash, vehicle, config_json, seed, started_wall_ms,"
                   " outcome) VALUES (?, ?, ?, ?, ?, 'running')"),
        end_run(connection,
                "UPDATE runs SET outcome = ?, ended_wall_ms = ? WHERE id = ?"
                " AND outcome = 'running'"),
        get_run(connection, std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?"),
        list_runs(connection, std::string("SELECT ") + kRunColumns + " FROM runs ORDER BY id"),
        unfinished_run(connection, std::string("SELECT ") + kRunColumns +
                                       " FROM runs WHERE outcome = 'running'"
                                       " ORDER BY id DESC LIMIT 1"),
        run_exists(connection, "SELECT outcome FROM runs WHERE id = ?"),
        insert_event(connection,
                     "INSERT INTO events (run, seq, sim_time_s, wall_ms, kind, name, step,"
                     " detail_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?)"),
        insert_telemetry(connection,
                         "INSERT INTO telemetry (run, sim_time_s, true_n_m, true_e_m,"
                         " true_heading_rad, true_speed_mps, est_n_m, est_e_m, est_heading_rad,"
                         " est_speed_mps, cmd_port_n, cmd_stbd_n, cross_track_m, step)"
                         " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
        upsert_checkpoint(connection,
                          "INSERT INTO checkpoints (run, last_seq, sim_time_s, state)"
                          " VALUES (?, ?, ?, ?) ON CONFLICT (run) DO UPDATE SET"
                          " last_seq = excluded.last_seq, sim_time_s = excluded.sim_time_s,"
                          " state = excluded.state"),
        get_checkpoint(connection,
                       "SELECT last_seq, sim_time_s, state FROM checkpoints WHERE run = ?"),
        events_after(connection,
                     "SELECT seq, sim_time_s, wall_ms, kind, name, step, detail_json"
                     " FROM events WHERE run = ? AND seq > ? ORDER BY seq LIMIT ?"),
        telemetry_range(connection,
                        "SELECT sim_time_s, true_n_m, true_e_m, true_heading_rad,"
                        " true_speed_mps, est_n_m, est_e_m, est_heading_rad, est_speed_mps,"
                        " cmd_port_n, cmd_stbd_n, cross_track_m, step FROM telemetry"
                        " WHERE run = ? AND sim_time_s >= ? AND sim_time_s <= ?"
                        " ORDER BY sim_time_s, rowid LIMIT ?"),
        last_seq(connection, "SELECT COALESCE(MAX(seq), 0) FROM events WHERE run = ?"),
        delete_events_after(connection, "DELETE FROM events WHERE run = ? AND seq > ?"),
        delete_telemetry_after(connection,
                               "DELETE FROM telemetry WHERE run = ? AND sim_time_s > ?") {}

  [[noreturn]] void fail(const std::string& message, Kind kind) const {
    throw StorageError(connection.path(), message, kind);
  }

  static RunRecord read_run(const Statement& s) {
    RunRecord r;
    r.id = s.column_int64(0);
    r.plan_hash = s.column_text(1);
    r.vehicle = s.column_text(2);
    r.config_json = s.column_text(3);
    r.seed = from_sql(s.column_int64(4));
    r.started_wall_ms = s.column_int64(5);
    if (!s.column_is_null(6)) r.ended_wall_ms = s.column_int64(6);
    r.outcome = s.column_text(7);
    return r;
  }

  std::optional<std::string> outcome_of(std::int64_t run) {
    ResetGuard guard(run_exists);
    run_exists.bind(1, run);
    if (!run_exists.step()) return std::nullopt;
    return run_exists.column_text(0);
  }

  std::uint64_t read_last_seq(std::int64_t run) {
    ResetGuard guard(last_seq);
    last_seq.bind(1, run);
    return last_seq.step() ? from_sql(last_seq.column_int64(0)) : 0;
  }

  std::optional<Checkpoint> read_checkpoint(std::int64_t run) {
    ResetGuard guard(get_checkpoint);
    get_checkpoint.bind(1, run);
    if (!get_checkpoint.step()) return std::nullopt;
    Checkpoint c;
    c.last_seq = from_sql(get_checkpoint.column_int64(0));
    c.sim_time_s = get_checkpoint.column_double(1);
    c.state = get_checkpoint.column_blob(2);
    return c;
  }
};

Database::Database(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;

Database Database::open(const std::string& path, const OpenOptions& options) {
  return Database(std::make_unique<Impl>(path, options));
}

const std::string& Database::path() const noexcept { return impl_->connection.path(); }

int Database::schema_version() const { return impl_->version; }

void Database::put_plan(const PlanRecord& plan) {
  auto& s = impl_->put_plan;
  ResetGuard guard(s);
  s.bind_text(1, plan.hash);
  s.bind_text(2, plan.name);
  s.bind_text(3, plan.plan_json);
  s.bind_text(4, plan.net_pnml);
  s.bind(5, plan.stored_wall_ms);
  s.run();
}

std::optional<PlanRecord> Database::plan(const std::string& hash) const {
  auto& s = impl_->get_plan;
  ResetGuard guard(s);
  s.bind_text(1, hash);
  if (!s.step()) return std::nullopt;
  return PlanRecord{s.column_text(0), s.column_text(1), s.column_text(2), s.column_text(3),
                    s.column_int64(4)};
}

std::vector<PlanRecord> Database::plans() const {
  auto& s = impl_->list_plans;
  ResetGuard guard(s);
  std::vector<PlanRecord> out;
  while (s.step()) {
    out.push_back(PlanRecord{s.column_text(0), s.column_text(1), {}, {}, s.column_int64(2)});
  }
  return out;
}

std::int64_t Database::begin_run(const RunRecord& run) {
  if (!plan(run.plan_hash)) {
    impl_->fail("cannot begin a run of plan '" + run.plan_hash +
                    "': no such plan is stored (put_plan first)",
                Kind::Constraint);
  }
  auto& s = impl_->insert_run;
  ResetGuard guard(s);
  s.bind_text(1, run.plan_hash);
  s.bind_text(2, run.vehicle);
  s.bind_text(3, run.config_json);
  s.bind(4, to_sql(run.seed));
  s.bind(5, run.started_wall_ms);
  s.run();
  return sqlite3_last_insert_rowid(impl_->connection.get());
}

void Database::end_run(std::int64_t run, const std::string& outcome, std::int64_t wall_ms) {
  if (!valid_end_outcome(outcome)) {
    impl_->fail("cannot end run " + std::to_string(run) + " as '" + outcome +
                    "': the outcome must be completed, aborted or failed",
                Kind::InvalidArgument);
  }
  auto& s = impl_->end_run;
  ResetGuard guard(s);
  s.bind_text(1, outcome);
  s.bind(2, wall_ms);
  s.bind(3, run);
  s.run();
  if (sqlite3_changes(impl_->connection.get()) == 0) {
    const auto current = impl_->outcome_of(run);
    impl_->fail(current ? "cannot end run " + std::to_string(run) + ": it has already ended (" +
                              *current + ")"
                        : "cannot end run " + std::to_string(run) + ": no such run",
                Kind::Constraint);
  }
}

std::optional<RunRecord> Database::run(std::int64_t id) const {
  auto& s = impl_->get_run;
  ResetGuard guard(s);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return Impl::read_run(s);
}

std::vector<RunRecord> Database::runs() const {
  auto& s = impl_->list_runs;
  ResetGuard guard(s);
  std::vector<RunRecord> out;
  while (s.step()) out.push_back(Impl::read_run(s));
  return out;
}

std::optional<RunRecord> Database::unfinished_run() const {
  auto& s = impl_->unfinished_run;
  ResetGuard guard(s);
  if (!s.step()) return std::nullopt;
  return Impl::read_run(s);
}

void Database::commit_batch(std::int64_t run, std::span<const EventRecord> events,
                            std::span<const TelemetryRecord> telemetry,
                            const Checkpoint* checkpoint) {
  Impl& d = *impl_;
  Transaction tx(d.begin, d.commit, d.rollback);
  if (!d.outcome_of(run)) {
    d.fail("cannot commit to run " + std::to_string(run) + ": no such run", Kind::Constraint);
  }
  std::uint64_t last = d.read_last_seq(run);
  for (const auto& e : events) {
    if (e.seq <= last || e.seq > static_cast<std::uint64_t>(
                                     std::numeric_limits<std::int64_t>::max())) {
      d.fail("run " + std::to_string(run) + ": event seq " + std::to_string(e.seq) +
                 " does not follow seq " + std::to_string(last) +
                 " (seqs must strictly increase)",
             Kind::Constraint);
    }
    auto& s = d.insert_event;
    ResetGuard guard(s);
    s.bind(1, run);
    s.bind(2, to_sql(e.seq));
    s.bind(3, e.sim_time_s);
    s.bind(4, e.wall_ms);
    s.bind_text(5, e.kind);
    s.bind_text(6, e.name);
    s.bind_text(7, e.step);
    s.bind_text(8, e.detail_json);
    s.run();
    last = e.seq;
  }
  for (const auto& t : telemetry) {
    auto& s = d.insert_telemetry;
    ResetGuard guard(s);
    s.bind(1, run);
    s.bind(2, t.sim_time_s);
    s.bind(3, t.true_n_m);
    s.bind(4, t.true_e_m);
    s.bind(5, t.true_heading_rad);
    s.bind(6, t.true_speed_mps);
    s.bind(7, t.est_n_m);
    s.bind(8, t.est_e_m);
    s.bind(9, t.est_heading_rad);
    s.bind(10, t.est_speed_mps);
    s.bind(11, t.cmd_port_n);
    s.bind(12, t.cmd_stbd_n);
    s.bind(13, t.cross_track_m);
    s.bind_text(14, t.step);
    s.run();
  }
  if (checkpoint != nullptr) {
    if (checkpoint->last_seq != last) {
      d.fail("run " + std::to_string(run) + ": checkpoint last_seq " +
                 std::to_string(checkpoint->last_seq) + " differs from the last event seq " +
                 std::to_string(last) + " (a checkpoint must cover exactly the stored events)",
             Kind::Constraint);
    }
    auto& s = d.upsert_checkpoint;
    ResetGuard guard(s);
    s.bind(1, run);
    s.bind(2, to_sql(checkpoint->last_seq));
    s.bind(3, checkpoint->sim_time_s);
    s.bind_blob(4, checkpoint->state);
    s.run();
  }
  tx.commit();
}

std::optional<Checkpoint> Database::last_checkpoint(std::int64_t run) const {
  return impl_->read_checkpoint(run);
}

std::vector<EventRecord> Database::events_after(std::int64_t run, std::uint64_t after_seq,
                                                std::size_t limit) const {
  auto& s = impl_->events_after;
  ResetGuard guard(s);
  s.bind(1, run);
  s.bind(2, to_sql(after_seq));
  s.bind(3, limit_to_sql(limit));
  std::vector<EventRecord> out;
  while (s.step()) {
    out.push_back(EventRecord{from_sql(s.column_int64(0)), s.column_double(1),
                              s.column_int64(2), s.column_text(3), s.column_text(4),
                              s.column_text(5), s.column_text(6)});
  }
  return out;
}

std::vector<TelemetryRecord> Database::telemetry(std::int64_t run, double from_s, double to_s,
                                                 std::size_t limit) const {
  auto& s = impl_->telemetry_range;
  ResetGuard guard(s);
  s.bind(1, run);
  s.bind(2, from_s);
  s.bind(3, to_s);
  s.bind(4, limit_to_sql(limit));
  std::vector<TelemetryRecord> out;
  while (s.step()) {
    TelemetryRecord t;
    t.sim_time_s = s.column_double(0);
    t.true_n_m = s.column_double(1);
    t.true_e_m = s.column_double(2);
    t.true_heading_rad = s.column_double(3);
    t.true_speed_mps = s.column_double(4);
    t.est_n_m = s.column_double(5);
    t.est_e_m = s.column_double(6);
    t.est_heading_rad = s.column_double(7);
    t.est_speed_mps = s.column_double(8);
    t.cmd_port_n = s.column_double(9);
    t.cmd_stbd_n = s.column_double(10);
    t.cross_track_m = s.column_double(11);
    t.step = s.column_text(12);
    out.push_back(std::move(t));
  }
  return out;
}

std::uint64_t Database::last_seq(std::int64_t run) const { return impl_->read_last_seq(run); }

std::optional<Checkpoint> Database::rewind_to_checkpoint(std::int64_t run) {
  Impl& d = *impl_;
  Transaction tx(d.begin, d.commit, d.rollback);
  auto checkpoint = d.read_checkpoint(run);
  if (!checkpoint) return std::nullopt;
  {
    ResetGuard guard(d.delete_events_after);
    d.delete_events_after.bind(1, run);
    d.delete_events_after.bind(2, to_sql(checkpoint->last_seq));
    d.delete_events_after.run();
  }
  {
    ResetGuard guard(d.delete_telemetry_after);
    d.delete_telemetry_after.bind(1, run);
    d.delete_telemetry_after.bind(2, checkpoint->sim_time_s);
    d.delete_telemetry_after.run();
  }
  tx.commit();
  return checkpoint;
}

}  // namespace gannet::storage
