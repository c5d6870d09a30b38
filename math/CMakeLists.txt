# gannet::math: Eigen typedefs, angles, NED frames, the manoeuvring model equations,
# vehicle signal types, seeded random numbers and the statistics the filters need.
# WGS-84 <-> local NED goes through GeographicLib (private); Debian ships its find module
# outside CMake's default module path.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
gannet_add_library(math
  SOURCES
    src/diagnostic.cpp
    src/statistics.cpp
    src/geodesy.cpp
    src/energy.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS ${GeographicLib_LIBRARIES}
)
