gannet_add_test(math_test
  SOURCES
    angles_test.cpp
    frames_test.cpp
    statistics_test.cpp
    random_test.cpp
    static_ring_test.cpp
    maneuvering_model_test.cpp
    energy_test.cpp
    point_grid_test.cpp
  DEPS gannet::math
)
gannet_add_test(math_geodesy_test SOURCES geodesy_test.cpp DEPS gannet::math)
