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

# Real device drivers (issue 7). Integration tests run real peers (gpsd via gpsfake, python-can
# slcan) on loopback and skip with a message when a peer is not installed.
# gpsd_logs_test.cpp reads gpsd's regression logs in place from ${GANNET_SHARED_DIR}/gpsd-logs.
gannet_add_test(drivers_nmea_test
  SOURCES nmea_decoder_test.cpp gpsd_logs_test.cpp
  DEPS gannet::drivers gannet_test_support nlohmann_json::nlohmann_json
)

# `gannet nmea decode` end to end on a receiver log (counts written by hand in the .expected.json).
add_test(NAME cli.nmea_decode.summary
  COMMAND gannet nmea decode --json ${CMAKE_CURRENT_SOURCE_DIR}/data/doppler_vbw.nmea)
set_tests_properties(cli.nmea_decode.summary PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "\"summary\":{\"accepted\":8,\"rejected_checksum\":3,\"malformed\":3,\"unsupported\":0,")
add_test(NAME cli.nmea_decode.first_sentence
  COMMAND gannet nmea decode --json ${CMAKE_CURRENT_SOURCE_DIR}/data/trimble_heading.nmea)
set_tests_properties(cli.nmea_decode.first_sentence PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "^{\"line\":1,\"type\":\"GGA\",\"talker\":\"GP\",\"time\":\"10:15:44.000\",\"lat_deg\":59.956529722,\"lon_deg\":10.726370278,\"fix_quality\":4,")
add_test(NAME cli.nmea_decode.missing_file COMMAND gannet nmea decode /nonexistent.nmea)
set_tests_properties(cli.nmea_decode.missing_file PROPERTIES LABELS unit WILL_FAIL TRUE)
gannet_add_test(drivers_can_test
  SOURCES can_bus_test.cpp
  DEPS gannet::drivers gannet_test_support
)
gannet_add_test(drivers_can_integration_test
  SOURCES can_integration_test.cpp
  DEPS gannet::drivers nlohmann_json::nlohmann_json
  LABELS integration TIMEOUT 120
)
gannet_add_test(drivers_actuator_test
  SOURCES actuator_protocol_test.cpp thruster_node_test.cpp
  DEPS gannet::drivers gannet_test_support
)
# gannet hil's boat: NMEA encoder round trips, thruster nodes on CAN driving the model, the
# sensors' text read back by the onboard decoder (loopback bus, fake clock).
gannet_add_test(drivers_hil_test
  SOURCES hil_boat_test.cpp
  DEPS gannet::drivers
)
gannet_add_test(drivers_nav_test
  SOURCES nmea_samples_test.cpp driver_set_test.cpp nav_health_test.cpp
  DEPS gannet::drivers gannet_test_support
)
gannet_add_test(drivers_nav_integration_test
  SOURCES nav_integration_test.cpp
  DEPS gannet::drivers
  LABELS integration TIMEOUT 120
)

# `gannet drivers` end to end on a bench config: two replayed NMEA logs and the actuator bus with
# simulated thruster nodes (loopback). The final status must show every fix of the 12 s track,
# the 7 Doppler samples of the log, and healthy actuators with status from both nodes.
set(GANNET_DRIVERS_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
configure_file(data/bench_config.json.in ${CMAKE_CURRENT_BINARY_DIR}/bench_config.json @ONLY)
add_test(NAME cli.drivers.bench_config
  COMMAND gannet drivers --config ${CMAKE_CURRENT_BINARY_DIR}/bench_config.json --duration 2.5 --json)
set_tests_properties(cli.drivers.bench_config PROPERTIES LABELS integration PASS_REGULAR_EXPRESSION
  "\"final\":true.*\"name\":\"gnss\".*\"state\":\"finished\",\"fixes\":12,.*\"name\":\"dvl\".*\"dopplers\":7,.*\"name\":\"thrusters\".*\"state\":\"active\",\"health\":\"ok\"")
add_test(NAME cli.drivers.bad_config COMMAND gannet drivers --config ${CMAKE_CURRENT_SOURCE_DIR}/data/ublox_m8n.expected.json)
set_tests_properties(cli.drivers.bad_config PROPERTIES LABELS unit WILL_FAIL TRUE)

# Fuzz smoke run of the NMEA and slcan decoders (fuzz/nmea_fuzz.cpp, clang+libFuzzer+ASan+UBSan), 20 s.
add_test(NAME Fuzz.NmeaAndSlcanDecoders COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_nmea_fuzz.sh 10)
set_tests_properties(Fuzz.NmeaAndSlcanDecoders PROPERTIES LABELS fuzz TIMEOUT 900 COST 45)
