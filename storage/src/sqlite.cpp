#include "sqlite.hpp"

#include <cmath>
#include <limits>

namespace gannet::storage::sqlite {

StorageError::Kind kind_of(int code) noexcept {
  switch (code & 0xff) {
    case SQLITE_CANTOPEN: return StorageError::Kind::CannotOpen;
    case SQLITE_NOTADB: return StorageError::Kind::NotADatabase;
    case SQLITE_READONLY: return StorageError::Kind::ReadOnly;
    case SQLITE_FULL: return StorageError::Kind::Full;
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return StorageError::Kind::Busy;
    case SQLITE_CONSTRAINT: return StorageError::Kind::Constraint;
    default: return StorageError::Kind::Io;
  }
}

Connection::Connection(const std::string& path, int flags) : path_(path) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_EXRESCODE, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    const int errno_value = db_ != nullptr ? sqlite3_system_errno(db_) : 0;
    sqlite3_close(db_);
    db_ = nullptr;
    if (errno_value != 0) {
      message += " (errno " + std::to_string(errno_value) + ")";
    }
    throw StorageError(path_, "cannot open: " + message, kind_of(rc));
  }
}

Connection::~Connection() { sqlite3_close(db_); }

void Connection::exec(const char* sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &error);
  if (rc != SQLITE_OK) {
    std::string message = error != nullptr ? error : sqlite3_errstr(rc);
    sqlite3_free(error);
    throw StorageError(path_, message, kind_of(rc));
  }
}

void Connection::fail(int code, std::string_view context) const {
  std::string message(context);
  message += ": ";
  message += sqlite3_errmsg(db_);
  throw StorageError(path_, message, kind_of(code));
}

Statement::Statement(const Connection& connection, std::string_view sql)
    : connection_(&connection) {
  const int rc = sqlite3_prepare_v3(connection.get(), sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) {
    connection.fail(rc, "cannot prepare statement");
  }
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

void Statement::bind(int index, std::int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, index, value);
  if (rc != SQLITE_OK) connection_->fail(rc, "cannot bind");
}

void Statement::bind(int index, double value) {
  const int rc = std::isnan(value) ? sqlite3_bind_null(stmt_, index)
                                   : sqlite3_bind_double(stmt_, index, value);
  if (rc != SQLITE_OK) connection_->fail(rc, "cannot bind");
}

void Statement::bind_text(int index, std::string_view value) {
  // SQLITE_STATIC: every caller keeps the string alive until the statement is reset.
  const int rc = sqlite3_bind_text64(stmt_, index, value.data(), value.size(), SQLITE_STATIC,
                                     SQLITE_UTF8);
  if (rc != SQLITE_OK) connection_->fail(rc, "cannot bind");
}

void Statement::bind_blob(int index, std::string_view bytes) {
  // A zero-length blob must still be a blob, not NULL: pass a non-null pointer.
  static const char kEmpty = 0;
  const int rc = sqlite3_bind_blob64(stmt_, index, bytes.empty() ? &kEmpty : bytes.data(),
                                     bytes.size(), SQLITE_STATIC);
  if (rc != SQLITE_OK) connection_->fail(rc, "cannot bind");
}

void Statement::bind_null(int index) {
  const int rc = sqlite3_bind_null(stmt_, index);
  if (rc != SQLITE_OK) connection_->fail(rc, "cannot bind");
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  connection_->fail(rc, "statement failed");
}

void Statement::run_noexcept() noexcept {
  while (sqlite3_step(stmt_) == SQLITE_ROW) {
  }
  reset();
}

void Statement::reset() noexcept {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::int64_t Statement::column_int64(int index) const {
  return sqlite3_column_int64(stmt_, index);
}

double Statement::column_double(int index) const {
  if (sqlite3_column_type(stmt_, index) == SQLITE_NULL) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return sqlite3_column_double(stmt_, index);
}

bool Statement::column_is_null(int index) const {
  return sqlite3_column_type(stmt_, index) == SQLITE_NULL;
}

std::string Statement::column_text(int index) const {
  const auto* text = sqlite3_column_text(stmt_, index);
  const int size = sqlite3_column_bytes(stmt_, index);
  if (text == nullptr) return {};
  return {reinterpret_cast<const char*>(text), static_cast<std::size_t>(size)};
}

std::string Statement::column_blob(int index) const {
  const void* blob = sqlite3_column_blob(stmt_, index);
  const int size = sqlite3_column_bytes(stmt_, index);
  if (blob == nullptr) return {};
  return {static_cast<const char*>(blob), static_cast<std::size_t>(size)};
}

Transaction::Transaction(Statement& begin, Statement& commit, Statement& rollback)
    : commit_(commit), rollback_(rollback) {
  ResetGuard guard(begin);
  begin.run();
}

Transaction::~Transaction() {
  if (!done_) {
    rollback_.run_noexcept();
  }
}

void Transaction::commit() {
  ResetGuard guard(commit_);
  commit_.run();
  done_ = true;
}

}  // namespace gannet::storage::sqlite
