gannet_add_test(drivers_test
  SOURCES
    vehicle_definition_test.cpp
    simulated_vehicle_test.cpp
    simulated_sensors_test.cpp
  DEPS gannet::drivers gannet_test_support nlohmann_json::nlohmann_json
)
