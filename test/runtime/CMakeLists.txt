gannet_add_test(runner_test SOURCES runner_test.cpp DEPS gannet::runtime nlohmann_json::nlohmann_json LABELS scenario TIMEOUT 600)
gannet_add_test(vehicle_test SOURCES vehicle_test.cpp DEPS gannet::runtime gannet::storage LABELS integration TIMEOUT 300)
gannet_add_test(vehicle_io_test SOURCES vehicle_io_test.cpp DEPS gannet::runtime gannet::storage LABELS integration TIMEOUT 300)
gannet_add_test(primitives_loop_test SOURCES primitives_loop_test.cpp DEPS gannet::runtime nlohmann_json::nlohmann_json LABELS scenario TIMEOUT 900)
