# gannet::tasks: the system-task framework (SystemTask, ParamSchema) and the navigation
# filters (EKF REFERENCE.md §2.2, DELFIM complementary KF §1.1, adaptive fading KF §4).
gannet_add_library(tasks
  SOURCES
    src/param_schema.cpp
    src/system_task.cpp
    src/navigation_filter.cpp
    src/nav_ekf.cpp
    src/ekf_navigation_task.cpp
    src/current_intensity_estimator.cpp
    src/complementary_filter.cpp
    src/complementary_navigation_task.cpp
    src/fading_filter_task.cpp
    # guidance and control (issue 4)
    src/heading_controller.cpp
    src/speed_controller.cpp
    src/thrust_allocation.cpp
    src/path.cpp
    src/path_follower.cpp
    src/los_guidance.cpp
    src/target_tracker.cpp
    src/contact_tracker.cpp
    src/colregs_avoidance.cpp
    src/intercept_guidance.cpp
    src/docking_guidance.cpp
    src/search_ball_guidance.cpp
    src/serret_frenet_guidance.cpp
    src/obstacle_avoidance.cpp
    src/station_keeping.cpp
    # supervisors (issue 13)
    src/battery_monitor.cpp
  PUBLIC_DEPS gannet::math
)
