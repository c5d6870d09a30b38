# The operator UI's CMake hook. The C++ build never needs npm: this only defines
#   GANNET_UI_DIST_DIR  where the built UI is (web/ui/dist; the server serves it from there)
#   gannet_ui           an optional target (not part of `all`) running scripts/build-ui.sh,
#                       defined only when npm is found.
# Include it from any CMakeLists that wants either; include_guard makes repeats harmless.
include_guard(GLOBAL)

set(GANNET_UI_SOURCE_DIR "${CMAKE_CURRENT_LIST_DIR}")
set(GANNET_UI_DIST_DIR "${CMAKE_CURRENT_LIST_DIR}/dist" CACHE PATH "Built operator UI (npm run build in web/ui)")

find_program(GANNET_NPM npm)
if(GANNET_NPM)
  add_custom_target(gannet_ui
    COMMAND "${CMAKE_CURRENT_LIST_DIR}/../../scripts/build-ui.sh"
    WORKING_DIRECTORY "${CMAKE_CURRENT_LIST_DIR}"
    COMMENT "Building the operator UI (npm ci + esbuild) into ${GANNET_UI_DIST_DIR}"
    USES_TERMINAL VERBATIM)
endif()
