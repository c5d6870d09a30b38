#pragma once
// The exception thrown by Database: which file, what went wrong, and a coarse kind.

#include <stdexcept>
#include <string>

namespace gannet::storage {

/// A failed storage operation. what() reads "storage: <path>: <message>". Thrown by Database
/// (start-up and module-edge code); LogWriter catches it on its thread and reports it through
/// LogWriter::error() instead.
class StorageError : public std::runtime_error {
 public:
  enum class Kind {
    CannotOpen,     ///< the file or its directory cannot be opened or created
    NotADatabase,   ///< the file exists but is not an SQLite database, or not a Gannet one
    NewerSchema,    ///< written by a newer Gannet: refuse rather than damage it
    ReadOnly,       ///< the database can only be opened read-only
    Full,           ///< disk or quota full
    Busy,           ///< locked by another connection beyond the busy timeout
    Constraint,     ///< a record breaks a rule (unknown run or plan, seq order, checkpoint seq)
    InvalidArgument,///< a bad argument (unknown outcome, ...)
    Io,             ///< any other SQLite or I/O failure
  };
  StorageError(std::string path, std::string message, Kind kind = Kind::Io);
  const std::string& path() const noexcept { return path_; }
  const std::string& message() const noexcept { return message_; }
  Kind kind() const noexcept { return kind_; }

 private:
  std::string path_;
  std::string message_;
  Kind kind_;
};

}  // namespace gannet::storage
