# gannet::math: Eigen typedefs, angles, NED frames, the manoeuvring model equations,
# vehicle signal types, seeded random numbers and the statistics the filters need.
gannet_add_library(math
  SOURCES
    src/diagnostic.cpp
    src/statistics.cpp
  PUBLIC_DEPS Eigen3::Eigen
)
