#pragma once
// A fresh directory per test, removed afterwards, and raw-SQL helpers for setting up files the
// way an older build or another program would have written them.

#include <sqlite3.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "gannet/storage/database.hpp"

namespace gannet::storage::test {

class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "gannet-storage-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// Runs SQL on a raw connection (no Gannet code involved), failing the test on error.
inline void raw_exec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error != nullptr ? error : "";
  sqlite3_free(error);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << message;
}

/// The first column of the first row of `sql`, as text ("" if no row).
inline std::string raw_scalar(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) return "<cannot open>";
  sqlite3_stmt* stmt = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr) == SQLITE_OK &&
      sqlite3_step(stmt) == SQLITE_ROW && sqlite3_column_text(stmt, 0) != nullptr) {
    out = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return out;
}

inline PlanRecord sample_plan(const std::string& hash = "sha256:abc") {
  return PlanRecord{hash, "harbour survey", R"({"steps":[]})", "<pnml/>", 1700000000000};
}

inline RunRecord sample_run(const std::string& plan_hash = "sha256:abc") {
  RunRecord r;
  r.plan_hash = plan_hash;
  r.vehicle = "delfim";
  r.config_json = R"({"rate_hz":50})";
  r.seed = 42;
  r.started_wall_ms = 1700000001000;
  return r;
}

inline EventRecord event(std::uint64_t seq, const std::string& kind = "fired") {
  return EventRecord{seq, 0.02 * static_cast<double>(seq), 1700000000000 + static_cast<std::int64_t>(seq),
                     kind, "t" + std::to_string(seq), "s1", R"({"n":)" + std::to_string(seq) + "}"};
}

inline TelemetryRecord telemetry_at(double t) {
  TelemetryRecord r;
  r.sim_time_s = t;
  r.true_n_m = t;
  r.true_e_m = -t;
  r.true_heading_rad = 0.5;
  r.true_speed_mps = 1.5;
  r.est_n_m = t + 0.1;
  r.est_e_m = -t - 0.1;
  r.est_heading_rad = 0.51;
  r.est_speed_mps = 1.49;
  r.cmd_port_n = 10.0;
  r.cmd_stbd_n = 12.0;
  r.cross_track_m = 0.25;
  r.step = "s1";
  return r;
}

}  // namespace gannet::storage::test
