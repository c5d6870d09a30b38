# gannet::runtime — the onboard loop: sense, estimate, step the mission net, guide, control,
# actuate (MissionRunner), and the onboard process as a service (Vehicle: plan store, control
# thread, run log, resume after a restart, live view for the API).
gannet_add_library(runtime
  SOURCES
    src/log_entry.cpp
    src/mission_runner.cpp
    src/vehicle.cpp
    src/driver_vehicle_io.cpp
  PUBLIC_DEPS gannet::missions gannet::primitives gannet::tasks gannet::drivers gannet::engine gannet::storage
  PRIVATE_DEPS nlohmann_json::nlohmann_json
)
