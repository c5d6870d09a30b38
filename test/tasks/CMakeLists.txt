gannet_add_test(tasks_test
  SOURCES
    param_schema_test.cpp
    system_task_test.cpp
    nav_ekf_test.cpp
    current_intensity_estimator_test.cpp
    complementary_filter_test.cpp
    fading_filter_test.cpp
    battery_monitor_test.cpp
  DEPS gannet::tasks gannet::drivers gannet_test_support
)
# Guidance and control (issue 4): unit tests, then seeded closed-loop scenarios.
gannet_add_test(control_test
  SOURCES control_test.cpp
  DEPS gannet::tasks gannet::drivers gannet_test_support
)
gannet_add_test(guidance_test
  SOURCES guidance_test.cpp
  DEPS gannet::tasks gannet::drivers gannet_test_support
)
gannet_add_test(contact_tracker_test
  SOURCES contact_tracker_test.cpp colregs_avoidance_test.cpp
  DEPS gannet::tasks gannet_test_support
)
gannet_add_test(intercept_test
  SOURCES intercept_test.cpp
  DEPS gannet::tasks gannet_test_support
)
gannet_add_test(guidance_scenario_test
  SOURCES guidance_scenario_test.cpp
  DEPS gannet_studies
  LABELS scenario
)
gannet_add_test(study_cli_test SOURCES study_cli_test.cpp DEPS nlohmann_json::nlohmann_json gannet_test_support)
add_dependencies(study_cli_test gannet)
target_compile_definitions(study_cli_test PRIVATE GANNET_BINARY="$<TARGET_FILE:gannet>")
