gannet_add_bench(engine_bench SOURCES engine_bench.cpp DEPS gannet::engine)
gannet_add_bench(sim_bench SOURCES sim_bench.cpp DEPS gannet::drivers gannet::tasks)
gannet_add_bench(plan_bench SOURCES plan_bench.cpp DEPS gannet::missions nlohmann_json::nlohmann_json)
gannet_add_bench(storage_bench SOURCES storage_bench.cpp DEPS gannet::storage)
