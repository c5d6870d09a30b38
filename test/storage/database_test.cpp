#include "gannet/storage/database.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "temp_dir.hpp"

namespace gannet::storage {
namespace {

using test::event;
using test::raw_exec;
using test::raw_scalar;
using test::sample_plan;
using test::sample_run;
using test::telemetry_at;
using test::TempDir;

template <typename F>
StorageError expect_storage_error(F&& f) {
  try {
    f();
  } catch (const StorageError& e) {
    return e;
  }
  ADD_FAILURE() << "no StorageError thrown";
  return StorageError("", "");
}

TEST(Database, CreatesSchemaInWalModeAndReopens) {
  TempDir dir;
  const auto path = dir.file("log.db");
  {
    auto db = Database::open(path);
    EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
    EXPECT_EQ(db.path(), path);
    db.put_plan(sample_plan());
  }
  EXPECT_EQ(raw_scalar(path, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(raw_scalar(path, "SELECT group_concat(version) FROM schema_version"), "1,2");
  auto db = Database::open(path);
  EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
  ASSERT_TRUE(db.plan("sha256:abc"));
  // Reopening applies no migration twice.
  EXPECT_EQ(raw_scalar(path, "SELECT count(*) FROM schema_version"), "2");
}

// A vehicle creating its log while another process (gannet report, a test) opens the same
// fresh file: both must open it, neither may see "database is locked".
TEST(Database, ConnectionsOpeningAFreshFileAtOnceAllSucceed) {
  TempDir dir;
  constexpr int kFiles = 40, kOpeners = 4;
  for (int f = 0; f < kFiles; ++f) {
    const auto path = dir.file("race" + std::to_string(f) + ".db");
    std::vector<std::thread> openers;
    std::vector<std::string> errors(kOpeners);
    for (int i = 0; i < kOpeners; ++i) {
      openers.emplace_back([&, i] {
        try {
          auto db = Database::open(path);
          if (db.schema_version() != Database::kSchemaVersion) errors[i] = "wrong version";
        } catch (const StorageError& e) {
          errors[i] = e.what();
        }
      });
    }
    for (auto& t : openers) t.join();
    for (const auto& e : errors) EXPECT_EQ(e, "") << path;
  }
}

TEST(Database, RefusesNewerSchemaVersion) {
  TempDir dir;
  const auto path = dir.file("log.db");
  { Database::open(path); }
  raw_exec(path, "INSERT INTO schema_version VALUES (3, 0, 'from the future')");
  const auto e = expect_storage_error([&] { Database::open(path); });
  EXPECT_EQ(e.kind(), StorageError::Kind::NewerSchema);
  EXPECT_EQ(e.path(), path);
  EXPECT_NE(e.message().find("schema version 3 is newer than this build of Gannet supports (2)"),
            std::string::npos)
      << e.what();
  EXPECT_EQ(raw_scalar(path, "SELECT max(version) FROM schema_version"), "3");  // untouched
}

TEST(Database, RefusesAFileThatIsNotADatabase) {
  TempDir dir;
  const auto path = dir.file("notes.txt");
  const std::string text = "these are not the pages you are looking for\n";
  { std::ofstream(path) << text; }
  const auto e = expect_storage_error([&] { Database::open(path); });
  EXPECT_EQ(e.kind(), StorageError::Kind::NotADatabase);
  EXPECT_NE(e.message().find("not an SQLite database"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  std::ifstream in(path);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), text);  // untouched
}

TEST(Database, RefusesAnSqliteDatabaseThatIsNotGannets) {
  TempDir dir;
  const auto path = dir.file("other.db");
  raw_exec(path, "CREATE TABLE photos (id INTEGER PRIMARY KEY)");
  const auto e = expect_storage_error([&] { Database::open(path); });
  EXPECT_EQ(e.kind(), StorageError::Kind::NotADatabase);
  EXPECT_NE(e.message().find("not a Gannet one"), std::string::npos) << e.what();
  EXPECT_EQ(raw_scalar(path, "SELECT count(*) FROM sqlite_schema WHERE name = 'plans'"), "0");
}

TEST(Database, ReportsAPathThatCannotBeCreated) {
  TempDir dir;
  { std::ofstream(dir.file("file")) << "x"; }
  const auto path = dir.file("file") + "/log.db";  // a directory that is a file
  const auto e = expect_storage_error([&] { Database::open(path); });
  EXPECT_EQ(e.kind(), StorageError::Kind::CannotOpen);
  EXPECT_NE(std::string(e.what()).find("storage: " + path + ": cannot open"), std::string::npos)
      << e.what();
}

TEST(Database, PutPlanIsIdempotentByHash) {
  TempDir dir;
  auto db = Database::open(dir.file("log.db"));
  const auto first = sample_plan();
  db.put_plan(first);
  auto second = first;
  second.name = "renamed";
  second.stored_wall_ms += 5000;
  db.put_plan(second);
  db.put_plan(sample_plan("sha256:def"));
  EXPECT_EQ(db.plan("sha256:abc"), first);  // the first one is kept
  EXPECT_FALSE(db.plan("sha256:none"));
  const auto all = db.plans();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].hash, "sha256:abc");
  EXPECT_EQ(all[0].name, "harbour survey");
  EXPECT_EQ(all[0].stored_wall_ms, first.stored_wall_ms);
  EXPECT_TRUE(all[0].plan_json.empty());  // listing leaves the big fields out
  EXPECT_TRUE(all[0].net_pnml.empty());
}

TEST(Database, RunLifecycleAndUnfinishedRun) {
  TempDir dir;
  auto db = Database::open(dir.file("log.db"));
  db.put_plan(sample_plan());
  EXPECT_FALSE(db.unfinished_run());
  EXPECT_TRUE(db.runs().empty());

  auto r = sample_run();
  r.seed = std::numeric_limits<std::uint64_t>::max();  // survives the signed column
  r.outcome = "completed";                             // ignored: a new run is running
  r.ended_wall_ms = 5;
  const auto a = db.begin_run(r);
  const auto b = db.begin_run(sample_run());
  EXPECT_GT(b, a);
  const auto run_a = db.run(a);
  ASSERT_TRUE(run_a);
  EXPECT_EQ(run_a->id, a);
  EXPECT_EQ(run_a->plan_hash, "sha256:abc");
  EXPECT_EQ(run_a->vehicle, "delfim");
  EXPECT_EQ(run_a->config_json, R"({"rate_hz":50})");
  EXPECT_EQ(run_a->seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(run_a->started_wall_ms, 1700000001000);
  EXPECT_FALSE(run_a->ended_wall_ms);
  EXPECT_EQ(run_a->outcome, "running");

  EXPECT_EQ(db.unfinished_run()->id, b);  // the most recent
  db.end_run(b, "aborted", 1700000009000);
  EXPECT_EQ(db.run(b)->outcome, "aborted");
  EXPECT_EQ(db.run(b)->ended_wall_ms, 1700000009000);
  EXPECT_EQ(db.unfinished_run()->id, a);
  db.end_run(a, "completed", 1700000010000);
  EXPECT_FALSE(db.unfinished_run());
  const auto all = db.runs();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, a);
  EXPECT_EQ(all[1].id, b);
  EXPECT_FALSE(db.run(b + 100));
}

TEST(Database, RunErrorsAreClear) {
  TempDir dir;
  auto db = Database::open(dir.file("log.db"));
  auto e = expect_storage_error([&] { db.begin_run(sample_run("sha256:missing")); });
  EXPECT_EQ(e.kind(), StorageError::Kind::Constraint);
  EXPECT_NE(e.message().find("no such plan"), std::string::npos) << e.what();

  db.put_plan(sample_plan());
  const auto id = db.begin_run(sample_run());
  e = expect_storage_error([&] { db.end_run(id, "running", 1); });
  EXPECT_EQ(e.kind(), StorageError::Kind::InvalidArgument);
  e = expect_storage_error([&] { db.end_run(id, "exploded", 1); });
  EXPECT_EQ(e.kind(), StorageError::Kind::InvalidArgument);
  e = expect_storage_error([&] { db.end_run(id + 1, "failed", 1); });
  EXPECT_NE(e.message().find("no such run"), std::string::npos) << e.what();
  db.end_run(id, "failed", 1);
  e = expect_storage_error([&] { db.end_run(id, "completed", 2); });
  EXPECT_NE(e.message().find("already ended (failed)"), std::string::npos) << e.what();
  EXPECT_EQ(db.run(id)->outcome, "failed");
}

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_.put_plan(sample_plan());
    run_ = db_.begin_run(sample_run());
  }
  TempDir dir_;
  std::string path_ = dir_.file("log.db");
  Database db_ = Database::open(path_);
  std::int64_t run_ = 0;
};

