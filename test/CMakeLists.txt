# Test helpers shared by every suite: the counting operator new (alloc_counter.hpp).
add_library(gannet_test_support STATIC support/alloc_counter.cpp)
target_include_directories(gannet_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(gannet_test_support PRIVATE gannet_warnings)

add_subdirectory(engine)
add_subdirectory(missions)
add_subdirectory(math)
add_subdirectory(drivers)
add_subdirectory(tasks)
add_subdirectory(apps)
