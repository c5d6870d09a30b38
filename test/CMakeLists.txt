# Test helpers shared by every suite: the counting operator new (alloc_counter.hpp).
add_library(gannet_test_support STATIC support/alloc_counter.cpp)
target_include_directories(gannet_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(gannet_test_support PRIVATE gannet_warnings)

add_subdirectory(engine)
add_subdirectory(missions)
add_subdirectory(runtime)
add_subdirectory(math)
add_subdirectory(drivers)
add_subdirectory(tasks)
add_subdirectory(storage)
add_subdirectory(apps)
add_subdirectory(web)
add_subdirectory(browser)

# Every executable of the fast labels (unit, mcc) and the CLI they run: what
# `ctest -L 'unit|mcc$'` needs, so the sanitizer pass of scripts/test.sh builds only that.
get_property(gannet_fast_tests GLOBAL PROPERTY GANNET_FAST_TESTS)
add_custom_target(fast_tests DEPENDS ${gannet_fast_tests} gannet)

# Fuzz smoke run: both libFuzzer targets (fuzz/) built with clang+ASan+UBSan, 10 s each
# (scripts/fuzz.sh SECONDS runs them longer).
add_test(NAME Fuzz.PnmlReaderAndPlanChecker COMMAND ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh 10)
set_tests_properties(Fuzz.PnmlReaderAndPlanChecker PROPERTIES LABELS fuzz TIMEOUT 900 COST 240
  ENVIRONMENT "GANNET_SHARED_DIR=${GANNET_SHARED_DIR}")
