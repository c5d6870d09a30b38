#include "gannet/storage/database.hpp"

#include <gtest/gtest.h>

#include "temp_dir.hpp"

namespace gannet::storage {
namespace {

using test::raw_exec;
using test::raw_scalar;
using test::TempDir;

// The DDL of schema version 1 exactly as the first release wrote it (kept here on purpose,
// independent of storage/src/schema.hpp, so that editing a released migration is caught).
constexpr const char* kVersion1 = R"sql(
CREATE TABLE schema_version (
  version INTEGER PRIMARY KEY NOT NULL, applied_wall_ms INTEGER NOT NULL,
  description TEXT NOT NULL);
INSERT INTO schema_version VALUES (1, 1690000000000, 'plans, runs, events, checkpoints');
CREATE TABLE plans (
  hash TEXT PRIMARY KEY NOT NULL, name TEXT NOT NULL, plan_json TEXT NOT NULL,
  net_pnml TEXT NOT NULL, stored_wall_ms INTEGER NOT NULL);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY AUTOINCREMENT, plan_hash TEXT NOT NULL REFERENCES plans(hash),
  vehicle TEXT NOT NULL, config_json TEXT NOT NULL, seed INTEGER NOT NULL,
  started_wall_ms INTEGER NOT NULL, ended_wall_ms INTEGER,
  outcome TEXT NOT NULL CHECK (outcome IN ('running', 'completed', 'aborted', 'failed')));
CREATE TABLE events (
  run INTEGER NOT NULL REFERENCES runs(id), seq INTEGER NOT NULL, sim_time_s REAL NOT NULL,
  wall_ms INTEGER NOT NULL, kind TEXT NOT NULL, name TEXT NOT NULL, detail_json TEXT NOT NULL,
  PRIMARY KEY (run, seq)) WITHOUT ROWID;
CREATE TABLE checkpoints (
  run INTEGER PRIMARY KEY NOT NULL REFERENCES runs(id), last_seq INTEGER NOT NULL,
  sim_time_s REAL NOT NULL, state BLOB NOT NULL);
INSERT INTO plans VALUES ('sha256:old', 'old plan', '{}', '<pnml/>', 1690000000000);
INSERT INTO runs (plan_hash, vehicle, config_json, seed, started_wall_ms, outcome)
  VALUES ('sha256:old', 'delfim', '{}', 7, 1690000001000, 'running');
INSERT INTO events VALUES (1, 1, 0.5, 1690000001500, 'fired', 'start', '{}');
INSERT INTO events VALUES (1, 2, 1.0, 1690000002000, 'task', 'goto.done', '{"d":1}');
INSERT INTO checkpoints VALUES (1, 2, 1.0, X'00FF10');
)sql";

TEST(Migration, UpgradesAVersion1FileKeepingItsData) {
  TempDir dir;
  const auto path = dir.file("v1.db");
  raw_exec(path, kVersion1);

  auto db = Database::open(path);
  EXPECT_EQ(db.schema_version(), 2);
  EXPECT_EQ(raw_scalar(path, "SELECT group_concat(version) FROM schema_version"), "1,2");

  ASSERT_TRUE(db.plan("sha256:old"));
  EXPECT_EQ(db.plan("sha256:old")->name, "old plan");
  const auto run = db.unfinished_run();
  ASSERT_TRUE(run);
  EXPECT_EQ(run->id, 1);
  EXPECT_EQ(run->seed, 7u);

  const auto events = db.events_after(1, 0, 10);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].name, "start");
  EXPECT_EQ(events[0].step, "");  // the column added by version 2 defaults to empty
  EXPECT_EQ(events[1].detail_json, R"({"d":1})");
  const auto checkpoint = db.last_checkpoint(1);
  ASSERT_TRUE(checkpoint);
  EXPECT_EQ(checkpoint->last_seq, 2u);
  EXPECT_EQ(checkpoint->state, std::string("\x00\xff\x10", 3));

  // What version 2 added works on the migrated file, and the old run continues.
  const std::vector<EventRecord> more{{3, 1.5, 1690000003000, "resumed", "resume", "s1", "{}"}};
  TelemetryRecord t;
  t.sim_time_s = 1.5;
  t.step = "s1";
  const std::vector<TelemetryRecord> tel{t};
  const Checkpoint next{3, 1.5, "v2"};
  db.commit_batch(1, more, tel, &next);
  EXPECT_EQ(db.events_after(1, 2, 10).front().step, "s1");
  EXPECT_EQ(db.telemetry(1, 0.0, 2.0, 10).size(), 1u);
  EXPECT_EQ(raw_scalar(path, "PRAGMA integrity_check"), "ok");
}

TEST(Migration, AFreshFileAndAMigratedFileHaveTheSameSchema) {
  TempDir dir;
  const auto fresh = dir.file("fresh.db");
  const auto old = dir.file("old.db");
  { Database::open(fresh); }
  raw_exec(old, kVersion1);
  { Database::open(old); }
  // Compare column lists and indexes (the DDL text differs: ALTER TABLE vs CREATE TABLE).
  const std::string columns =
      "SELECT group_concat(m.name || '.' || p.name || ':' || p.type || ':' || p.\"notnull\", ' ')"
      " FROM sqlite_schema m, pragma_table_info(m.name) p WHERE m.type = 'table'"
      " AND m.name NOT LIKE 'sqlite_%' AND m.name != 'schema_version'"
      " ORDER BY m.name, p.cid";
  const std::string indexes =
      "SELECT group_concat(name, ' ') FROM (SELECT name FROM sqlite_schema WHERE type = 'index'"
      " ORDER BY name)";
  EXPECT_EQ(raw_scalar(fresh, columns), raw_scalar(old, columns));
  EXPECT_EQ(raw_scalar(fresh, indexes), raw_scalar(old, indexes));
  EXPECT_FALSE(raw_scalar(fresh, columns).empty());
}

}  // namespace
}  // namespace gannet::storage
