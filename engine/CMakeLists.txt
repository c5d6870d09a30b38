# gannet::engine — Petri net model, executor, analyser, PNML/DOT. Depends on nothing of ours.
gannet_add_library(engine
  SOURCES
    src/net.cpp
    src/executor.cpp
    src/invariants.cpp
    src/analyser.cpp
    src/pnml.cpp
  PRIVATE_DEPS pugixml::pugixml
)
