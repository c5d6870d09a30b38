#include "gannet/runtime/vehicle.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "gannet/engine/pnml.hpp"
#include "gannet/math/angles.hpp"
#include "gannet/math/geodesy.hpp"
#include "gannet/runtime/vehicle_io.hpp"
#include "gannet/storage/database.hpp"
#include "gannet/storage/log_writer.hpp"

namespace gannet::runtime {

missions::VehicleLimits vehicle_limits(const drivers::VehicleDefinition& v) {
  missions::VehicleLimits l{v.max_speed_mps(), 2.0 * v.length_m};
  if (v.battery.present()) l.battery = v.battery;
  l.hull = v.hull;
  return l;
}

missions::VehicleLookup vehicle_lookup() {
  return [](const std::string& name) -> std::optional<missions::VehicleLimits> {
    const auto r = drivers::resolve_vehicle(name);
    if (!r.ok()) return std::nullopt;
    return vehicle_limits(*r.vehicle);
  };
}

missions::VehicleLookup vehicle_lookup(const drivers::VehicleDefinition& v) {
  return [limits = vehicle_limits(v)](const std::string&) -> std::optional<missions::VehicleLimits> { return limits; };
}


namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::int64_t wall_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// FNV-1a of the plan text: the plan's content hash, its id.
std::string content_hash(std::string_view text) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : text) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string temp_db_path() {
  const char* dir = std::getenv("TMPDIR");
  std::string pattern = std::string(dir != nullptr && *dir != 0 ? dir : "/tmp") + "/gannet-run-XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) throw std::runtime_error("cannot create a temporary run log in " + pattern);
  ::close(fd);
  std::filesystem::remove(buf.data());  // Database::open creates it (an empty file is not a database)
  return buf.data();
}

/// A recorded input in a checkpoint: [cycle, name], then the sender and the argument when set
/// (older checkpoints hold only [cycle, name]).
json input_json(const RecordedInput& in) {
  json j = {in.cycle, in.name};
  if (!in.from.empty() || !in.arg.empty()) j.push_back(in.from);
  if (!in.arg.empty()) j.push_back(in.arg);
  return j;
}

RecordedInput input_from_json(const json& j) {
  RecordedInput in{j.at(0).get<std::uint64_t>(), j.at(1).get<std::string>(), {}, {}};
  if (j.size() > 2) in.from = j.at(2).get<std::string>();
  if (j.size() > 3) in.arg = j.at(3).get<std::string>();
  return in;
}

/// NaN (unknown) as JSON null and back: nlohmann writes non-finite doubles as null.
json maybe_number(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }
double number_or_nan(const json& j) { return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>(); }

/// A recorded contact report in a checkpoint: [cycle, id, stamp_ticks, has_position, n, e,
/// cog_rad, sog_mps, name, length_m]. Doubles round-trip exactly through JSON.
json contact_json(const RecordedContact& c) {
  const tasks::ContactReport& r = c.report;
  return {c.cycle, r.id, r.stamp.time_since_epoch().count(), r.has_position, r.pos_ned_m.x(), r.pos_ned_m.y(),
          maybe_number(r.cog_rad), maybe_number(r.sog_mps), std::string(r.name.data()), maybe_number(r.length_m)};
}

RecordedContact contact_from_json(const json& j) {
  RecordedContact c;
  c.cycle = j.at(0).get<std::uint64_t>();
  tasks::ContactReport& r = c.report;
  r.id = j.at(1).get<std::uint32_t>();
  r.stamp = math::Time{} + math::Duration(j.at(2).get<math::Duration::rep>());
  r.has_position = j.at(3).get<bool>();
  r.pos_ned_m = {j.at(4).get<double>(), j.at(5).get<double>()};
  r.cog_rad = number_or_nan(j.at(6));
  r.sog_mps = number_or_nan(j.at(7));
  r.name = tasks::contact_name(j.at(8).get<std::string>());
  r.length_m = number_or_nan(j.at(9));
  return c;
}

json executor_json(const engine::ExecutorSnapshot& s) {
  return {{"marking", s.marking}, {"latched", s.latched_events}, {"firings", s.firings}};
}

