gannet_add_bench(engine_bench SOURCES engine_bench.cpp DEPS gannet::engine)
