// Run-log costs (docs/performance.md, "Run log (storage)"): records/s through LogWriter,
// commit latency of one batch, push() latency on the caller's thread, and the shore's paging
// query. Files live in a fresh directory under $TMPDIR (on this machine: the same disk as the
// repository, so fsync costs are real).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "gannet/storage/database.hpp"
#include "gannet/storage/log_writer.hpp"

namespace {

using namespace gannet::storage;
using Clock = std::chrono::steady_clock;

class BenchDir {
 public:
  BenchDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "gannet-storage-bench-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~BenchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A database with one plan and one running run; returns the run id.
std::int64_t prepare(const std::string& path) {
  auto db = Database::open(path);
  db.put_plan({"sha256:bench", "bench", "{}", "<pnml/>", 0});
  RunRecord run;
  run.plan_hash = "sha256:bench";
  run.vehicle = "morvarid";
  run.config_json = "{}";
  return db.begin_run(run);
}

// Realistic sizes: a firing with a short JSON detail (past the small-string buffer).
EventRecord make_event(std::uint64_t seq) {
  return EventRecord{seq,      0.02 * static_cast<double>(seq), 1700000000000, "fired",
                     "survey1.transect_done", "survey1",
                     R"({"transition":"survey1.t_next","firings":)" + std::to_string(seq) + "}"};
}

TelemetryRecord make_telemetry(double t) {
  return TelemetryRecord{t, 10.0, 20.0, 0.5, 1.5, 10.1, 20.1, 0.51, 1.49, 40.0, 42.0, 0.3,
                         "survey1"};
}

Checkpoint make_checkpoint(std::uint64_t seq, double t) {
  return Checkpoint{seq, t, std::string(2048, '\x5a')};  // executor snapshot + task states
}

Durability durability_arg(const benchmark::State& state) {
  return state.range(0) == 0 ? Durability::Full : Durability::Normal;
}

// Events end to end: push 10 000 events with a checkpoint every `range(1)` events, then wait
// until all are committed. items/s = events committed per second.
void BM_LogWriterEvents(benchmark::State& state) {
  BenchDir dir;
  const auto path = dir.file("log.db");
  const auto run = prepare(path);
  LogWriter writer(path, run, LogWriter::Options{.durability = durability_arg(state)});
  const auto every = static_cast<std::uint64_t>(state.range(1));
  constexpr std::int64_t kBlock = 10000;
  std::uint64_t seq = 0;
  for (auto _ : state) {
    for (std::int64_t i = 0; i < kBlock; ++i) {
      ++seq;
      if (!writer.push(make_event(seq))) state.SkipWithError("queue full");
      if (seq % every == 0) writer.push(make_checkpoint(seq, 0.02 * static_cast<double>(seq)));
    }
    writer.flush();
  }
  if (writer.error()) state.SkipWithError(writer.error()->c_str());
  const auto stats = writer.stats();
  state.SetItemsProcessed(state.iterations() * kBlock);
  state.counters["batches"] = static_cast<double>(stats.batches);
  state.counters["max_commit_ms"] = stats.max_commit_ms;
}
BENCHMARK(BM_LogWriterEvents)
    ->ArgNames({"normal", "per_checkpoint"})
    ->Args({0, 100})
    ->Args({1, 100})
    ->Args({0, 1000})
    ->Args({1, 1000})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Telemetry end to end: 10 000 rows, a checkpoint every `range(1)` rows.
void BM_LogWriterTelemetry(benchmark::State& state) {
  BenchDir dir;
  const auto path = dir.file("log.db");
  const auto run = prepare(path);
  LogWriter writer(path, run, LogWriter::Options{.durability = durability_arg(state)});
  const auto every = static_cast<std::uint64_t>(state.range(1));
  constexpr std::int64_t kBlock = 10000;
  std::uint64_t n = 0;
  for (auto _ : state) {
    for (std::int64_t i = 0; i < kBlock; ++i) {
      ++n;
      if (!writer.push(make_telemetry(0.02 * static_cast<double>(n)))) {
        state.SkipWithError("queue full");
      }
      if (n % every == 0) writer.push(make_checkpoint(0, 0.02 * static_cast<double>(n)));
    }
    writer.flush();
  }
  if (writer.error()) state.SkipWithError(writer.error()->c_str());
  state.SetItemsProcessed(state.iterations() * kBlock);
  state.counters["max_commit_ms"] = writer.stats().max_commit_ms;
}
BENCHMARK(BM_LogWriterTelemetry)
    ->ArgNames({"normal", "per_checkpoint"})
    ->Args({0, 500})
    ->Args({1, 500})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Commit latency of one typical batch, directly on Database (what the writer thread waits
// for): one second of a 50 Hz loop = 50 telemetry rows, 10 events and a 2 KiB checkpoint.
void BM_CommitBatch(benchmark::State& state) {
  BenchDir dir;
  const auto path = dir.file("log.db");
  const auto run = prepare(path);
  auto db = Database::open(path, OpenOptions{.durability = durability_arg(state)});
  std::vector<EventRecord> events(10);
  std::vector<TelemetryRecord> telemetry(50);
  std::uint64_t seq = 0;
  double t = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    for (auto& e : events) e = make_event(++seq);
    for (auto& r : telemetry) r = make_telemetry(t += 0.02);
    const Checkpoint checkpoint = make_checkpoint(seq, t);
    state.ResumeTiming();
    db.commit_batch(run, events, telemetry, &checkpoint);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * 60));
}
BENCHMARK(BM_CommitBatch)
    ->ArgName("normal")
    ->Arg(0)
    ->Arg(1)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// push() latency on the caller, with the writer committing concurrently: a loop ticking every
// `range(0)` µs (busy-waited on absolute deadlines) pushes one telemetry row and one event per
// tick and a 2 KiB checkpoint every 50 ticks. Each push is timed; p50/p99/p99.9/max in ns.
void BM_PushLatency(benchmark::State& state) {
  BenchDir dir;
  const auto path = dir.file("log.db");
  const auto run = prepare(path);
  LogWriter writer(path, run, LogWriter::Options{.durability = Durability::Full});
  const auto tick = std::chrono::microseconds(state.range(0));
  // 20 000 ticks, or 10 s of ticking if that is shorter (500 ticks at 50 Hz).
  const std::size_t kTicks = std::min<std::size_t>(
      20000, static_cast<std::size_t>(10'000'000 / state.range(0)));
  std::vector<double> samples;
  samples.reserve(3 * kTicks * 4);
  std::uint64_t seq = 0;
  std::uint64_t refused = 0;
  auto timed_push = [&](auto&& record) {
    const auto t0 = Clock::now();
    const bool ok = writer.push(std::move(record));
    const auto t1 = Clock::now();
    samples.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    refused += ok ? 0 : 1;
  };
  for (auto _ : state) {
    auto next = Clock::now();
    for (std::size_t i = 0; i < kTicks; ++i) {
      next += tick;
      if (tick >= std::chrono::milliseconds(1)) {
        std::this_thread::sleep_until(next);  // a real-rate loop sleeps between ticks
      } else {
        while (Clock::now() < next) {
        }
      }
      ++seq;
      auto e = make_event(seq);  // built outside the timed region, as the loop would
      auto r = make_telemetry(0.02 * static_cast<double>(seq));
      timed_push(std::move(r));
      timed_push(std::move(e));
      if (seq % 50 == 0) {
        auto c = make_checkpoint(seq, 0.02 * static_cast<double>(seq));
        timed_push(std::move(c));
      }
    }
    state.PauseTiming();
    writer.flush();
    state.ResumeTiming();
  }
  std::sort(samples.begin(), samples.end());
  auto pct = [&](double p) {
    return samples[std::min(samples.size() - 1,
                            static_cast<std::size_t>(p * static_cast<double>(samples.size())))];
  };
  state.counters["p50_ns"] = pct(0.50);
  state.counters["p99_ns"] = pct(0.99);
  state.counters["p999_ns"] = pct(0.999);
  state.counters["max_ns"] = samples.back();
  state.counters["refused"] = static_cast<double>(refused);
  state.counters["max_queue"] = static_cast<double>(writer.stats().max_queue_depth);
  state.counters["max_commit_ms"] = writer.stats().max_commit_ms;
}
BENCHMARK(BM_PushLatency)
    ->ArgName("tick_us")
    ->Arg(20000)  // 50 Hz: the real loop
    ->Arg(20)
    ->Arg(5)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The shore station's mirror query: a page of 1000 events after a seq, from a 100 000-event run.
void BM_EventsAfterPage(benchmark::State& state) {
  BenchDir dir;
  const auto path = dir.file("log.db");
  const auto run = prepare(path);
  auto db = Database::open(path, OpenOptions{.durability = Durability::Normal});
  std::vector<EventRecord> events;
  for (std::uint64_t seq = 1; seq <= 100000; ++seq) events.push_back(make_event(seq));
  db.commit_batch(run, events, {}, nullptr);
  std::uint64_t after = 0;
  for (auto _ : state) {
    auto page = db.events_after(run, after, 1000);
    benchmark::DoNotOptimize(page.data());
    after = (after + 7919) % 99000;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * 1000));
}
BENCHMARK(BM_EventsAfterPage)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
