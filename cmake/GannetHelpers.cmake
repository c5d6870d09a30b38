# Helpers shared by every folder: one library target per folder, warnings, sanitizers.

add_library(gannet_warnings INTERFACE)
target_compile_options(gannet_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor)
# GCC 12 reports -Wrestrict false positives inside libstdc++ for `"literal" + std::string`
# at -O2/-O3 (GCC bug 105651, fixed in GCC 13).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(gannet_warnings INTERFACE -Wno-restrict)
endif()

add_library(gannet_sanitizers INTERFACE)
if(GANNET_SANITIZE)
  target_compile_options(gannet_sanitizers INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(gannet_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

# gannet_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates gannet_<name> with alias gannet::<name>; public headers in include/.
function(gannet_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(gannet_${name} STATIC ${ARG_SOURCES})
  add_library(gannet::${name} ALIAS gannet_${name})
  target_include_directories(gannet_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(gannet_${name}
    PUBLIC ${ARG_PUBLIC_DEPS} gannet_sanitizers
    PRIVATE ${ARG_PRIVATE_DEPS} gannet_warnings)
endfunction()

# gannet_add_test(<name> SOURCES ... [DEPS ...] [LABELS ...] [TIMEOUT s])
# One GoogleTest executable; each TEST becomes a ctest case carrying the labels.
function(gannet_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;COST" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # COST: the expected seconds of each of its tests. ctest starts the costliest first, so on a
  # clean clone (no CTestCostData yet) the long ones do not form a tail at the end of the run.
  if(NOT ARG_COST)
    set(ARG_COST 0)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main gannet_warnings)
  target_compile_definitions(${name} PRIVATE
    GANNET_SHARED_DIR="${GANNET_SHARED_DIR}" GANNET_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  include(GoogleTest)
  gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} COST ${ARG_COST}
    DISCOVERY_TIMEOUT 60)
  # The fast labels' executables, for the `fast_tests` target (the sanitizer pass builds only them).
  if("unit" IN_LIST ARG_LABELS OR "mcc" IN_LIST ARG_LABELS)
    set_property(GLOBAL APPEND PROPERTY GANNET_FAST_TESTS ${name})
  endif()
endfunction()

# gannet_add_bench(<name> SOURCES ... [DEPS ...])
function(gannet_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark gannet_warnings)
  target_compile_definitions(${name} PRIVATE GANNET_SHARED_DIR="${GANNET_SHARED_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()