const char* state_of(const MissionRunner& r, const missions::CompiledMission& m) {
  const auto& ex = r.executor();
  if (ex.tokens(m.places.completed) > 0) return "completed";
  if (ex.tokens(m.places.aborted) > 0) return "aborted";
  if (r.finished()) return "failed";
  if (ex.tokens(m.places.paused) > 0) return "paused";
  return "running";
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

/// One run of a plan: the runner, its run-log bookkeeping, and what a replay needs.
struct Mission {
  std::int64_t run = 0;
  std::string plan_id;
  std::shared_ptr<const missions::CheckReport> check;
  SimOptions sim;
  std::unique_ptr<MissionRunner> runner;
  std::unique_ptr<storage::LogWriter> writer;
  std::size_t logged = 0;      ///< runner log entries already handed to the writer
  bool final_checkpoint = false;  ///< the checkpoint at the end is written
  double next_telemetry = 0;   ///< mission time of the next telemetry row
  double next_checkpoint = 0;  ///< mission time of the next checkpoint (the first after cycle 0)
  Clock::time_point wall_start;
  Clock::time_point last_health{};  ///< when publish() last rebuilt the tasks' and drivers' health
  std::vector<double> late_ms, compute_us;  ///< paced runs: wake-up lateness and per-cycle compute
  std::vector<engine::Tokens> marking_buf;  ///< publish(): the next marking and steps, swapped in
  std::vector<StepRecord> steps_buf;
  std::vector<double> checkpoint_us;  ///< building and pushing each checkpoint (control thread)
  std::size_t checkpoint_bytes = 0;   ///< the last one's JSON
  double last_link_s = 0;   ///< mission time of the last operator traffic the loop saw
  bool link_lost = false;   ///< the runner has been told (kInputLinkLost)
};

struct Vehicle::Impl {
  VehicleOptions opt;
  bool temp_db = false;

  mutable std::mutex db_mu;  // the reader/plan-store connection
  std::optional<storage::Database> db;
  mutable std::map<std::string, std::shared_ptr<const missions::CheckReport>> checked;  // by plan id (under db_mu)

  mutable std::mutex mu;  // everything below
  std::condition_variable cv;
  VehicleStatus status;
  std::deque<storage::EventRecord> live;  // recent events of status.run
  struct Command {
    std::string name;  ///< "pause" | "resume" | "abort" | kInputPlanStored
    std::string from;
    std::string arg;
  };
  std::deque<Command> commands;
  std::vector<tasks::ContactReport> contact_reports;  ///< POST /api/contacts, for the loop
  bool link_traffic = false;  // heartbeats or commands since the loop last looked
  std::unique_ptr<Mission> starting;      // handed to the control thread
  std::optional<RunReport> report;
  std::optional<LoopTiming> timing;
  std::vector<math::Vec2> true_track, est_track;
  std::vector<TraceSample> trace;
  std::shared_ptr<const missions::CompiledMission> net_mission;
  std::vector<engine::Tokens> marking;
  std::int64_t net_run = 0;
  std::string net_plan;
  bool mission_active = false;
  bool holding = false;        ///< keeping station after the last mission's end
  const Mission* publisher = nullptr;  ///< the mission whose status readers see (the latest started)
  bool release_requested = false;
  std::string release_from;  ///< who asked for the release
  bool stopping = false;
  std::uint64_t finished_runs = 0;
  std::thread thread;

  explicit Impl(VehicleOptions o) : opt(std::move(o)) {}

  // ---- plan store (caller threads) ----
  missions::VehicleLookup lookup() const {
    return vehicle_lookup(opt.vehicle);
  }

  std::shared_ptr<const missions::CheckReport> checked_plan(const std::string& id) const {
    std::lock_guard lock(db_mu);
    if (auto it = checked.find(id); it != checked.end()) return it->second;
    auto rec = db->plan(id);
    if (!rec) return nullptr;
    auto rechecked = std::make_shared<missions::CheckReport>(missions::check_plan(rec->plan_json, rec->name, lookup()));
    if (!rechecked->mission) return nullptr;
    checked.emplace(id, rechecked);
    return rechecked;
  }

  /// An alarm for the status (the newest 32 are kept). Control thread or callers.
  void raise_alarm(double t_s, std::string name, std::string message) {
    std::lock_guard lock(mu);
    status.alarms.push_back({t_s, std::move(name), std::move(message)});
    if (status.alarms.size() > 32) status.alarms.erase(status.alarms.begin());
    ++status.generation;
  }

  // ---- control thread ----
  void log_cycle(Mission& m, bool emit) {
    MissionRunner& r = *m.runner;
    const auto& log = r.log();
    const LoopSnapshot& s = r.snapshot();
    if (emit) {
      std::vector<storage::EventRecord> fresh;
      for (; m.logged < log.size(); ++m.logged) {
        const auto& e = log[m.logged];
        storage::EventRecord rec{e.seq, e.t_s, wall_ms(), e.kind.str(), e.name.str(), e.step.str(), e.detail.str()};
        if (m.writer && !m.writer->push(rec)) raise_alarm(e.t_s, "log.queue_full", "run log queue full at event " + std::to_string(e.seq) + ": the entry is not in the database");
        fresh.push_back(std::move(rec));
      }
      for (const auto& e : fresh)
        if (e.kind == "alarm") raise_alarm(e.sim_time_s, e.name, e.step.empty() ? e.detail_json : "step " + e.step + ": " + e.detail_json);
      if (!fresh.empty()) {
        std::lock_guard lock(mu);
        for (auto& e : fresh) live.push_back(std::move(e));
        while (live.size() > opt.live_events) live.pop_front();
        status.last_seq = live.back().seq;
      }
    } else {
      m.logged = log.size();
    }
    if (s.t_s >= m.next_telemetry) {
      m.next_telemetry += 1.0 / opt.log_telemetry_hz;
      if (emit)
        m.writer->push(storage::TelemetryRecord{.sim_time_s = s.t_s,
                                                .true_n_m = s.true_pos.x(),
                                                .true_e_m = s.true_pos.y(),
                                                .true_heading_rad = s.true_heading_rad,
                                                .true_speed_mps = s.speed_mps,
                                                .est_n_m = s.est_pos.x(),
                                                .est_e_m = s.est_pos.y(),
                                                .est_heading_rad = s.est_heading_rad,
                                                .est_speed_mps = s.est_speed_mps,
                                                .cmd_port_n = s.cmd_port_n,
                                                .cmd_stbd_n = s.cmd_stbd_n,
                                                .cross_track_m = s.cross_track_m,
                                                .step = s.step});
    }
    if ((s.t_s >= m.next_checkpoint && !r.finished()) || (r.finished() && !m.final_checkpoint)) {
      m.final_checkpoint = r.finished();
      m.next_checkpoint += checkpoint_period();
      if (emit) {
        const auto t0 = Clock::now();
        std::string state = checkpoint_state(m).dump();
        m.checkpoint_bytes = state.size();
        m.writer->push(storage::Checkpoint{log.empty() ? 0 : log.back().seq, s.t_s, std::move(state)});
        m.checkpoint_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      }
    }
  }

  double checkpoint_period() const { return opt.sim.io ? opt.driver_checkpoint_period_s : opt.checkpoint_period_s; }

  /// A TaskSnapshot in a checkpoint: [name, version, [values]], NaN as null and ±∞ as "inf" /
  /// "-inf" (JSON has neither).
  static json task_json(const std::string& name, const tasks::TaskSnapshot& t) {
    json values = json::array();
    for (const double v : t.values) {
      if (std::isnan(v)) values.push_back(nullptr);
      else if (std::isinf(v)) values.push_back(v > 0 ? "inf" : "-inf");
      else values.push_back(v);
    }
    return json::array({name, t.version, std::move(values)});
  }
  /// The inverse of task_json; throws if an entry is malformed.
  static std::pair<std::string, tasks::TaskSnapshot> task_from_json(const json& j) {
    std::pair<std::string, tasks::TaskSnapshot> out;
    out.first = j.at(0).get<std::string>();
    out.second.version = j.at(1).get<std::uint32_t>();
    for (const auto& v : j.at(2)) {
      if (v.is_null()) out.second.values.push_back(std::numeric_limits<double>::quiet_NaN());
      else if (v.is_string()) {
        const std::string text = v.get<std::string>();
        if (text != "inf" && text != "-inf") throw std::invalid_argument("task state: unknown value \"" + text + "\"");
        out.second.values.push_back(text == "inf" ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity());
      } else out.second.values.push_back(v.get<double>());
    }
    return out;
  }

  static json checkpoint_state(const Mission& m) {
    const MissionRunner& r = *m.runner;
    json inputs = json::array();
    for (const auto& in : r.inputs()) inputs.push_back(input_json(in));
    json contacts = json::array();
    for (const auto& c : r.recorded_contacts()) contacts.push_back(contact_json(c));
    json steps = json::array();
    for (const auto& s : r.steps()) steps.push_back({{"id", s.id}, {"state", step_state_name(s.state)}, {"t_start", s.t_start}, {"t_end", s.t_end}});
    const LoopSnapshot& s = r.snapshot();
    // With drivers (restored, not replayed) the tasks' own states too; a simulated run's
    // replay rebuilds them, and its checkpoints stay as they were.
    const bool drivers = m.sim.io != nullptr;
    const RunnerState st = r.state(drivers);
    json clocks = st.step_clocks_s;
    json running = json::array();
    for (const auto& [i, seg] : st.running) running.push_back({i, seg ? json(*seg) : json(nullptr)});
    json out = {{"version", 1},
                {"cycle", r.cycles()},
                {"t_s", r.time_s()},
                {"executor", executor_json(r.executor().snapshot())},
                {"inputs", inputs},
                {"steps", steps},
                {"clocks", clocks},
                {"running", running},
                {"pose", {{"n", st.pos_ned_m.x()}, {"e", st.pos_ned_m.y()}, {"heading_rad", st.heading_rad}}},
                {"battery", {{"used_j", st.energy_used_j}, {"low", st.battery_low}}},
                {"nav_degraded", st.nav_degraded},
                {"actuator_fault", st.actuator_fault},
                {"start", {{"pending", st.start_pending}, {"wait_s", st.start_wait_s}}},
                {"truth", {{"n", s.true_pos.x()}, {"e", s.true_pos.y()}, {"heading_rad", s.true_heading_rad}}}};
    // Only when there are any: a checkpoint from before API contacts were recorded still
    // compares equal to its replay.
    if (!contacts.empty()) out["contacts"] = std::move(contacts);
    if (drivers) {
      json tasks = json::array();
      for (const auto& [name, t] : st.tasks) tasks.push_back(task_json(name, t));
      out["tasks"] = std::move(tasks);
    }
    return out;
  }

  /// The RunnerState of a checkpoint's JSON (for a restore without replay).
  static RunnerState runner_state(const json& j, std::uint64_t last_seq) {
    RunnerState st;
    const json& ex = j.at("executor");
    st.executor.marking = ex.at("marking").get<std::vector<engine::Tokens>>();
    st.executor.latched_events = ex.at("latched").get<decltype(st.executor.latched_events)>();
    st.executor.firings = ex.at("firings").get<std::uint64_t>();
    for (const auto& s : j.at("steps")) {
      StepState state = StepState::Pending;
      if (!parse_step_state(s.at("state").get<std::string>(), state))
        throw std::invalid_argument("checkpoint: unknown step state \"" + s.at("state").get<std::string>() + "\"");
      st.steps.push_back({s.at("id").get<std::string>(), state, s.at("t_start").get<double>(), s.at("t_end").get<double>()});
    }
    st.step_clocks_s = j.at("clocks").get<std::vector<double>>();
    for (const auto& r : j.at("running"))
      st.running.emplace_back(r.at(0).get<std::size_t>(),
                              r.at(1).is_null() ? std::nullopt : std::optional<std::size_t>(r.at(1).get<std::size_t>()));
    for (const auto& in : j.at("inputs")) st.inputs.push_back(input_from_json(in));
    for (const auto& c : j.value("contacts", json::array())) st.contacts.push_back(contact_from_json(c));
    st.cycles = j.at("cycle").get<std::uint64_t>();
    st.t_s = j.at("t_s").get<double>();
    st.last_seq = last_seq;
    st.pos_ned_m = {j.at("pose").at("n").get<double>(), j.at("pose").at("e").get<double>()};
    st.heading_rad = j.at("pose").at("heading_rad").get<double>();
    if (j.contains("battery")) {  // checkpoints before the battery supervisor have none
      st.energy_used_j = j.at("battery").at("used_j").get<double>();
      st.battery_low = j.at("battery").at("low").get<bool>();
    }
    st.nav_degraded = j.value("nav_degraded", false);
    st.actuator_fault = j.value("actuator_fault", false);  // checkpoints before the actuator monitor have none
    if (j.contains("start")) {  // checkpoints before the start gate: started at the first cycle
      st.start_pending = j.at("start").at("pending").get<bool>();
      st.start_wait_s = j.at("start").at("wait_s").get<double>();
    }
    // Checkpoints before the tasks' states were kept have none: the tasks start afresh. An
    // entry that does not parse is handed on as a version no task has, so the runner logs it
    // and that task starts afresh; the rest are restored.
    for (const auto& t : j.value("tasks", json::array())) {
      try {
        st.tasks.push_back(task_from_json(t));
      } catch (const std::exception&) {
        const std::string name = t.is_array() && !t.empty() && t[0].is_string() ? t[0].get<std::string>() : std::string("?");
        st.tasks.emplace_back(name, tasks::TaskSnapshot{.version = ~std::uint32_t{0}, .values = {}});
      }
    }
    return st;
  }

  /// Publishes the loop's state to the status readers. Built outside the lock: readers never
  /// wait on the loop's copying; with `unless_busy` the loop does not wait on theirs either
  /// (false: a reader held the lock, nothing was published, try again next cycle). The tasks'
  /// and drivers' health (a p99 over each task's last 128 runs) is rebuilt at most 4 times a
  /// second: it is read at the UI's 2 s poll and costs more than the rest of a publication.
  bool publish(Mission& m, bool unless_busy = false) {
    const MissionRunner& r = *m.runner;
    const auto now = Clock::now();
    const bool health_due = !unless_busy || now - m.last_health >= std::chrono::milliseconds(250);
    std::vector<TaskHealth> tasks;
    std::vector<DriverHealth> driver_health;
    if (health_due) {
      tasks = r.task_health();
      if (m.sim.io) driver_health = m.sim.io->health();
    }
    // Into the mission's spare buffers, swapped with the status's under the lock: once their
    // capacity is reached, a publication copies without allocating (but for a step id longer
    // than any before it, and the health rebuilt 4 times a second).
    const auto now_marking = r.executor().marking();
    m.marking_buf.assign(now_marking.begin(), now_marking.end());
    m.steps_buf = r.steps();
    std::unique_lock lock(mu, std::defer_lock);
    if (unless_busy) {
      if (!lock.try_lock()) return false;
    } else {
      lock.lock();
    }
    if (health_due) m.last_health = now;
    // Only the latest mission publishes: a held one that a new start superseded must not
    // write its run back over the new run's status.
    if (publisher != &m) return true;
    status.state = state_of(r, *m.check->mission);
    status.run = m.run;
    status.plan_id = m.plan_id;
    status.plan_name = m.check->plan->name;
    status.loop = r.snapshot();
    std::swap(status.steps, m.steps_buf);
    if (health_due) {
      status.tasks = std::move(tasks);
      status.drivers = std::move(driver_health);
    }
    status.simulated = !m.sim.io || !m.sim.io->live_navigation();
    status.link_lost = m.link_lost;
    ++status.generation;
    std::swap(marking, m.marking_buf);
    return true;
  }

  void finish(Mission& m) {
    log_cycle(m, true);
    m.writer->flush();
    if (auto err = m.writer->error()) raise_alarm(m.runner->time_s(), "log.error", "run log: " + *err);
    RunReport rep = m.runner->report();
    rep.wall_time_s = std::chrono::duration<double>(Clock::now() - m.wall_start).count();
    try {
      std::lock_guard lock(db_mu);
      db->end_run(m.run, rep.outcome, wall_ms());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gannet: run log: %s\n", e.what());
    }
    publish(m);
    std::lock_guard lock(mu);
    report = rep;
    if (!m.compute_us.empty()) {
      timing = LoopTiming{m.compute_us.size(),          percentile(m.late_ms, 0.5),    percentile(m.late_ms, 0.99),
                          percentile(m.late_ms, 1.0),   percentile(m.compute_us, 0.5), percentile(m.compute_us, 0.99),
                          percentile(m.compute_us, 1.0)};
      timing->checkpoints = m.checkpoint_us.size();
      if (!m.checkpoint_us.empty()) {
        timing->checkpoint_p50_us = percentile(m.checkpoint_us, 0.5);
        timing->checkpoint_max_us = percentile(m.checkpoint_us, 1.0);
      }
      timing->checkpoint_bytes = m.checkpoint_bytes;
      if (m.writer) {
        const auto ws = m.writer->stats();
        timing->commit_max_ms = ws.max_commit_ms;
        timing->commits = ws.batches;
      }
    } else
      timing.reset();
    true_track = m.runner->true_track();
    est_track = m.runner->est_track();
    trace = m.runner->trace();
    mission_active = false;
    ++finished_runs;
    cv.notify_all();
  }

  /// Runs one mission to its end (or until the vehicle stops).
  void fly(Mission& m) {
    MissionRunner& r = *m.runner;
    const double pace = opt.speedup;
    const double dt = 1.0 / m.sim.control_rate_hz;
    m.wall_start = Clock::now();
    const auto start = Clock::now();
    const std::uint64_t c0 = r.cycles();
    auto deadline = start;
    auto last_publish = Clock::now();
    m.last_link_s = r.time_s();  // started (or resumed) by someone on the link
    if (pace > 0) {
      // The loop's timing samples (exact percentiles at the end) are reserved for twice the
      // plan's estimate and ten minutes: a run that keeps to it never grows them in the loop.
      const double expected = (2.0 * m.sim.planned_duration_s + 600.0) * m.sim.control_rate_hz;
      const auto n = static_cast<std::size_t>(std::clamp(expected, 0.0, 4.0e6));
      m.late_ms.reserve(n);
      m.compute_us.reserve(n);
    }
    bool more = true;
    while (more) {
      // Commands and stop requests: under the lock, once a cycle when paced, every 64 cycles when not.
      // Paced, the loop never waits for a reader holding the lock (an API thread copying the
      // status or a page of events): it takes the commands at the next cycle instead.
      std::unique_lock lock(mu, std::defer_lock);
      if (pace > 0 ? lock.try_lock() : ((r.cycles() & 63u) == 0 && (lock.lock(), true))) {
        if (stopping) break;
        // The link supervisor (limits.link_timeout_s), in mission time: its verdicts are
        // posted like commands, so a resumed run replays them at their cycles.
        if (link_traffic || !commands.empty()) {
          link_traffic = false;
          m.last_link_s = r.time_s();
          if (m.link_lost) {
            m.link_lost = false;
            r.post(kInputLinkRegained);
          }
        }
        const auto& timeout = m.check->plan->limits.link_timeout_s;
        if (timeout && !m.link_lost && r.time_s() - m.last_link_s > *timeout) {
          m.link_lost = true;
          r.post(kInputLinkLost);
        }
        while (!commands.empty()) {
          Command& c = commands.front();
          r.post(std::move(c.name), std::move(c.from), std::move(c.arg));
          commands.pop_front();
        }
        for (const auto& c : contact_reports) r.push_contact(c);
        contact_reports.clear();
        lock.unlock();
      }
      const auto woke = Clock::now();
      if (pace > 0 && r.cycles() > c0) m.late_ms.push_back(std::chrono::duration<double, std::milli>(woke - deadline).count());
      more = r.cycle();
      if (pace > 0) m.compute_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - woke).count());
      log_cycle(m, true);
      if (pace > 0 || (r.cycles() & 63u) == 0) {
        const auto now = Clock::now();
        // At most every 10 ms of wall time (every cycle of a 50 Hz real-time loop; not every
        // cycle of a sped-up one): readers poll at 5 ms, and a publication copies the status.
        if (now - last_publish >= std::chrono::milliseconds(10) && publish(m, pace > 0)) last_publish = now;
      }
      if (pace > 0 && more) {
        deadline = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(static_cast<double>(r.cycles() - c0) * dt / pace));
        std::this_thread::sleep_until(deadline);
      }
    }
    if (!more) {
      if (m.sim.after_s > 0) hold(m, m.sim.after_s, pace);  // scored: the report's hold_after_max_m
      finish(m);
      hold(m, -1, pace);
    } else {  // stopped with the mission unfinished: checkpoint it so a restart resumes here
      log_cycle(m, true);
      m.writer->push(storage::Checkpoint{r.log().empty() ? 0 : r.log().back().seq, r.snapshot().t_s, checkpoint_state(m).dump()});
      m.writer->flush();
      m.writer.reset();
      RunReport rep = r.report();
      rep.outcome = "stopped";
      rep.wall_time_s = std::chrono::duration<double>(Clock::now() - m.wall_start).count();
      std::lock_guard lock(mu);
      report = rep;
      true_track = r.true_track();
      est_track = r.est_track();
      trace = r.trace();
    }
  }

  /// After the mission's end: keep station where it ended (REFERENCE: the vehicle is never
  /// left uncontrolled) for `duration_s` of mission time (< 0: until released, a new mission
  /// starts or the vehicle stops). Paced like the mission; a fast run holds in real time, so
  /// an idle vehicle does not spin.
  void hold(Mission& m, double duration_s, double pace) {
    MissionRunner& r = *m.runner;
    if (!r.holding()) return;
    const double dt = 1.0 / m.sim.control_rate_hz;
    const double hold_pace = duration_s >= 0 && pace <= 0 ? 0.0 : (pace > 0 ? pace : 1.0);
    const double t0 = r.time_s();
    const auto start = Clock::now();
    std::uint64_t n = 0;
    if (duration_s < 0) {
      std::lock_guard lock(mu);
      holding = true;
      release_requested = false;
    }
    auto last_publish = Clock::now();
    bool released = false;
    std::string from;
    while (duration_s < 0 || r.time_s() - t0 < duration_s - 1e-9) {
      if (hold_pace > 0 || (n & 63u) == 0) {
        std::lock_guard lock(mu);
        if (stopping || (duration_s < 0 && starting != nullptr)) break;
        if (release_requested) {
          release_requested = false;
          released = true;
          from = std::move(release_from);
        }
      }
      if (released) {
        r.release(from);
        log_cycle(m, true);
        break;
      }
      r.hold_cycle();
      ++n;
      if (duration_s >= 0) log_cycle(m, true);
      if (const auto now = Clock::now(); now - last_publish >= std::chrono::milliseconds(10)) {
        last_publish = now;
        publish(m);
      }
      if (hold_pace > 0)
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(static_cast<double>(n) * dt / hold_pace)));
    }
    if (duration_s < 0) {
      {
        std::lock_guard lock(mu);
        holding = false;
      }
      publish(m);
      if (m.writer) {
        m.writer->flush();
        m.writer.reset();
      }
    }
  }

  void control_thread() {
    while (true) {
      std::unique_ptr<Mission> m;
      {
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return stopping || starting != nullptr; });
        if (stopping) return;
        m = std::move(starting);
      }
      fly(*m);
      std::lock_guard lock(mu);
      if (stopping) return;
    }
  }

  /// Builds a mission's runner and writer; replays `cp` (a checkpoint state) if given.
  std::unique_ptr<Mission> make_mission(std::int64_t run, const std::string& plan_id,
                                        std::shared_ptr<const missions::CheckReport> check, SimOptions sim) {
    auto m = std::make_unique<Mission>();
    m->run = run;
    m->plan_id = plan_id;
    m->check = std::move(check);
    m->sim = std::move(sim);
    if (opt.speedup > 0) m->sim.task_timing_every = 1;  // real time: time every run of every task
    m->runner = std::make_unique<MissionRunner>(*m->check->mission, opt.vehicle, m->sim);
    return m;
  }

  void resume_unfinished() {
    std::optional<storage::RunRecord> run;
    std::optional<storage::Checkpoint> cp;
    {
      std::lock_guard lock(db_mu);
      run = db->unfinished_run();
      if (!run) return;
      cp = db->rewind_to_checkpoint(run->id);
    }
    auto fail = [&](const std::string& why) {
      std::fprintf(stderr, "gannet: cannot resume run %lld: %s; marking it failed\n", static_cast<long long>(run->id), why.c_str());
      std::lock_guard lock(db_mu);
      db->end_run(run->id, "failed", wall_ms());
    };
    auto check = checked_plan(run->plan_hash);
    if (!check) return fail("its plan " + run->plan_hash + " is missing or no longer compiles");
    SimOptions sim = opt.sim;
    try {
      const json cfg = json::parse(run->config_json);
      sim.seed = run->seed;
      sim.control_rate_hz = cfg.value("control_rate_hz", sim.control_rate_hz);
      if (cfg.contains("current_ned_mps")) sim.current_ned_mps = {cfg["current_ned_mps"][0].get<double>(), cfg["current_ned_mps"][1].get<double>()};
      sim.time_limit_s = cfg.value("time_limit_s", 0.0);
      sim.planned_length_m = cfg.value("planned_length_m", check->stats.length_m);
      sim.planned_duration_s = cfg.value("planned_duration_s", check->stats.duration_s);
      sim.started_by = cfg.value("started_by", std::string());  // runs started before it was recorded: {}
      sim.scripted_events.clear();
      for (const auto& e : cfg.value("scripted_events", json::array())) sim.scripted_events.emplace_back(e[0].get<double>(), e[1].get<std::string>());
      // What the run was rehearsing (gannet sim --gps-outage, --thruster-fault, --charge): the
      // replay must see it again or it comes out different. Runs logged before they were
      // recorded keep the options given now.
      if (cfg.contains("gps_outages")) {
        sim.gps_outages.clear();
        for (const auto& o : cfg["gps_outages"]) sim.gps_outages.emplace_back(o[0].get<double>(), o[1].get<double>());
      }
      // The start gate the run was started with; runs logged before it existed started at once.
      const json gate = cfg.value("start_gate", json{{"start_now", true}});
      sim.start_now = gate.value("start_now", true);
      sim.start_position_sigma_m = gate.value("position_sigma_m", sim.start_position_sigma_m);
      sim.start_current_sigma_mps = gate.value("current_sigma_mps", sim.start_current_sigma_mps);
      sim.start_timeout_s = gate.value("timeout_s", sim.start_timeout_s);
      if (cfg.contains("thruster_faults")) {
        sim.thruster_faults.clear();
        for (const auto& f : cfg["thruster_faults"])
          sim.thruster_faults.push_back({f[0].get<double>(), f[1].get<double>(), f[2].get<double>()});
      }
      sim.battery_charge = cfg.value("battery_charge", sim.battery_charge);
    } catch (const std::exception& e) {
      return fail(std::string("its configuration does not parse: ") + e.what());
    }
    auto m = make_mission(run->id, run->plan_hash, check, sim);
    // Replay: the simulated run is deterministic given its seed, options and the recorded
    // inputs (operator commands with their senders, API contact reports) with the cycles that
    // read them, so running it again up to the checkpoint's cycle rebuilds every state
    // (vehicle, sensors and their noise, filters, behaviours, net) exactly. The checkpoint
    // state, the last seq and the stored log then prove it: any difference refuses.
    std::uint64_t target = 0;
    std::uint64_t last_seq = 0;
    json state;
    if (cp) {
      try {
        state = json::parse(cp->state);
        target = state.at("cycle").get<std::uint64_t>();
        last_seq = cp->last_seq;
      } catch (const std::exception& e) {
        return fail(std::string("its checkpoint does not parse: ") + e.what());
      }
    }
    if (opt.sim.io) {
      // Real drivers in the loop: no replay (it would command the thrusters again, and the
      // sea would answer differently). Restore the net, the steps and their clocks, and the
      // running paths' progress; the filters start again from the sensors.
      if (!cp) return fail("it has no checkpoint to restore");
      try {
        m->runner->restore(runner_state(state, last_seq));
      } catch (const std::exception& e) {
        return fail(std::string("its checkpoint does not fit the mission: ") + e.what());
      }
      m->next_telemetry = cp->sim_time_s + 1.0 / opt.log_telemetry_hz;
      m->next_checkpoint = cp->sim_time_s + checkpoint_period();
      return continue_resumed(std::move(m), *run, *check, target, last_seq, "restored");
    }
    if (const auto why = replay_to_checkpoint(*m, run->id, cp ? &state : nullptr, target, last_seq)) return fail(*why);
    continue_resumed(std::move(m), *run, *check, target, last_seq, "replayed");
  }

  /// Replays a fresh mission `m` to the checkpoint `state` (null: none yet, from the start) at
  /// cycle `target`, feeding the recorded inputs and contact reports at their cycles, and proves
  /// the result (state, seq and log) equal to what was stored. Returns why not, if not.
  std::optional<std::string> replay_to_checkpoint(Mission& m, std::int64_t run, const json* state, std::uint64_t target,
                                                  std::uint64_t last_seq) {
    std::vector<RecordedInput> inputs;
    std::vector<RecordedContact> contacts;
    try {
      if (state != nullptr) {
        for (const auto& in : state->at("inputs")) inputs.push_back(input_from_json(in));
        for (const auto& c : state->value("contacts", json::array())) contacts.push_back(contact_from_json(c));
      }
    } catch (const std::exception& e) {
      return std::string("its checkpoint's recorded inputs do not parse: ") + e.what();
    }
    std::size_t next_input = 0, next_contact = 0;
    MissionRunner& r = *m.runner;
    while (r.cycles() < target) {
      while (next_input < inputs.size() && inputs[next_input].cycle == r.cycles()) {
        RecordedInput& in = inputs[next_input++];
        if (in.name == kInputResumed) r.resumed(in.arg);  // an earlier resume: logged before the cycle
        else r.post(in.name, in.from, in.arg);
      }
      while (next_contact < contacts.size() && contacts[next_contact].cycle == r.cycles()) r.push_contact(contacts[next_contact++].report);
      if (!r.cycle()) break;
      log_cycle(m, false);
    }
    // A resume at the checkpoint's own cycle (stopped again before a cycle ran) is in its log.
    while (next_input < inputs.size() && inputs[next_input].cycle == r.cycles() && inputs[next_input].name == kInputResumed)
      r.resumed(inputs[next_input++].arg);
    const std::uint64_t replayed_seq = r.log().empty() ? 0 : r.log().back().seq;
    // The whole checkpoint state (cycle, time, net marking, step records, true pose, inputs,
    // contacts) must come out identical: JSON doubles round-trip exactly. A checkpoint written
    // before a field existed (the battery, the supervisors' latches) is compared on the fields
    // it has.
    json replayed = state != nullptr ? checkpoint_state(m) : json();
    if (state != nullptr)
      for (auto it = replayed.begin(); it != replayed.end();) it = state->contains(it.key()) ? std::next(it) : replayed.erase(it);
    if (r.cycles() != target || replayed_seq != last_seq || (state != nullptr && replayed != *state))
      return "replaying it to its checkpoint (cycle " + std::to_string(target) + ", seq " + std::to_string(last_seq) +
             ") gave a different state (cycle " + std::to_string(r.cycles()) + ", seq " + std::to_string(replayed_seq) + ")";
    if (const auto diff = log_difference(run, r.log(), last_seq))
      return "replaying it to its checkpoint gave a different log: " + *diff;
    // Read but not yet acted on (an earlier resume at this very cycle is already in the log).
    for (; next_input < inputs.size(); ++next_input)
      if (inputs[next_input].name != kInputResumed) r.post(inputs[next_input].name, inputs[next_input].from, inputs[next_input].arg);
    for (; next_contact < contacts.size(); ++next_contact) r.push_contact(contacts[next_contact].report);
    return std::nullopt;
  }

  /// The first difference between the stored events of `run` up to `last_seq` and the replay's
  /// log (kind, name, step, detail and mission time of each), or nullopt when they agree.
  std::optional<std::string> log_difference(std::int64_t run, const std::vector<LogEntry>& log, std::uint64_t last_seq) {
    std::vector<storage::EventRecord> stored;
    {
      std::lock_guard lock(db_mu);
      std::uint64_t after = 0;
      while (after < last_seq) {
        auto page = db->events_after(run, after, 10000);
        if (page.empty()) break;
        after = page.back().seq;
        for (auto& e : page)
          if (e.seq <= last_seq) stored.push_back(std::move(e));
      }
    }
    if (stored.size() != last_seq || log.size() < last_seq)
      return "the run log holds " + std::to_string(stored.size()) + " events up to seq " + std::to_string(last_seq) + ", the replay " +
             std::to_string(std::min<std::size_t>(log.size(), last_seq));
    for (std::size_t i = 0; i < stored.size(); ++i) {
      const storage::EventRecord& a = stored[i];
      const LogEntry& b = log[i];
      if (a.seq != b.seq || a.kind != b.kind || a.name != b.name || a.step != b.step || a.detail_json != b.detail ||
          a.sim_time_s != b.t_s)
        return "event " + std::to_string(a.seq) + " is " + a.kind + " " + a.name + " " + a.detail_json + " at t = " +
               std::to_string(a.sim_time_s) + " s in the log, " + b.kind.str() + " " + b.name.str() + " " + b.detail.str() + " at t = " +
               std::to_string(b.t_s) + " s in the replay";
    }
    return std::nullopt;
  }

  void continue_resumed(std::unique_ptr<Mission> m, const storage::RunRecord& run, const missions::CheckReport& check,
                        std::uint64_t cycle, std::uint64_t last_seq, const char* how) {
    MissionRunner& r = *m->runner;
    m->logged = r.log().size();
    r.resumed(how);
    m->writer = std::make_unique<storage::LogWriter>(db->path(), run.id);
    std::fprintf(stderr, "gannet: resumed run %lld (plan %s) at t = %.1f s, cycle %llu, after event %llu (%s)\n",
                 static_cast<long long>(run.id), check.plan->name.c_str(), r.time_s(), static_cast<unsigned long long>(cycle),
                 static_cast<unsigned long long>(last_seq), how);
    {
      std::lock_guard lock(mu);
      mission_active = true;
      net_mission = std::shared_ptr<const missions::CompiledMission>(m->check, &*m->check->mission);
      net_run = run.id;
      net_plan = run.plan_hash;
      publisher = m.get();
    }
    publish(*m);
    std::lock_guard lock(mu);
    starting = std::move(m);
    cv.notify_all();
  }
};

