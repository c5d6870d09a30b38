gannet_add_test(cli_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json gannet::storage gannet_test_support)
add_dependencies(cli_test gannet)
target_compile_definitions(cli_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
gannet_add_test(run_command_test SOURCES run_command_test.cpp DEPS nlohmann_json::nlohmann_json LABELS integration TIMEOUT 120)
add_dependencies(run_command_test gannet)
target_compile_definitions(run_command_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
gannet_add_test(exchange_cli_test SOURCES exchange_cli_test.cpp DEPS nlohmann_json::nlohmann_json gannet::storage gannet_test_support
  LABELS integration TIMEOUT 180)
add_dependencies(exchange_cli_test gannet)
target_compile_definitions(exchange_cli_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
# gannet hil + gannet run --config on an slcan pty and an NMEA pty, the survey flown in real time
# (about 4 minutes), cross-track compared with gannet sim's.
find_package(SQLite3 REQUIRED)
gannet_add_test(hil_mission_test SOURCES hil_mission_test.cpp DEPS nlohmann_json::nlohmann_json SQLite::SQLite3 LABELS integration TIMEOUT 600
                COST 200)
add_dependencies(hil_mission_test gannet)
target_compile_definitions(hil_mission_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
