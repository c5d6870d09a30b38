# The `gannet` command-line program: the only place concrete drivers are chosen and wired.
add_executable(gannet
  src/main.cpp
  src/net_commands.cpp
  src/vehicle_commands.cpp
  src/plan_commands.cpp
)
target_include_directories(gannet PRIVATE src)
target_link_libraries(gannet PRIVATE
  gannet::engine gannet::drivers gannet::tasks gannet::missions
  CLI11::CLI11 nlohmann_json::nlohmann_json
  gannet_warnings gannet_sanitizers)
