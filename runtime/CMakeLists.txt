# gannet::runtime — the onboard loop: sense, estimate, step the mission net, guide, control, actuate.
gannet_add_library(runtime
  SOURCES
    src/step_behaviour.cpp
    src/mission_runner.cpp
  PUBLIC_DEPS gannet::missions gannet::primitives gannet::tasks gannet::drivers gannet::engine
)
