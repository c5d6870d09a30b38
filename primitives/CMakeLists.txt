# gannet::primitives — vehicle primitives: parameter schemas and net templates (REFERENCE.md §1).
gannet_add_library(primitives
  SOURCES src/primitive.cpp
  PUBLIC_DEPS gannet::engine
)
