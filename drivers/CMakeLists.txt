# gannet::drivers: the simulated vehicle and sensors (real device drivers arrive later).
# The built-in vehicle definitions are the JSON files in vehicles/, embedded at configure
# time so that `--vehicle morvarid` works from any directory; users copy and edit the files.
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)
set(GANNET_VEHICLE_FILES morvarid delfim otter)
set(GANNET_BUILTIN_VEHICLES_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_vehicles.cpp)
set(builtin_entries "")
foreach(v IN LISTS GANNET_VEHICLE_FILES)
  set(json_path ${CMAKE_CURRENT_SOURCE_DIR}/vehicles/${v}.json)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${json_path})
  file(READ ${json_path} json_text)
  string(APPEND builtin_entries
    "    {\"${v}\", \"drivers/vehicles/${v}.json\", R\"gannet_json(${json_text})gannet_json\"},\n")
endforeach()
configure_file(src/builtin_vehicles.cpp.in ${GANNET_BUILTIN_VEHICLES_CPP} @ONLY)

gannet_add_library(drivers
  SOURCES
    src/vehicle_definition.cpp
    src/simulated_vehicle.cpp
    src/simulated_sensors.cpp
    ${GANNET_BUILTIN_VEHICLES_CPP}
    # real device drivers (issue 7)
    src/nmea_decoder.cpp
    src/device_uri.cpp
    src/driver_io.cpp
    src/can_bus.cpp
    src/slcan.cpp
    src/socketcan.cpp
    src/actuator_protocol.cpp
    src/thruster_node.cpp
    src/actuator_task.cpp
    src/nmea_samples.cpp
    src/nav_source.cpp
    src/nav_health.cpp
    src/driver_set.cpp
    # hardware in the loop (gannet hil)
    src/nmea_encoder.cpp
    src/hil_boat.cpp
  # Real drivers are system tasks (tasks/system_task.hpp): drivers -> tasks (math only), no cycle.
  PUBLIC_DEPS gannet::math gannet::tasks
  PRIVATE_DEPS nlohmann_json::nlohmann_json Boost::headers Threads::Threads
)
target_include_directories(gannet_drivers PRIVATE src)
