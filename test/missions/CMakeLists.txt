gannet_add_test(plan_check_test SOURCES plan_check_test.cpp DEPS gannet::missions)
gannet_add_test(survey_grid_test SOURCES survey_grid_test.cpp DEPS gannet::missions)
add_test(NAME PlanSchema.ExamplesConform COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/validate_schema.py ${CMAKE_SOURCE_DIR})
set_tests_properties(PlanSchema.ExamplesConform PROPERTIES LABELS unit)
