gannet_add_test(runner_test SOURCES runner_test.cpp DEPS gannet::runtime nlohmann_json::nlohmann_json LABELS scenario TIMEOUT 600)
