// The runtime with real drivers in the loop (runtime::VehicleIo over drivers::DriverSet): the
// thruster commands travel over a CAN bus (loopback, docs/actuators.dbc frames) to simulated
// thruster nodes whose reported thrust moves the simulated vehicle; and when no node answers,
// the actuator task's fault becomes the net's `actuators.fault` and the mission runs on_abort.
// Real time (scaled): the CAN driver's timeouts are on the wall clock.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "gannet/drivers/driver_set.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/runtime/vehicle_io.hpp"
#include "gannet/storage/database.hpp"
#include "../support/temp_db.hpp"

namespace gannet::runtime {
namespace {

namespace fs = std::filesystem;

constexpr const char* kPlan = R"({
  "gannet_plan": 1,
  "name": "short-leg",
  "vehicle": "delfim",
  "steps": [{"id": "leg", "do": "goto", "to": {"n": 60, "e": 0}, "speed_mps": 1.5, "timeout_s": 300}],
  "on_abort": [{"id": "stop", "do": "wait", "duration_s": 2}]
})";

std::string config(const std::string& bus, bool nodes) {
  return std::string(R"({"format": "gannet-vehicle-config-1",
    "origin": {"lat_deg": 38.7433, "lon_deg": -9.155, "height_m": 0},
    "drivers": [{"name": "thrusters", "kind": "can_actuators", "uri": "loopback://)") +
         bus + R"(", "simulated_nodes": )" + (nodes ? "true" : "false") +
         R"(, "params": {"period_s": 0.02, "status_timeout_s": 0.3}}]})";
}

struct Fixture {
  test::TempDb file;
  const fs::path& db = file.path;
  explicit Fixture(const std::string& tag) : file(tag) {}
};

VehicleOptions with_drivers(const std::string& cfg, const std::string& db, double speedup = 10) {
  const auto parsed = drivers::parse_driver_config(cfg, "test-config.json");
  EXPECT_TRUE(parsed.config.has_value());
  auto opened = drivers::open_drivers(*parsed.config);
  EXPECT_NE(opened.drivers, nullptr);
  VehicleOptions o;
  o.vehicle = *drivers::resolve_vehicle("delfim").vehicle;
  o.db_path = db;
  o.speedup = speedup;  // 10: a 60 m leg in a few seconds of wall time
  o.sim.io = make_driver_io(std::move(opened.drivers));
  return o;
}

TEST(VehicleIo, ThrustersOverCanMoveTheSimulatedVehicleToTheGoal) {
  Fixture f("vio_can");
  Vehicle v(with_drivers(config("vio-can", true), f.db.string()));
  const auto up = v.upload_plan(kPlan, "short.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(120);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  EXPECT_GT(rep->track_length_m, 50.0);  // it really moved: the nodes' thrust drove the model
  const auto st = v.status();
  bool driver_listed = false;
  for (const auto& t : st.tasks)
    if (t.name == "driver.thrusters") {
      driver_listed = true;
      EXPECT_EQ(t.faults, 0u) << t.reason;
    }
  EXPECT_TRUE(driver_listed);
  EXPECT_TRUE(st.simulated);  // navigation still simulated
}

TEST(VehicleIo, SilentThrusterNodesFaultTheActuatorsAndTheMissionAborts) {
  Fixture f("vio_nonodes");
  Vehicle v(with_drivers(config("vio-silent", false), f.db.string()));
  const auto up = v.upload_plan(kPlan, "short.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(120);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "aborted");
  auto d = storage::Database::open(f.db.string());
  bool fault_event = false, supervisor_fired = false, on_abort_ran = false;
  for (const auto& e : d.events_after(1, 0, 10000)) {
    fault_event |= e.kind == "event" && e.name == "actuators.fault";
    supervisor_fired |= e.kind == "fired" && e.name == "supervisor.actuators.fault";
    on_abort_ran |= e.kind == "fired" && e.step == "stop";
  }
  EXPECT_TRUE(fault_event);
  EXPECT_TRUE(supervisor_fired);
  EXPECT_TRUE(on_abort_ran);
}

constexpr const char* kTwoLegs = R"({
  "gannet_plan": 1,
  "name": "two-legs",
  "vehicle": "delfim",
  "steps": [
    {"id": "north", "do": "goto", "to": {"n": 45, "e": 0}, "speed_mps": 1.5, "timeout_s": 300},
    {"id": "east", "do": "goto", "to": {"n": 45, "e": 90}, "speed_mps": 1.5, "timeout_s": 300}
  ]
})";

TEST(VehicleIo, KillNineWithDriversInTheLoopRestoresTheRunAtItsStep) {
  // With real drivers in the loop a run is not replayed; the checkpoint itself is restored:
  // the net, the steps and their clocks, the running path's progress. Killed while the
  // second leg runs, the restarted process continues that leg without flying the first again.
  Fixture f("vio_kill");
  const std::string db = f.db.string();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    {
      Vehicle v(with_drivers(config("vio-kill-a", true), db));
      const auto up = v.upload_plan(kTwoLegs, "two.json");
      if (!up.accepted() || !v.start(up.plan_id).ok()) ::_exit(3);
      v.wait(120);
    }
    ::_exit(4);
  }
  bool killed = false;
  double killed_at = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!killed && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    try {
      if (!fs::exists(db)) continue;
      auto d = storage::Database::open(db);
      const auto runs = d.runs();
      if (runs.empty()) continue;
      const auto cp = d.last_checkpoint(runs.back().id);
      if (!cp) continue;
      const auto state = nlohmann::json::parse(cp->state);
      bool east_running = false;
      for (const auto& s : state.at("steps")) east_running |= s.at("id") == "east" && s.at("state") == "running";
      if (east_running && cp->sim_time_s > 5) {
        ::kill(child, SIGKILL);
        killed = true;
        killed_at = cp->sim_time_s;
      }
    } catch (const std::exception&) {
    }
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(killed) << "the second leg never showed in a checkpoint";
  ASSERT_TRUE(WIFSIGNALED(status));

  std::optional<RunReport> rep;
  VehicleStatus last;
  {
    Vehicle v(with_drivers(config("vio-kill-b", true), db));
    EXPECT_EQ(v.status().state, "running");
    rep = v.wait(120);
    last = v.status();
  }
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  // It finished the second leg where it ends.
  EXPECT_NEAR(last.loop.est_pos.x(), 45.0, 8.0);
  EXPECT_NEAR(last.loop.est_pos.y(), 90.0, 8.0);
  auto d = storage::Database::open(db);
  const auto events = d.events_after(1, 0, 100000);
  int north_starts = 0, east_starts = 0, east_finishes = 0, resumed = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    north_starts += events[i].kind == "fired" && events[i].name == "north.start";
    east_starts += events[i].kind == "fired" && events[i].name == "east.start";
    east_finishes += events[i].kind == "fired" && events[i].name == "east.finish";
    if (events[i].kind == "resumed") {
      ++resumed;
      EXPECT_NEAR(events[i].sim_time_s, killed_at, 0.05);
    }
  }
  EXPECT_EQ(north_starts, 1);
  EXPECT_EQ(east_starts, 1);
  EXPECT_EQ(east_finishes, 1);
  EXPECT_EQ(resumed, 1);
  EXPECT_EQ(d.run(1)->outcome, "completed");
}