Vehicle::Vehicle(VehicleOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& I = *impl_;
  if (I.opt.db_path.empty()) {
    I.opt.db_path = temp_db_path();
    I.temp_db = true;
  }
  I.db.emplace(storage::Database::open(I.opt.db_path));
  I.status.vehicle = I.opt.vehicle.name;
  I.thread = std::thread([&I] { I.control_thread(); });
  try {
    I.resume_unfinished();
  } catch (...) {
    {
      std::lock_guard lock(I.mu);
      I.stopping = true;
    }
    I.cv.notify_all();
    I.thread.join();
    throw;
  }
}

void Vehicle::stop() {
  Impl& I = *impl_;
  {
    std::lock_guard lock(I.mu);
    I.stopping = true;
  }
  I.cv.notify_all();
  if (I.thread.joinable()) I.thread.join();
}

Vehicle::~Vehicle() {
  Impl& I = *impl_;
  stop();
  if (I.temp_db) {
    const std::string path = I.opt.db_path;
    I.db.reset();
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix, ec);
  }
}

const std::string& Vehicle::name() const noexcept { return impl_->opt.vehicle.name; }
const drivers::VehicleDefinition& Vehicle::definition() const noexcept { return impl_->opt.vehicle; }

namespace {

/// One frame (the plan's origin): with latitude/longitude navigation a plan needs an origin,
/// and a vehicle config origin far from the plan's is reported.
void check_frame(missions::CheckReport& report, const VehicleIo& io) {
  const auto driver_origin = io.driver_origin();
  if (!driver_origin) return;
  const missions::Plan& plan = *report.plan;
  if (!plan.origin_lat_deg || !plan.origin_lon_deg) {
    report.errors.push_back({"point.needs_origin", "/origin",
                             "this vehicle navigates by latitude/longitude (its nav drivers): the plan needs an "
                             "\"origin\" {lat, lon} to place its points",
                             ""});
    report.invalid_ = true;
    return;
  }
  const math::Vec2 offset = math::LocalTangentPlane(*driver_origin)
                                .to_ned_horizontal(math::deg_to_rad(*plan.origin_lat_deg), math::deg_to_rad(*plan.origin_lon_deg));
  if (offset.norm() > kOriginWarningDistanceM) {
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "the plan's origin is %.1f km from the vehicle config's origin (%.6f, %.6f): the mission is flown "
                  "in the plan's frame; check that this plan is meant for this vehicle",
                  offset.norm() / 1000.0, math::rad_to_deg(driver_origin->lat_rad), math::rad_to_deg(driver_origin->lon_rad));
    report.warnings.push_back({"origin.far_from_vehicle", "/origin", msg, ""});
  }
}

}  // namespace

