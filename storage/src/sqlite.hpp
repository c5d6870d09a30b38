#pragma once
// Private RAII wrappers over the SQLite C API: connection, prepared statement, transaction.
// Only storage/src includes sqlite3.h.

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "gannet/storage/storage_error.hpp"

namespace gannet::storage::sqlite {

/// Maps an SQLite (extended) result code to our error kind.
StorageError::Kind kind_of(int code) noexcept;

/// An owned sqlite3 connection; closes on destruction.
class Connection {
 public:
  Connection(const std::string& path, int flags);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* get() const noexcept { return db_; }
  const std::string& path() const noexcept { return path_; }
  /// Runs one or more statements with no result rows (DDL, pragmas).
  void exec(const char* sql);
  /// Throws StorageError for the connection's current error, prefixed by `context`.
  [[noreturn]] void fail(int code, std::string_view context) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

/// A statement prepared once and reused: bind, step, read columns, reset.
class Statement {
 public:
  Statement(const Connection& connection, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int index, std::int64_t value);
  void bind(int index, double value);  // NaN binds as NULL (SQLite would do so anyway)
  void bind_text(int index, std::string_view value);
  void bind_blob(int index, std::string_view bytes);
  void bind_null(int index);
  /// Steps once: true if a row is available, false when done. Throws StorageError.
  bool step();
  /// Steps a statement that returns no rows.
  void run() { while (step()) {} }
  /// Steps to completion ignoring any error, then resets (for ROLLBACK in destructors).
  void run_noexcept() noexcept;
  /// Resets and clears bindings; never throws.
  void reset() noexcept;

  std::int64_t column_int64(int index) const;
  double column_double(int index) const;  // NULL reads as NaN
  bool column_is_null(int index) const;
  std::string column_text(int index) const;
  std::string column_blob(int index) const;

 private:
  const Connection* connection_;
  sqlite3_stmt* stmt_ = nullptr;
};

/// Resets a statement when leaving a scope, so a throwing step never leaves it mid-execution.
class ResetGuard {
 public:
  explicit ResetGuard(Statement& statement) noexcept : statement_(statement) {}
  ~ResetGuard() { statement_.reset(); }
  ResetGuard(const ResetGuard&) = delete;
  ResetGuard& operator=(const ResetGuard&) = delete;

 private:
  Statement& statement_;
};

/// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless commit() was called.
class Transaction {
 public:
  Transaction(Statement& begin, Statement& commit, Statement& rollback);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Statement& commit_;
  Statement& rollback_;
  bool done_ = false;
};

}  // namespace gannet::storage::sqlite