TEST_F(BatchTest, StoresEventsTelemetryAndABinaryCheckpoint) {
  std::vector<EventRecord> events{event(1), event(2, "task"), event(3, "operator")};
  events[1].step = "";
  events[2].detail_json = std::string(100000, 'x');  // big text is fine
  std::vector<TelemetryRecord> telemetry{telemetry_at(0.0), telemetry_at(0.02)};
  telemetry[1].est_n_m = std::numeric_limits<double>::quiet_NaN();  // a diverged estimate
  Checkpoint checkpoint{3, 0.06, std::string("snap\0shot\xff\x00", 11)};
  db_.commit_batch(run_, events, telemetry, &checkpoint);

  EXPECT_EQ(db_.events_after(run_, 0, 100), events);
  const auto rows = db_.telemetry(run_, 0.0, 1.0, 100);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].est_n_m, 0.1);
  EXPECT_EQ(rows[0].cmd_stbd_n, 12.0);
  EXPECT_EQ(rows[0].step, "s1");
  EXPECT_TRUE(std::isnan(rows[1].est_n_m));
  EXPECT_EQ(rows[1].true_n_m, 0.02);
  EXPECT_EQ(db_.last_checkpoint(run_), checkpoint);
  EXPECT_EQ(db_.last_checkpoint(run_)->state.size(), 11u);
  EXPECT_EQ(db_.last_seq(run_), 3u);

  // A later checkpoint replaces the earlier one; an empty state is a valid blob.
  Checkpoint later{4, 0.08, ""};
  const std::vector<EventRecord> more{event(4)};
  db_.commit_batch(run_, more, {}, &later);
  EXPECT_EQ(db_.last_checkpoint(run_), later);
  EXPECT_EQ(raw_scalar(path_, "SELECT count(*) FROM checkpoints"), "1");
}