UploadResult Vehicle::upload_plan(std::string_view text, std::string_view source, std::string_view from) {
  Impl& I = *impl_;
  UploadResult out;
  auto report = std::make_shared<missions::CheckReport>(missions::check_plan(text, source, I.lookup()));
  if (report->valid() && report->plan && I.opt.sim.io) check_frame(*report, *I.opt.sim.io);
  if (report->valid() && report->verified()) {
    out.plan_id = content_hash(text);
    std::ostringstream pnml;
    engine::write_pnml(report->mission->net, pnml);
    {
      std::lock_guard lock(I.db_mu);
      I.db->put_plan({out.plan_id, report->plan->name, std::string(text), pnml.str(), wall_ms()});
      I.checked.emplace(out.plan_id, report);
    }
    // A running mission's log notes it (with its sender), as an input so that a replay logs it again.
    std::lock_guard lock(I.mu);
    if (I.mission_active) I.commands.push_back({kInputPlanStored, std::string(from), out.plan_id});
  }
  out.report = *report;
  return out;
}

std::vector<storage::PlanRecord> Vehicle::plans() const {
  std::lock_guard lock(impl_->db_mu);
  return impl_->db->plans();
}

std::optional<storage::PlanRecord> Vehicle::plan(const std::string& plan_id) const {
  std::lock_guard lock(impl_->db_mu);
  return impl_->db->plan(plan_id);
}

