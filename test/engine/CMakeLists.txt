gannet_add_test(engine_test
  SOURCES net_test.cpp executor_test.cpp analyser_test.cpp invariants_test.cpp pnml_test.cpp
  DEPS gannet::engine gannet_test_support)
gannet_add_test(mcc_test SOURCES mcc_test.cpp
  DEPS gannet::engine nlohmann_json::nlohmann_json LABELS mcc TIMEOUT 600)
gannet_add_test(mcc_large_test SOURCES mcc_test.cpp
  DEPS gannet::engine nlohmann_json::nlohmann_json LABELS mcc-large TIMEOUT 1200)
target_compile_definitions(mcc_large_test PRIVATE GANNET_MCC_LARGE=1)
