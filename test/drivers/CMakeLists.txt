gannet_add_test(drivers_test
  SOURCES
    vehicle_definition_test.cpp
    simulated_vehicle_test.cpp
    simulated_sensors_test.cpp
  DEPS gannet::drivers gannet_test_support nlohmann_json::nlohmann_json
)

# `gannet vehicle-test` end to end: Morvarid at 2 × 60 N reaches the model's 1.185 m/s in 60 s
# (surge time constant ≈ 5 s), and a malformed --thrust is a usage error.
add_test(NAME cli.vehicle_test.reaches_equilibrium
  COMMAND gannet vehicle-test --vehicle morvarid --thrust 60,60 --duration 60 --json)
set_tests_properties(cli.vehicle_test.reaches_equilibrium PROPERTIES
  LABELS unit PASS_REGULAR_EXPRESSION "\"surge_mps\": 1\\.18[45]")
add_test(NAME cli.vehicle_test.rejects_bad_thrust COMMAND gannet vehicle-test --thrust 60)
set_tests_properties(cli.vehicle_test.rejects_bad_thrust PROPERTIES LABELS unit WILL_FAIL TRUE)
