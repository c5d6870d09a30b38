// Closed-loop simulation speed: the harbour survey (three 800 m transects, ~67 min of mission
// time) at 50 Hz with every task running (sensors, EKF, complementary filter, guidance,
// heading and speed control, allocation, 3-DOF model with RK4). docs/performance.md.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <vector>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/runtime/mission_runner.hpp"

namespace {

struct HarbourSurvey {
  gannet::drivers::VehicleLoadResult vehicle = gannet::drivers::load_builtin_vehicle("morvarid");
  gannet::missions::CheckReport check;
  HarbourSurvey() {
    std::ifstream in(std::string(GANNET_SOURCE_DIR) + "/missions/examples/harbour_survey.json");
    std::stringstream ss;
    ss << in.rdbuf();
    const gannet::missions::VehicleLookup lookup = [&](const std::string&) {
      return std::optional<gannet::missions::VehicleLimits>({vehicle.vehicle->max_speed_mps(), 6.0});
    };
    check = gannet::missions::check_plan(ss.str(), "harbour_survey.json", lookup);
  }
  gannet::runtime::SimOptions options() const {
    gannet::runtime::SimOptions o;
    o.current_ned_mps = gannet::math::current_velocity_ned(0.2, 0.0);
    o.planned_length_m = check.stats.length_m;
    o.planned_duration_s = check.stats.duration_s;
    return o;
  }
};

void BM_SimulateHarbourSurvey(benchmark::State& state) {
  const HarbourSurvey survey;
  double sim_s = 0;
  std::uint64_t cycles = 0;
  for (auto _ : state) {
    gannet::runtime::MissionRunner runner(*survey.check.mission, *survey.vehicle.vehicle, survey.options());
    const auto r = runner.run();
    sim_s += r.sim_time_s;
    cycles += r.cycles;
  }
  state.counters["x_realtime"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
  state.counters["ns/cycle"] =
      benchmark::Counter(static_cast<double>(cycles), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SimulateHarbourSurvey)->Unit(benchmark::kMillisecond)->Iterations(5);

// One cycle's cost when the caches have been taken by something else since the last cycle,
// as after a real-time loop's 20 ms sleep on a shared machine: before each cycle the loop
// writes and reads an eviction buffer of range(0) KiB (0: no eviction, the fast simulation's
// hot caches; 2048: more than this EPYC's 1 MiB L2; 65536: more than its L3). Each cycle is
// timed alone; the counters are the per-cycle p50 / p99 / max in µs over range(1) cycles (3,000:
// one minute of the survey's first transect, after its first 50 cycles). The 4096 / 200 and 4096 / 400
// cases are for `valgrind --tool=cachegrind --LL=4194304,16,64`: every cycle starts with cold simulated
// caches, so the difference of their misses per function, over 200 cycles, is the lines each
// part of the cycle touches. Reproducible where the
// real-time run's figures depend on what the host ran meanwhile (docs/performance.md).
void BM_CycleAfterEviction(benchmark::State& state) {
  const HarbourSurvey survey;
  std::vector<unsigned char> evict(static_cast<std::size_t>(state.range(0)) * 1024);
  std::vector<double> us;
  const int n = static_cast<int>(state.range(1));
  us.reserve(static_cast<std::size_t>(n));
  unsigned sink = 0;
  for (auto _ : state) {
    gannet::runtime::MissionRunner runner(*survey.check.mission, *survey.vehicle.vehicle, survey.options());
    for (int i = 0; i < 50; ++i) runner.cycle();
    us.clear();
    for (int i = 0; i < n; ++i) {
      for (std::size_t b = 0; b < evict.size(); b += 64) sink += ++evict[b];
      benchmark::DoNotOptimize(sink);
      const auto t0 = std::chrono::steady_clock::now();
      runner.cycle();
      const auto t1 = std::chrono::steady_clock::now();
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
  }
  std::sort(us.begin(), us.end());
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[us.size() * 99 / 100];
  state.counters["max_us"] = us.back();
}
BENCHMARK(BM_CycleAfterEviction)->Args({0, 3000})->Args({2048, 3000})->Args({65536, 3000})->Args({4096, 200})->Args({4096, 400})->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
