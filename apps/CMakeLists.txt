# The `gannet` command-line program: the only place concrete drivers are chosen and wired.
add_executable(gannet
  src/main.cpp
  src/net_commands.cpp
  src/vehicle_commands.cpp
  src/plan_commands.cpp
  src/exchange_commands.cpp
  src/sim_command.cpp
  src/serve.cpp
  src/shore_command.cpp
  src/run_command.cpp
  src/driver_commands.cpp
  src/hil_command.cpp
  src/fleet_command.cpp
  src/study_commands.cpp
)
target_include_directories(gannet PRIVATE src)
target_link_libraries(gannet PRIVATE
  gannet::engine gannet::drivers gannet::tasks gannet::missions gannet::runtime gannet::storage gannet::web
  CLI11::CLI11 nlohmann_json::nlohmann_json
  gannet_warnings gannet_sanitizers)
# The guidance studies of issue 4 (intercept, docking, survey), shared by the CLI and the
# scenario tests in test/tasks.
add_library(gannet_studies STATIC src/intercept_study.cpp src/dock_study.cpp src/survey_study.cpp)
target_include_directories(gannet_studies PUBLIC src)
target_link_libraries(gannet_studies PUBLIC gannet::tasks gannet::drivers PRIVATE gannet_warnings)
target_link_libraries(gannet PRIVATE gannet_studies)