std::shared_ptr<const missions::Plan> Vehicle::parsed_plan(const std::string& plan_id) const {
  auto c = impl_->checked_plan(plan_id);
  return c ? c->plan : nullptr;
}

CommandResult Vehicle::start(const std::string& plan_id, std::vector<std::pair<double, std::string>> scripted_events,
                             std::string_view from) {
  Impl& I = *impl_;
  {
    std::lock_guard lock(I.mu);
    if (I.mission_active)
      return {CommandResult::Code::Conflict, "a mission is " + I.status.state + " (run " + std::to_string(I.status.run.value_or(0)) +
                                                 "): abort it or wait for its end", I.status.run, I.status.state};
  }
  auto check = I.checked_plan(plan_id);
  if (!check) return {CommandResult::Code::NotFound, "no plan " + plan_id + " is stored on this vehicle", std::nullopt, ""};
  SimOptions sim = I.opt.sim;
  sim.planned_length_m = check->stats.length_m;
  sim.planned_duration_s = check->stats.duration_s;
  sim.scripted_events = std::move(scripted_events);
  sim.started_by = std::string(from);
  json scripted = json::array();
  for (const auto& [t, e] : sim.scripted_events) scripted.push_back({t, e});
  json outages = json::array();
  for (const auto& [begin, end] : sim.gps_outages) outages.push_back({begin, end});
  json faults = json::array();
  for (const auto& f : sim.thruster_faults) faults.push_back({f.t_s, f.port, f.stbd});
  storage::RunRecord rec;
  rec.plan_hash = plan_id;
  rec.vehicle = I.opt.vehicle.name;
  rec.seed = sim.seed;
  rec.started_wall_ms = wall_ms();
  rec.config_json = json{{"control_rate_hz", sim.control_rate_hz},
                         {"current_ned_mps", {sim.current_ned_mps.x(), sim.current_ned_mps.y()}},
                         {"time_limit_s", sim.time_limit_s},
                         {"planned_length_m", sim.planned_length_m},
                         {"planned_duration_s", sim.planned_duration_s},
                         {"scripted_events", scripted},
                         {"started_by", sim.started_by},
                         {"gps_outages", outages},
                         {"thruster_faults", faults},
                         {"battery_charge", sim.battery_charge},
                         {"start_gate", {{"start_now", sim.start_now},
                                         {"position_sigma_m", sim.start_position_sigma_m},
                                         {"current_sigma_mps", sim.start_current_sigma_mps},
                                         {"timeout_s", sim.start_timeout_s}}},
                         {"speedup", I.opt.speedup}}
                        .dump();
  std::lock_guard lock(I.mu);  // held across begin_run so that two starts cannot both pass
  if (I.mission_active)
    return {CommandResult::Code::Conflict, "a mission is " + I.status.state + ": abort it or wait for its end", I.status.run,
            I.status.state};
  std::int64_t run = 0;
  {
    std::lock_guard dlock(I.db_mu);
    run = I.db->begin_run(rec);
  }
  auto m = I.make_mission(run, plan_id, check, sim);
  m->writer = std::make_unique<storage::LogWriter>(I.opt.db_path, run);
  I.mission_active = true;
  I.live.clear();
  I.commands.clear();
  I.report.reset();
  I.status.state = "running";
  I.status.run = run;
  I.status.plan_id = plan_id;
  I.status.plan_name = check->plan->name;
  I.status.last_seq = 0;
  I.status.steps = m->runner->steps();
  ++I.status.generation;
  I.net_mission = std::shared_ptr<const missions::CompiledMission>(check, &*check->mission);
  I.net_run = run;
  I.net_plan = plan_id;
  I.publisher = m.get();
  I.starting = std::move(m);
  I.cv.notify_all();
  return {CommandResult::Code::Ok, "", run, "running"};
}

