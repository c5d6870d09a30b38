# gannet::storage — the run log in SQLite: plans, runs, events, telemetry, checkpoints; the
# writer thread. sqlite3.h stays private to src/.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
gannet_add_library(storage
  SOURCES
    src/sqlite.cpp
    src/database.cpp
    src/log_writer.cpp
  PRIVATE_DEPS SQLite::SQLite3 Threads::Threads
)
