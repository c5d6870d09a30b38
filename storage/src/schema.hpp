#pragma once
// The schema history: every migration, in order. Migration N takes a database at version N-1
// to version N; a new database runs them all. Never edit a released migration: append one.

#include <array>

namespace gannet::storage::schema {

struct Migration {
  int version;
  const char* description;
  const char* sql;
};

/// Created outside the migrations, before them, so that even version 0 can be told apart from
/// a foreign SQLite database.
inline constexpr const char* kVersionTable =
    "CREATE TABLE IF NOT EXISTS schema_version ("
    " version INTEGER PRIMARY KEY NOT NULL,"
    " applied_wall_ms INTEGER NOT NULL,"
    " description TEXT NOT NULL)";

inline constexpr std::array<Migration, 2> kMigrations{{
    {1, "plans, runs, events, checkpoints",
     R"sql(
CREATE TABLE plans (
  hash TEXT PRIMARY KEY NOT NULL,
  name TEXT NOT NULL,
  plan_json TEXT NOT NULL,
  net_pnml TEXT NOT NULL,
  stored_wall_ms INTEGER NOT NULL
);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  plan_hash TEXT NOT NULL REFERENCES plans(hash),
  vehicle TEXT NOT NULL,
  config_json TEXT NOT NULL,
  seed INTEGER NOT NULL,
  started_wall_ms INTEGER NOT NULL,
  ended_wall_ms INTEGER,
  outcome TEXT NOT NULL CHECK (outcome IN ('running', 'completed', 'aborted', 'failed'))
);
CREATE TABLE events (
  run INTEGER NOT NULL REFERENCES runs(id),
  seq INTEGER NOT NULL,
  sim_time_s REAL NOT NULL,
  wall_ms INTEGER NOT NULL,
  kind TEXT NOT NULL,
  name TEXT NOT NULL,
  detail_json TEXT NOT NULL,
  PRIMARY KEY (run, seq)
) WITHOUT ROWID;
CREATE TABLE checkpoints (
  run INTEGER PRIMARY KEY NOT NULL REFERENCES runs(id),
  last_seq INTEGER NOT NULL,
  sim_time_s REAL NOT NULL,
  state BLOB NOT NULL
);
)sql"},
    {2, "events.step, telemetry, runs by outcome",
     R"sql(
ALTER TABLE events ADD COLUMN step TEXT NOT NULL DEFAULT '';
CREATE TABLE telemetry (
  run INTEGER NOT NULL REFERENCES runs(id),
  sim_time_s REAL NOT NULL,
  true_n_m REAL, true_e_m REAL, true_heading_rad REAL, true_speed_mps REAL,
  est_n_m REAL, est_e_m REAL, est_heading_rad REAL, est_speed_mps REAL,
  cmd_port_n REAL, cmd_stbd_n REAL,
  cross_track_m REAL,
  step TEXT NOT NULL
);
CREATE INDEX telemetry_by_run_time ON telemetry(run, sim_time_s);
CREATE INDEX runs_by_outcome ON runs(outcome, id);
)sql"},
}};

inline constexpr int kLatestVersion = kMigrations.back().version;

}  // namespace gannet::storage::schema
