gannet_add_test(cli_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json gannet::storage gannet_test_support)
add_dependencies(cli_test gannet)
target_compile_definitions(cli_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