TEST_F(BatchTest, RecordsCanBeCommittedToAnEndedRun) {
  db_.end_run(run_, "completed", 2);
  const std::vector<EventRecord> events{event(1)};
  db_.commit_batch(run_, events, {}, nullptr);
  EXPECT_EQ(db_.last_seq(run_), 1u);
}

TEST_F(BatchTest, LastSeqIsZeroWithoutEventsAndCheckpointAtZeroIsAccepted) {
  EXPECT_EQ(db_.last_seq(run_), 0u);
  EXPECT_FALSE(db_.last_checkpoint(run_));
  const Checkpoint start{0, 0.0, "initial"};
  db_.commit_batch(run_, {}, {}, &start);
  EXPECT_EQ(db_.last_checkpoint(run_), start);
}

// The batch as it stands before the failing ones, to compare after each failure.
void expect_only_first_batch(const Database& db, std::int64_t run) {
  EXPECT_EQ(db.last_seq(run), 2u);
  EXPECT_EQ(db.events_after(run, 0, 100).size(), 2u);
  EXPECT_EQ(db.telemetry(run, -1e9, 1e9, 100).size(), 1u);
  ASSERT_TRUE(db.last_checkpoint(run));
  EXPECT_EQ(db.last_checkpoint(run)->state, "first");
}

TEST_F(BatchTest, ABatchBreakingSeqOrderMidwayCommitsNothing) {
  const std::vector<EventRecord> first{event(1), event(2)};
  const std::vector<TelemetryRecord> one{telemetry_at(0.0)};
  const Checkpoint cp1{2, 0.04, "first"};
  db_.commit_batch(run_, first, one, &cp1);

  // Events 3 and 4 are inserted before 4 repeats: the whole batch must roll back.
  const std::vector<EventRecord> bad{event(3), event(4), event(4), event(5)};
  const std::vector<TelemetryRecord> tel{telemetry_at(0.1), telemetry_at(0.2)};
  const Checkpoint cp2{5, 0.1, "second"};
  auto e = expect_storage_error([&] { db_.commit_batch(run_, bad, tel, &cp2); });
  EXPECT_EQ(e.kind(), StorageError::Kind::Constraint);
  EXPECT_NE(e.message().find("event seq 4 does not follow seq 4"), std::string::npos)
      << e.what();
  expect_only_first_batch(db_, run_);

  // A seq at or below the stored last seq (a duplicate from a bad resume) is refused too.
  const std::vector<EventRecord> replay{event(2)};
  e = expect_storage_error([&] { db_.commit_batch(run_, replay, {}, nullptr); });
  EXPECT_NE(e.message().find("event seq 2 does not follow seq 2"), std::string::npos);
  expect_only_first_batch(db_, run_);

  // The connection is still usable.
  const std::vector<EventRecord> good{event(3)};
  db_.commit_batch(run_, good, {}, nullptr);
  EXPECT_EQ(db_.last_seq(run_), 3u);
}

