gannet_add_test(plan_check_test SOURCES plan_check_test.cpp DEPS gannet::missions)
gannet_add_test(survey_grid_test SOURCES survey_grid_test.cpp DEPS gannet::missions)