CommandResult Vehicle::release(std::string_view from) {
  Impl& I = *impl_;
  std::lock_guard lock(I.mu);
  if (!I.holding)
    return {CommandResult::Code::Conflict,
            I.mission_active ? "a mission is " + I.status.state + ": the vehicle is not holding station after an end"
                             : "the vehicle is not holding station",
            I.status.run, I.status.state};
  I.release_requested = true;
  I.release_from = std::string(from);
  return {CommandResult::Code::Ok, "", I.status.run, I.status.state};
}

void Vehicle::heartbeat() {
  std::lock_guard lock(impl_->mu);
  impl_->link_traffic = true;
}

CommandResult Vehicle::report_contact(const ContactInput& c) {
  Impl& I = *impl_;
  std::lock_guard lock(I.mu);
  if (!I.mission_active && !I.holding)
    return {CommandResult::Code::Conflict, "no mission is running: contacts are tracked by a mission's loop", I.status.run,
            I.status.state};
  if (I.contact_reports.size() >= tasks::ContactTracker::kQueue)
    return {CommandResult::Code::Conflict, "64 contact reports are already waiting for the loop", I.status.run, I.status.state};
  tasks::ContactReport r;
  r.id = c.id;
  r.stamp = math::Time{} + std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(c.t_s));
  r.has_position = true;
  if (c.geodetic) {
    const missions::Plan* plan = I.net_mission ? I.net_mission->plan.get() : nullptr;
    if (plan == nullptr || !plan->origin_lat_deg || !plan->origin_lon_deg)
      return {CommandResult::Code::Invalid, "/position: {lat, lon} needs a plan with an origin; this mission's plan has none (send {n, e})",
              I.status.run, I.status.state};
    const math::LocalTangentPlane ltp({math::deg_to_rad(*plan->origin_lat_deg), math::deg_to_rad(*plan->origin_lon_deg), 0.0});
    r.pos_ned_m = ltp.to_ned_horizontal(math::deg_to_rad(c.lat_deg), math::deg_to_rad(c.lon_deg));
  } else {
    r.pos_ned_m = {c.n_m, c.e_m};
  }
  r.cog_rad = math::deg_to_rad(c.cog_deg);
  r.sog_mps = c.sog_mps;
  if (!c.name.empty()) r.name = tasks::contact_name(c.name);
  r.length_m = c.length_m;
  I.contact_reports.push_back(r);
  I.link_traffic = true;
  return {CommandResult::Code::Ok, "", I.status.run, I.status.state};
}