/// DELFIM's position filter in a checkpoint (the complementary filter: initialised, has
/// input, time in ns, [n, e, current n, e], P row by row, u over the ground, ...), and the
/// loop time of the checkpoint.
struct CfState {
  double t_s = 0, t_cf_s = 0;
  math::Vec2 pos = math::Vec2::Zero(), current = math::Vec2::Zero(), u = math::Vec2::Zero();
  double current_var = 0;
};
std::optional<CfState> cf_of(const storage::Checkpoint& cp) {
  const auto state = nlohmann::json::parse(cp.state);
  if (!state.contains("tasks")) return std::nullopt;
  for (const auto& t : state.at("tasks")) {
    if (t.at(0) != "nav.complementary") continue;
    std::vector<double> v;
    for (const auto& x : t.at(2)) v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
    if (v.size() < 30 || v[0] != 1.0) return std::nullopt;
    CfState s;
    s.t_s = state.at("t_s").get<double>();
    s.t_cf_s = v[2] * 1e-9;
    s.pos = {v[3], v[4]};
    s.current = {v[5], v[6]};
    s.current_var = v[7 + 2 * 4 + 2];  // P(2, 2)
    s.u = {v[23], v[24]};
    return s;
  }
  return std::nullopt;
}
/// How far the filter's position moved from `a` to `b` beyond carrying `a` forward at its
/// velocity over the ground: the corrections in between (and any jump).
double correction_m(const CfState& a, const CfState& b) {
  return (b.pos - a.pos - (b.t_cf_s - a.t_cf_s) * (a.u + a.current)).norm();
}
/// Polls the run's last checkpoint (one is kept) on its own thread, collecting each distinct one.
struct CheckpointWatch {
  std::string db;
  std::atomic<bool> stop{false};
  std::vector<CfState> seen;
  std::thread thread;
  explicit CheckpointWatch(std::string path) : db(std::move(path)) {
    thread = std::thread([this] {
      std::optional<storage::Database> d;
      while (!stop) {
        try {
          if (!d) d.emplace(storage::Database::open(db));
          if (const auto cp = d->last_checkpoint(1))
            if (const auto s = cf_of(*cp); s && (seen.empty() || s->t_s > seen.back().t_s)) seen.push_back(*s);
        } catch (const std::exception&) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    });
  }
  void finish() {
    stop = true;
    thread.join();
  }
};

/// What a child process's loop shows, for the parent that kills it: the mission time of its
/// latest published status (published at most every 10 ms of wall time).
struct SharedLoop {
  std::atomic<double> t_s{-1.0};
  std::atomic<bool> east{false};
};

TEST(VehicleIo, KillNineWithDriversRestoresTheTasksStatesAndLosesUnderASecond) {
  // Killed at a time of its own (not just after a checkpoint) while the second leg runs, the
  // restored run continues its filters (the estimate does not jump), its controllers and its
  // report, has lost at most 1 s of mission time, and its log has every event once.
  constexpr double kSpeedup = 5;  // wall-clock latencies (publication, commit) count 5× in mission time
  constexpr double kKillAt_s = 44.3;  // on the second leg, between two 0.5 s checkpoints
  Fixture ref_file("vio_kill_ref");
  double ref_track_m = 0;
  double ref_correction_max_m = 0, ref_current_step_max = 0;
  {
    CheckpointWatch watch(ref_file.db.string());
    Vehicle v(with_drivers(config("vio-kill-ref", true), ref_file.db.string(), kSpeedup));
    const auto up = v.upload_plan(kTwoLegs, "two.json");
    ASSERT_TRUE(up.accepted());
    ASSERT_TRUE(v.start(up.plan_id).ok());
    const auto rep = v.wait(120);
    ASSERT_TRUE(rep.has_value());
    ASSERT_EQ(rep->outcome, "completed");
    ref_track_m = rep->track_length_m;
    watch.finish();
    if (const auto timing = v.loop_timing()) {
      std::printf("checkpoints: %llu, building one on the control thread p50 %.0f us max %.0f us, %zu bytes; "
                  "commits %llu, longest %.1f ms; loop compute p50 %.0f us p99 %.0f us\n",
                  static_cast<unsigned long long>(timing->checkpoints), timing->checkpoint_p50_us, timing->checkpoint_max_us,
                  timing->checkpoint_bytes, static_cast<unsigned long long>(timing->commits), timing->commit_max_ms,
                  timing->compute_p50_us, timing->compute_p99_us);
      EXPECT_GT(timing->checkpoints, 150u);  // every 0.5 s of the ~90 s run
    }
    // The uninterrupted filter's corrections between consecutive checkpoints (0.5 s apart,
    // one GPS fix at most): what a restored filter is compared with.
    std::size_t pairs = 0;
    for (std::size_t i = 1; i < watch.seen.size(); ++i)
      if (watch.seen[i].t_s - watch.seen[i - 1].t_s < 0.6 && watch.seen[i - 1].t_s > 10) {
        ref_correction_max_m = std::max(ref_correction_max_m, correction_m(watch.seen[i - 1], watch.seen[i]));
        ref_current_step_max = std::max(ref_current_step_max, (watch.seen[i].current - watch.seen[i - 1].current).norm());
        ++pairs;
      }
    std::printf("uninterrupted: %zu checkpoints seen; between two 0.5 s apart: largest correction %.3f m, current change %.3f m/s\n",
                pairs, ref_correction_max_m, ref_current_step_max);
    ASSERT_GT(pairs, 50u);
  }

  Fixture f("vio_kill_tasks");
  const std::string db = f.db.string();
  void* mem = ::mmap(nullptr, sizeof(SharedLoop), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(mem, MAP_FAILED);
  auto* shared = new (mem) SharedLoop;
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    {
      Vehicle v(with_drivers(config("vio-kill-c", true), db, kSpeedup));
      const auto up = v.upload_plan(kTwoLegs, "two.json");
      if (!up.accepted() || !v.start(up.plan_id).ok()) ::_exit(3);
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
      while (std::chrono::steady_clock::now() < give_up) {
        const VehicleStatus st = v.status();
        shared->east = st.loop.step == "east";
        shared->t_s = st.loop.t_s;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    ::_exit(4);
  }
  double t_seen = -1;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (std::chrono::steady_clock::now() < give_up) {
    t_seen = shared->t_s;
    if (shared->east && t_seen >= kKillAt_s) {
      ::kill(child, SIGKILL);
      break;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "not killed: the child's loop reached t = " << t_seen;
  ASSERT_GE(t_seen, kKillAt_s);
  // The loop ran on after the status the parent saw by at most one publication period (10 ms
  // of wall time) and the parent's poll (0.2 ms): an upper bound of the kill's mission time.
  const double t_kill_max = t_seen + (0.010 + 0.001) * kSpeedup;

  // The last committed checkpoint: where the restored run resumes.
  double t_cp = 0;
  {
    auto d = storage::Database::open(db);
    const auto cp = d.last_checkpoint(1);
    ASSERT_TRUE(cp.has_value());
    const auto state = nlohmann::json::parse(cp->state);
    t_cp = state.at("t_s").get<double>();  // the loop time it resumes at
    ASSERT_TRUE(state.contains("tasks"));
  }

  const double lost_s = t_kill_max - t_cp;
  std::printf("killed at t = %.3f..%.3f s; last checkpoint t = %.3f s: at most %.3f s of mission progress lost\n", t_seen,
              t_kill_max, t_cp, lost_s);
  EXPECT_LE(lost_s, 1.0);
  EXPECT_GE(lost_s, 0.0);

  std::optional<CfState> at_kill;
  {
    auto d = storage::Database::open(db);
    at_kill = cf_of(*d.last_checkpoint(1));
  }
  ASSERT_TRUE(at_kill.has_value());
  std::optional<RunReport> rep;
  std::vector<CfState> after;
  {
    CheckpointWatch watch(db);
    Vehicle v(with_drivers(config("vio-kill-d", true), db, kSpeedup));
    EXPECT_EQ(v.status().state, "running");
    rep = v.wait(120);
    watch.finish();
    for (const auto& s : watch.seen)
      if (s.t_s > t_cp) after.push_back(s);
  }
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  // The report's totals cover the whole run: the track length within 3 m of the uninterrupted
  // run's. Up to 1.5 m is the ≤ 1 s flown again at 1.5 m/s from the checkpoint's pose; the rest
  // is geometry: the restored step flies straight from where the vehicle is to its goal, while
  // the uninterrupted one is still capturing the second leg at the kill (measured 1.51 m
  // shorter restored with the guidance whose look-ahead grows with speed and whose capture
  // holds the speed down until the turn is made; 0.1 m with the guidance before). Printed below.
  std::printf("track length: uninterrupted %.2f m, killed and restored %.2f m\n", ref_track_m, rep->track_length_m);
  EXPECT_NEAR(rep->track_length_m, ref_track_m, 3.0);
  EXPECT_GT(rep->track_length_m, 0.8 * ref_track_m);  // not the resumed part only

  auto d = storage::Database::open(db);
  // Estimate continuity, from the first checkpoint after the restore (0.5 s on): the filter
  // went on from the checkpointed state — its position moved by no more than the corrections
  // an uninterrupted filter makes between two checkpoints (one fix at most; the restored
  // plant's fresh GPS gives its first fix at once), its current estimate changed no more than
  // an uninterrupted one does, and its variance is the checkpointed one, not a fresh start's
  // (0.25 m²/s²). The exact continuity (state equal value for value, 5 cm one period on) is
  // MissionRunner.RestoreContinuesEveryTaskFromItsCheckpointedState.
  ASSERT_FALSE(after.empty());
  const CfState& next = after.front();
  const double jump = correction_m(*at_kill, next);
  std::printf("restored filter: first checkpoint %.2f s after the restore, correction %.3f m (uninterrupted max %.3f m); "
              "current (%.3f, %.3f) -> (%.3f, %.3f) m/s, its variance %.2e -> %.2e\n",
              next.t_s - t_cp, jump, ref_correction_max_m, at_kill->current.x(), at_kill->current.y(), next.current.x(),
              next.current.y(), at_kill->current_var, next.current_var);
  EXPECT_LT(next.t_s - t_cp, 0.6);
  EXPECT_LT(jump, std::max(0.5, ref_correction_max_m));
  EXPECT_LE((next.current - at_kill->current).norm(), ref_current_step_max + 0.01);
  EXPECT_LT(next.current_var, 2.0 * at_kill->current_var);
  EXPECT_LT(next.current_var, 0.01);

  const auto events = d.events_after(1, 0, 100000);
  int north_starts = 0, east_starts = 0, east_finishes = 0, resumed = 0, misfits = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    north_starts += events[i].kind == "fired" && events[i].name == "north.start";
    east_starts += events[i].kind == "fired" && events[i].name == "east.start";
    east_finishes += events[i].kind == "fired" && events[i].name == "east.finish";
    misfits += events[i].name == "restore.task_state";
    if (events[i].kind == "resumed") {
      ++resumed;
      EXPECT_NEAR(events[i].sim_time_s, t_cp, 1e-6);
    }
  }
  EXPECT_EQ(north_starts, 1);
  EXPECT_EQ(east_starts, 1);
  EXPECT_EQ(east_finishes, 1);
  EXPECT_EQ(resumed, 1);
  EXPECT_EQ(misfits, 0);
  EXPECT_EQ(d.run(1)->outcome, "completed");
  ::munmap(mem, sizeof(SharedLoop));
}

}  // namespace
}  // namespace gannet::runtime
