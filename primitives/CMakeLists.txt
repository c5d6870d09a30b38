# gannet::primitives — vehicle primitives (REFERENCE.md §1): each kind's parameter schema, net
# template with typed transition roles, and composition (the system tasks it starts and the
# behaviour that turns their events into the step's outcome).
gannet_add_library(primitives
  SOURCES
    src/primitive.cpp
    src/path_behaviours.cpp
    src/station_behaviours.cpp
    src/target_behaviours.cpp
  PUBLIC_DEPS gannet::engine gannet::tasks
)