TEST_F(BatchTest, ACheckpointNotCoveringExactlyTheStoredEventsCommitsNothing) {
  const std::vector<EventRecord> first{event(1), event(2)};
  const std::vector<TelemetryRecord> one{telemetry_at(0.0)};
  const Checkpoint cp1{2, 0.04, "first"};
  db_.commit_batch(run_, first, one, &cp1);

  const std::vector<EventRecord> next{event(3), event(4)};
  for (std::uint64_t wrong : {3u, 5u}) {
    const Checkpoint cp{wrong, 0.1, "second"};
    const auto e = expect_storage_error([&] { db_.commit_batch(run_, next, one, &cp); });
    EXPECT_EQ(e.kind(), StorageError::Kind::Constraint);
    EXPECT_NE(e.message().find("checkpoint last_seq " + std::to_string(wrong) +
                               " differs from the last event seq 4"),
              std::string::npos)
        << e.what();
    expect_only_first_batch(db_, run_);
  }
}

TEST_F(BatchTest, AnInjectedFailureMidBatchCommitsNothing) {
  const std::vector<EventRecord> first{event(1), event(2)};
  const std::vector<TelemetryRecord> one{telemetry_at(0.0)};
  const Checkpoint cp1{2, 0.04, "first"};
  db_.commit_batch(run_, first, one, &cp1);

  // SQLite itself fails the second telemetry insert (after the events and one telemetry row
  // went in), then the checkpoint upsert, as a full disk or an I/O error would.
  raw_exec(path_,
           "CREATE TRIGGER boom BEFORE INSERT ON telemetry WHEN NEW.step = 'boom'"
           " BEGIN SELECT RAISE(ABORT, 'injected telemetry failure'); END;"
           "CREATE TRIGGER bang BEFORE UPDATE ON checkpoints WHEN CAST(NEW.state AS TEXT) = 'bang'"
           " BEGIN SELECT RAISE(ABORT, 'injected checkpoint failure'); END;");
  const std::vector<EventRecord> next{event(3), event(4)};
  std::vector<TelemetryRecord> tel{telemetry_at(0.1), telemetry_at(0.2)};
  tel[1].step = "boom";
  const Checkpoint cp2{4, 0.1, "second"};
  auto e = expect_storage_error([&] { db_.commit_batch(run_, next, tel, &cp2); });
  EXPECT_NE(e.message().find("injected telemetry failure"), std::string::npos) << e.what();
  expect_only_first_batch(db_, run_);

  tel[1].step = "s1";
  const Checkpoint cp3{4, 0.1, "bang"};
  e = expect_storage_error([&] { db_.commit_batch(run_, next, tel, &cp3); });
  EXPECT_NE(e.message().find("injected checkpoint failure"), std::string::npos) << e.what();
  expect_only_first_batch(db_, run_);

  db_.commit_batch(run_, next, tel, &cp2);
  EXPECT_EQ(db_.last_seq(run_), 4u);
  EXPECT_EQ(db_.last_checkpoint(run_)->state, "second");
}

TEST_F(BatchTest, ABatchForAnUnknownRunIsRefused) {
  const std::vector<EventRecord> events{event(1)};
  const auto e = expect_storage_error([&] { db_.commit_batch(run_ + 7, events, {}, nullptr); });
  EXPECT_EQ(e.kind(), StorageError::Kind::Constraint);
  EXPECT_NE(e.message().find("no such run"), std::string::npos) << e.what();
}

