find_package(SQLite3 REQUIRED)
gannet_add_test(storage_test
  SOURCES database_test.cpp migration_test.cpp log_writer_test.cpp crash_resume_test.cpp
  DEPS gannet::storage SQLite::SQLite3 gannet_test_support)