CommandResult Vehicle::command(std::string_view name, std::string_view from) {
  Impl& I = *impl_;
  if (name != "pause" && name != "resume" && name != "abort")
    return {CommandResult::Code::Invalid, "unknown command \"" + std::string(name) + "\" (expected pause, resume or abort)",
            std::nullopt, ""};
  std::lock_guard lock(I.mu);
  if (!I.mission_active) return {CommandResult::Code::Conflict, "no mission is running", I.status.run, I.status.state};
  I.commands.push_back({std::string(name), std::string(from), {}});
  return {CommandResult::Code::Ok, "", I.status.run, I.status.state};
}

VehicleStatus Vehicle::status() const {
  std::lock_guard lock(impl_->mu);
  return impl_->status;
}

std::vector<storage::EventRecord> Vehicle::events_after(std::int64_t run, std::uint64_t after_seq, std::size_t limit) const {
  Impl& I = *impl_;
  {
    std::lock_guard lock(I.mu);
    if (I.status.run == run && !I.live.empty() && I.live.front().seq <= after_seq + 1) {
      std::vector<storage::EventRecord> out;
      for (const auto& e : I.live) {
        if (out.size() >= limit) break;
        if (e.seq > after_seq) out.push_back(e);
      }
      return out;
    }
  }
  std::lock_guard lock(I.db_mu);
  return I.db->events_after(run, after_seq, limit);
}

