// Engine benchmarks: executor firing rate and event latency, analyser exploration rate.
// Figures are recorded in docs/performance.md.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <unordered_set>
#include <vector>

#include "gannet/engine/analyser.hpp"
#include "gannet/engine/executor.hpp"
#include "gannet/engine/pnml.hpp"

namespace gannet::engine {
namespace {

// A ring of n transitions carrying one token: purely sequential firing.
Net ring(std::size_t n) {
  NetBuilder b("ring");
  std::vector<PlaceId> p;
  for (std::size_t i = 0; i < n; ++i) p.push_back(b.add_place("p" + std::to_string(i), i == 0 ? 1 : 0));
  for (std::size_t i = 0; i < n; ++i) {
    const TransitionId t = b.add_transition("t" + std::to_string(i));
    b.add_input(t, p[i]);
    b.add_output(t, p[(i + 1) % n]);
  }
  return b.build();
}

// fork -> `branches` chains of `length` transitions -> join -> fork again: many transitions
// enabled at once.
Net fork_join(std::size_t branches, std::size_t length) {
  NetBuilder b("fork-join");
  const PlaceId start = b.add_place("start", 1);
  const TransitionId fork = b.add_transition("fork");
  const TransitionId join = b.add_transition("join");
  b.add_input(fork, start);
  b.add_output(join, start);
  for (std::size_t k = 0; k < branches; ++k) {
    PlaceId prev = b.add_place("b" + std::to_string(k) + "_0");
    b.add_output(fork, prev);
    for (std::size_t i = 0; i < length; ++i) {
      const PlaceId next = b.add_place("b" + std::to_string(k) + "_" + std::to_string(i + 1));
      const TransitionId t = b.add_transition("t" + std::to_string(k) + "_" + std::to_string(i));
      b.add_input(t, prev);
      b.add_output(t, next);
      prev = next;
    }
    b.add_input(join, prev);
  }
  return b.build();
}

void run_firings(benchmark::State& state, const Net& net) {
  Executor::Options options;
  options.max_firings_per_step = 1'000'000;
  Executor ex(net, nullptr, options);
  std::uint64_t firings = 0;
  for (auto _ : state) {
    const StepResult r = ex.step();
    firings += r.firings;
    benchmark::DoNotOptimize(r);
  }
  state.counters["firings/s"] = benchmark::Counter(static_cast<double>(firings), benchmark::Counter::kIsRate);
}

void BM_ExecutorSequential10k(benchmark::State& state) { run_firings(state, ring(10'000)); }
BENCHMARK(BM_ExecutorSequential10k)->Unit(benchmark::kMillisecond);

void BM_ExecutorConcurrent100x100(benchmark::State& state) { run_firings(state, fork_join(100, 100)); }
BENCHMARK(BM_ExecutorConcurrent100x100)->Unit(benchmark::kMillisecond);

// One event into a quiescent executor: post + step that fires the one listening transition.
void BM_ExecutorEventDelivery(benchmark::State& state) {
  NetBuilder b("toggle");
  const PlaceId idle = b.add_place("idle", 1), running = b.add_place("running");
  const TransitionId go = b.add_transition("go");
  b.add_input(go, idle);
  b.add_output(go, running);
  b.set_event(go, "start");
  const TransitionId stop = b.add_transition("stop");
  b.add_input(stop, running);
  b.add_output(stop, idle);
  b.set_event(stop, "halt");
  // Bulk: 2,000 unrelated transitions the executor must not look at.
  const PlaceId other = b.add_place("other");
  for (int i = 0; i < 2000; ++i) {
    const TransitionId t = b.add_transition("x" + std::to_string(i));
    b.add_input(t, other);
    b.add_output(t, other);
  }
  const Net net = b.build();
  Executor ex(net);
  const LabelId start = *net.find_label("start"), halt = *net.find_label("halt");
  for (auto _ : state) {
    ex.post(start);
    benchmark::DoNotOptimize(ex.step());
    ex.post(halt);
    benchmark::DoNotOptimize(ex.step());
  }
  state.SetItemsProcessed(2 * static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ExecutorEventDelivery);

const std::filesystem::path kModels = std::filesystem::path(GANNET_SHARED_DIR) / "mcc" / "models";

void run_analysis(benchmark::State& state, const std::string& model, bool liveness) {
  const Net net = read_pnml_file(kModels / (model + ".pnml"));
  AnalysisOptions options;
  options.liveness = liveness;
  AnalysisResult r;
  for (auto _ : state) {
    r = analyse(net, options);
    benchmark::DoNotOptimize(r.states);
  }
  const double s = static_cast<double>(r.states);
  state.counters["states"] = s;
  state.counters["states/s"] = benchmark::Counter(s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["B/marking"] = static_cast<double>(r.state_bytes) / s;
  state.counters["B/state(all)"] = static_cast<double>(r.state_bytes + r.graph_bytes) / s;
}

void BM_AnalyseKanban5(benchmark::State& state) { run_analysis(state, "Kanban-PT-00005", false); }
BENCHMARK(BM_AnalyseKanban5)->Unit(benchmark::kSecond)->Iterations(3);
void BM_AnalyseKanban5Liveness(benchmark::State& state) { run_analysis(state, "Kanban-PT-00005", true); }
BENCHMARK(BM_AnalyseKanban5Liveness)->Unit(benchmark::kSecond)->Iterations(3);
void BM_AnalyseFms5(benchmark::State& state) { run_analysis(state, "FMS-PT-00005", false); }
BENCHMARK(BM_AnalyseFms5)->Unit(benchmark::kSecond)->Iterations(3);
void BM_AnalyseFms5Liveness(benchmark::State& state) { run_analysis(state, "FMS-PT-00005", true); }
BENCHMARK(BM_AnalyseFms5Liveness)->Unit(benchmark::kSecond)->Iterations(3);

// The baseline: the naive explorer the issue describes (every transition re-checked in every
// state, markings as vectors in a std::unordered_set). Same net as Gannet's run below.
struct VecHash {
  std::size_t operator()(const std::vector<Tokens>& v) const noexcept {
    std::size_t h = 1469598103934665603ull;
    for (Tokens x : v) h = (h ^ x) * 1099511628211ull;
    return h;
  }
};
void BM_NaiveBaselineSwimmingPool(benchmark::State& state) {
  const Net net = read_pnml_file(kModels / "SwimmingPool-PT-01.pnml");
  std::size_t states = 0;
  for (auto _ : state) {
    std::unordered_set<std::vector<Tokens>, VecHash> seen{net.initial_marking()};
    std::vector<std::vector<Tokens>> queue{net.initial_marking()};
    for (std::size_t i = 0; i < queue.size(); ++i) {
      const std::vector<Tokens> m = queue[i];
      for (const Transition& t : net.transitions()) {
        bool ok = true;
        for (const Arc& a : t.inputs) ok &= m[a.place] >= a.weight;
        if (!ok) continue;
        std::vector<Tokens> next = m;
        for (const Arc& a : t.inputs) next[a.place] -= a.weight;
        for (const Arc& a : t.outputs) next[a.place] += a.weight;
        if (seen.insert(next).second) queue.push_back(std::move(next));
      }
    }
    states = seen.size();
  }
  state.counters["states/s"] =
      benchmark::Counter(static_cast<double>(states) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NaiveBaselineSwimmingPool)->Unit(benchmark::kMillisecond);
void BM_AnalyseSwimmingPool(benchmark::State& state) { run_analysis(state, "SwimmingPool-PT-01", false); }
BENCHMARK(BM_AnalyseSwimmingPool)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gannet::engine

BENCHMARK_MAIN();
