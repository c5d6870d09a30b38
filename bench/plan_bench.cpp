// Plan checking benchmarks: parse + validate + expand + compile + verify (docs/performance.md).
#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <memory>
#include <string>

#include "gannet/missions/checker.hpp"
#include "gannet/missions/compiler.hpp"
#include "gannet/missions/survey_grid.hpp"

namespace gannet::missions {
namespace {

const VehicleLookup kVehicles = [](const std::string&) { return std::optional<VehicleLimits>(VehicleLimits{2.5, 6.0}); };

std::string long_path_plan(int waypoints) {
  nlohmann::json path = nlohmann::json::array();
  for (int i = 0; i < waypoints; ++i) path.push_back({{"n", 2.0 * i}, {"e", (i % 2) * 5.0}});
  return nlohmann::json{{"gannet_plan", 1},
                        {"name", "long-path"},
                        {"vehicle", "boat"},
                        {"steps", nlohmann::json::array({{{"id", "path"}, {"do", "follow_path"}, {"speed_mps", 1.0}, {"path", path}}})}}
      .dump();
}

// `steps` goto steps in a row: the imported survey / generated inspection plan. Sequential
// plans must check in time linear in their length.
std::string sequential_goto_plan(int steps) {
  nlohmann::json seq = nlohmann::json::array();
  for (int k = 0; k < steps; ++k)
    seq.push_back({{"id", "g" + std::to_string(k)},
                   {"do", "goto"},
                   {"to", {{"n", 10.0 * (k % 50)}, {"e", 10.0 * (k / 50 % 50)}}},
                   {"speed_mps", 1.0}});
  return nlohmann::json{{"gannet_plan", 1}, {"name", "sequential"}, {"vehicle", "boat"}, {"steps", seq}}.dump();
}

// 8 branches of 20 steps; each branch raises a signal the next one waits for, mid-branch.
std::string parallel_plan(int branches, int steps) {
  nlohmann::json par = nlohmann::json::array();
  for (int b = 0; b < branches; ++b) {
    nlohmann::json br = nlohmann::json::array();
    for (int k = 0; k < steps; ++k) {
      const std::string id = "b" + std::to_string(b) + "s" + std::to_string(k);
      if (k == steps / 2 && b > 0)
        br.push_back({{"id", id}, {"do", "wait_signal"}, {"name", "go" + std::to_string(b - 1)}});
      else if (k == steps / 2 - 1 && b < branches - 1)
        br.push_back({{"id", id}, {"do", "signal"}, {"name", "go" + std::to_string(b)}});
      else if (k % 3 == 0)
        br.push_back({{"id", id}, {"do", "goto"}, {"to", {{"n", 10.0 * b}, {"e", 10.0 * k}}}, {"speed_mps", 1.0}});
      else
        br.push_back({{"id", id}, {"do", "wait"}, {"duration_s", 10}});
    }
    par.push_back(br);
  }
  return nlohmann::json{{"gannet_plan", 1},
                        {"name", "parallel"},
                        {"vehicle", "boat"},
                        {"steps", nlohmann::json::array({{{"id", "p"}, {"parallel", par}}})}}
      .dump();
}

void run(benchmark::State& state, const std::string& text) {
  bool ok = true;
  for (auto _ : state) {
    const CheckReport r = check_plan(text, "bench.json", kVehicles);
    ok = ok && r.verified();
    benchmark::DoNotOptimize(r.verification.states);
  }
  if (!ok) state.SkipWithError("plan did not verify");
}

void BM_CheckPath10kWaypoints(benchmark::State& state) { run(state, long_path_plan(10'000)); }
BENCHMARK(BM_CheckPath10kWaypoints)->Unit(benchmark::kMillisecond);

// Check (parse, validate, compile, verify) of N sequential goto steps, default method: the
// sweep shows the slope (time per step should stay flat from 1k to 20k).
void BM_CheckSequentialGoto(benchmark::State& state) {
  const std::string text = sequential_goto_plan(static_cast<int>(state.range(0)));
  run(state, text);
  // Seconds of check per plan step (printed with an SI prefix: "12u" is 12 µs).
  state.counters["s_per_step"] = benchmark::Counter(
      static_cast<double>(state.range(0)), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_CheckSequentialGoto)
    ->Arg(1'000)
    ->Arg(2'000)
    ->Arg(5'000)
    ->Arg(10'000)
    ->Arg(20'000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

// The same sweep with the skeleton method forced: auto verifies the 1k plan exhaustively
// (15,017 markings of a 3,009-place net), which hides the slope of the method used beyond.
void BM_CheckSequentialGotoCompositional(benchmark::State& state) {
  const std::string text = sequential_goto_plan(static_cast<int>(state.range(0)));
  CheckOptions o;
  o.method = CheckOptions::Method::Compositional;
  bool ok = true;
  for (auto _ : state) {
    const CheckReport r = check_plan(text, "bench.json", kVehicles, o);
    ok = ok && r.verified();
    benchmark::DoNotOptimize(r.verification.states);
  }
  if (!ok) state.SkipWithError("plan did not verify");
  state.counters["s_per_step"] = benchmark::Counter(
      static_cast<double>(state.range(0)), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_CheckSequentialGotoCompositional)
    ->Arg(1'000)
    ->Arg(2'000)
    ->Arg(5'000)
    ->Arg(10'000)
    ->Arg(20'000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

// Compile alone (parse + validate + compile, no verification) of the same plans.
void BM_CompileSequentialGoto(benchmark::State& state) {
  const std::string text = sequential_goto_plan(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    ParseResult parsed = parse_plan(text, "bench.json", kVehicles);
    if (!parsed.errors.empty()) {
      state.SkipWithError("plan did not parse");
      break;
    }
    const CompiledMission m = compile_plan(std::make_shared<Plan>(std::move(parsed.plan)));
    benchmark::DoNotOptimize(m.net.transition_count());
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_CompileSequentialGoto)
    ->Arg(1'000)
    ->Arg(2'000)
    ->Arg(5'000)
    ->Arg(10'000)
    ->Arg(20'000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

void BM_CheckParallel8x20Signals(benchmark::State& state) { run(state, parallel_plan(8, 20)); }
BENCHMARK(BM_CheckParallel8x20Signals)->Unit(benchmark::kMillisecond);

// B branches x 20 steps with one method forced; counters: markings explored (`states`).
// Exhaustive stops at its budget beyond 3 branches (the 8 x 20 full net is not enumerable).
void check_with(benchmark::State& state, CheckOptions::Method method) {
  const std::string text = parallel_plan(static_cast<int>(state.range(0)), 20);
  CheckOptions o;
  o.method = method;
  o.max_states = 2'000'000;
  std::uint64_t states = 0;
  bool ok = true;
  for (auto _ : state) {
    const CheckReport r = check_plan(text, "bench.json", kVehicles, o);
    ok = ok && r.verified();
    states = r.verification.states;
  }
  state.counters["states"] = static_cast<double>(states);
  if (!ok) state.SkipWithError("plan did not verify");
}
void BM_CheckParallelBx20Exhaustive(benchmark::State& s) { check_with(s, CheckOptions::Method::Exhaustive); }
void BM_CheckParallelBx20Reduced(benchmark::State& s) { check_with(s, CheckOptions::Method::Reduced); }
void BM_CheckParallelBx20Compositional(benchmark::State& s) { check_with(s, CheckOptions::Method::Compositional); }
BENCHMARK(BM_CheckParallelBx20Exhaustive)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CheckParallelBx20Reduced)->Arg(2)->Arg(3)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CheckParallelBx20Compositional)->Arg(2)->Arg(3)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

// The same plan verified exhaustively where that is still feasible, for the ratio.
void BM_CheckParallel2x20Exhaustive(benchmark::State& state) {
  const std::string text = parallel_plan(2, 20);
  CheckOptions o;
  o.method = CheckOptions::Method::Exhaustive;
  for (auto _ : state) benchmark::DoNotOptimize(check_plan(text, "bench.json", kVehicles, o).verification.states);
}
BENCHMARK(BM_CheckParallel2x20Exhaustive)->Unit(benchmark::kMillisecond);
void BM_CheckParallel2x20Compositional(benchmark::State& state) {
  const std::string text = parallel_plan(2, 20);
  CheckOptions o;
  o.method = CheckOptions::Method::Compositional;
  for (auto _ : state) benchmark::DoNotOptimize(check_plan(text, "bench.json", kVehicles, o).verification.states);
}
BENCHMARK(BM_CheckParallel2x20Compositional)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gannet::missions

// A narrow area slanting across its lines (a vertex dragged far off on the map): every line is
// a cell of its own, so the cell order is the cost. Arg: the area's length, km (0.9 km per 20
// cells at this slant).
void BM_SurveySlantedSliver(benchmark::State& state) {
  const double length_m = 1000.0 * static_cast<double>(state.range(0));
  const std::vector<gannet::missions::Point2> area = {{0, 0}, {0, 200}, {200, length_m}};
  std::size_t cells = 0;
  for (auto _ : state) {
    const auto r = gannet::missions::plan_survey(area, {.spacing_m = 25, .heading_rad = 120.0 * 3.14159265358979 / 180.0});
    cells = r.path ? r.path->cell_count : 0;
    benchmark::DoNotOptimize(r);
  }
  state.counters["cells"] = static_cast<double>(cells);
}
BENCHMARK(BM_SurveySlantedSliver)->Arg(30)->Arg(300)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
