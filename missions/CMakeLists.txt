# gannet::missions — JSON plans: parse, validate, expand, compile to a Petri net, verify.
# Debian ships GeographicLib's find module outside CMake's default module path.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
gannet_add_library(missions
  SOURCES
    src/survey_grid.cpp
    src/json_reader.cpp
    src/plan_parser.cpp
    src/compiler.cpp
    src/skeleton.cpp
    src/checker.cpp
    src/report_json.cpp
    src/primitive_reference.cpp
    src/qgc_plan.cpp
  PUBLIC_DEPS gannet::engine gannet::primitives gannet::math nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${GeographicLib_LIBRARIES}
)
target_include_directories(gannet_missions PRIVATE ${GeographicLib_INCLUDE_DIRS})