std::vector<storage::TelemetryRecord> Vehicle::telemetry(std::int64_t run, double from_s, double to_s, std::size_t limit) const {
  std::lock_guard lock(impl_->db_mu);
  return impl_->db->telemetry(run, from_s, to_s, limit);
}

std::vector<storage::RunRecord> Vehicle::runs() const {
  std::lock_guard lock(impl_->db_mu);
  return impl_->db->runs();
}

std::optional<NetView> Vehicle::net() const {
  std::lock_guard lock(impl_->mu);
  if (!impl_->net_mission) return std::nullopt;
  return NetView{impl_->net_run, impl_->net_plan, impl_->net_mission, impl_->marking};
}

std::optional<RunReport> Vehicle::wait(double timeout_s) {
  Impl& I = *impl_;
  std::unique_lock lock(I.mu);
  auto done = [&] { return !I.mission_active || I.stopping; };
  if (timeout_s < 0)
    I.cv.wait(lock, done);
  else if (!I.cv.wait_for(lock, std::chrono::duration<double>(timeout_s), done))
    return std::nullopt;
  return I.report;
}

std::optional<RunReport> Vehicle::last_report() const {
  std::lock_guard lock(impl_->mu);
  return impl_->report;
}

std::optional<LoopTiming> Vehicle::loop_timing() const {
  std::lock_guard lock(impl_->mu);
  return impl_->timing;
}

std::vector<math::Vec2> Vehicle::true_track() const {
  std::lock_guard lock(impl_->mu);
  return impl_->true_track;
}

std::vector<math::Vec2> Vehicle::est_track() const {
  std::lock_guard lock(impl_->mu);
  return impl_->est_track;
}

std::vector<TraceSample> Vehicle::trace() const {
  std::lock_guard lock(impl_->mu);
  return impl_->trace;
}

}  // namespace gannet::runtime