TEST_F(BatchTest, EventsAfterPaginatesInSeqOrderPerRun) {
  const auto other = db_.begin_run(sample_run());
  std::uint64_t seq = 0;
  for (int batch = 0; batch < 5; ++batch) {
    std::vector<EventRecord> events;
    for (int i = 0; i < 50; ++i) events.push_back(event(++seq));
    db_.commit_batch(run_, events, {}, nullptr);
    const std::vector<EventRecord> noise{event(static_cast<std::uint64_t>(batch) + 1, "other")};
    db_.commit_batch(other, noise, {}, nullptr);
  }
  std::vector<std::uint64_t> seen;
  std::uint64_t after = 0;
  int pages = 0;
  for (;;) {
    const auto page = db_.events_after(run_, after, 64);
    if (page.empty()) break;
    ++pages;
    EXPECT_LE(page.size(), 64u);
    for (const auto& e : page) {
      EXPECT_EQ(e.kind, "fired");
      seen.push_back(e.seq);
    }
    after = page.back().seq;
  }
  EXPECT_EQ(pages, 4);  // 64 + 64 + 64 + 58
  ASSERT_EQ(seen.size(), 250u);
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], i + 1);
  EXPECT_EQ(db_.events_after(run_, 100, 1).front(), event(101));
  EXPECT_TRUE(db_.events_after(run_, 250, 10).empty());
  EXPECT_TRUE(db_.events_after(run_, 0, 0).empty());
  EXPECT_EQ(db_.events_after(other, 0, 100).size(), 5u);
  EXPECT_EQ(db_.last_seq(other), 5u);
}

TEST_F(BatchTest, TelemetryRangeIsInclusiveOrderedAndPages) {
  std::vector<TelemetryRecord> rows;
  for (int i = 99; i >= 0; --i) rows.push_back(telemetry_at(0.5 * i));  // stored out of order
  db_.commit_batch(run_, {}, rows, nullptr);
  const auto range = db_.telemetry(run_, 10.0, 20.0, 1000);
  ASSERT_EQ(range.size(), 21u);  // 10.0, 10.5, ..., 20.0
  EXPECT_EQ(range.front().sim_time_s, 10.0);
  EXPECT_EQ(range.back().sim_time_s, 20.0);
  for (std::size_t i = 1; i < range.size(); ++i) {
    EXPECT_LT(range[i - 1].sim_time_s, range[i].sim_time_s);
  }
  EXPECT_EQ(db_.telemetry(run_, 10.0, 20.0, 5).size(), 5u);
  EXPECT_TRUE(db_.telemetry(run_, 60.0, 70.0, 5).empty());
  EXPECT_TRUE(db_.telemetry(run_ + 1, 0.0, 70.0, 5).empty());

  std::size_t total = 0;
  double from = 0.0;
  for (;;) {
    const auto page = db_.telemetry(run_, from, 1e9, 30);
    if (page.empty()) break;
    total += page.size();
    from = std::nextafter(page.back().sim_time_s, std::numeric_limits<double>::infinity());
  }
  EXPECT_EQ(total, 100u);
}

TEST_F(BatchTest, RewindDropsWhatTheLogHoldsPastTheCheckpoint) {
  const std::vector<EventRecord> first{event(1), event(2)};
  const std::vector<TelemetryRecord> tel{telemetry_at(0.02), telemetry_at(0.04)};
  const Checkpoint cp{2, 0.04, "cp"};
  db_.commit_batch(run_, first, tel, &cp);
  EXPECT_EQ(db_.rewind_to_checkpoint(run_), cp);  // nothing past it: nothing dropped
  EXPECT_EQ(db_.last_seq(run_), 2u);
  // A flush without checkpoint, then a crash.
  const std::vector<EventRecord> tail{event(3), event(4)};
  const std::vector<TelemetryRecord> tail_tel{telemetry_at(0.06)};
  db_.commit_batch(run_, tail, tail_tel, nullptr);
  EXPECT_EQ(db_.rewind_to_checkpoint(run_), cp);
  EXPECT_EQ(db_.last_seq(run_), 2u);
  EXPECT_EQ(db_.telemetry(run_, 0, 1, 10).size(), 2u);
  const auto other = db_.begin_run(sample_run());
  EXPECT_FALSE(db_.rewind_to_checkpoint(other));
}

TEST_F(BatchTest, AnotherConnectionReadsWhileThisOneWrites) {
  auto reader = Database::open(path_);
  const std::vector<EventRecord> first{event(1)};
  db_.commit_batch(run_, first, {}, nullptr);
  EXPECT_EQ(reader.last_seq(run_), 1u);
  EXPECT_EQ(reader.run(run_)->vehicle, "delfim");
}

}  // namespace
}  // namespace gannet::storage
