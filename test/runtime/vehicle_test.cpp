// The onboard process as a service (runtime::Vehicle): plan store, one mission at a time,
// commands, the run log, and resume after kill -9 (issue 6): a child process runs a mission
// and is killed with SIGKILL mid-run; a new Vehicle on the same database resumes it, and the
// log then equals an uninterrupted run's, event for event and telemetry row for row, apart
// from one `resumed` event.
#include "gannet/runtime/vehicle.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <thread>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/frames.hpp"
#include "gannet/storage/database.hpp"
#include "../support/temp_db.hpp"

namespace gannet::runtime {
namespace {

namespace fs = std::filesystem;
const fs::path kExamples = fs::path(GANNET_SOURCE_DIR) / "missions" / "examples";

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using test::TempDb;

VehicleOptions options(const std::string& db, double speedup, double current_mps = 0.2) {
  VehicleOptions o;
  o.vehicle = *drivers::resolve_vehicle("delfim").vehicle;
  o.db_path = db;
  o.sim.seed = 7;
  o.sim.current_ned_mps = math::current_velocity_ned(current_mps, 0.0);
  o.speedup = speedup;
  return o;
}

/// The run's events as comparable rows, without wall times and seqs (the resumed run has one
/// more event, so seqs after it differ by one; their order and contiguity are checked apart).
struct Row {
  std::string kind, name, step;
  double t;
  bool operator==(const Row&) const = default;
};

std::vector<storage::EventRecord> all_events(const std::string& db, std::int64_t run) {
  auto d = storage::Database::open(db);
  std::vector<storage::EventRecord> out;
  std::uint64_t after = 0;
  while (true) {
    auto page = d.events_after(run, after, 1000);
    if (page.empty()) break;
    after = page.back().seq;
    out.insert(out.end(), page.begin(), page.end());
  }
  return out;
}

std::vector<Row> rows(const std::vector<storage::EventRecord>& events) {
  std::vector<Row> out;
  for (const auto& e : events)
    if (e.kind != "resumed") out.push_back({e.kind, e.name, e.step, e.sim_time_s});
  return out;
}

std::vector<storage::TelemetryRecord> all_telemetry(const std::string& db, std::int64_t run) {
  auto d = storage::Database::open(db);
  return d.telemetry(run, 0, 1e12, 1'000'000);
}

TEST(Vehicle, UploadStartAndFinish) {
  TempDb db("vehicle_basic");
  Vehicle v(options(db.path, 0));
  EXPECT_EQ(v.status().state, "idle");
  const auto bad = v.upload_plan("{\"format\": 1, \"name\": 3}", "bad.json");
  EXPECT_FALSE(bad.accepted());
  EXPECT_TRUE(bad.plan_id.empty());
  EXPECT_FALSE(bad.report.errors.empty());
  EXPECT_TRUE(v.plans().empty());
  EXPECT_EQ(v.start("0123456789abcdef").code, CommandResult::Code::NotFound);
  EXPECT_EQ(v.command("pause").code, CommandResult::Code::Conflict);
  EXPECT_EQ(v.command("jump").code, CommandResult::Code::Invalid);

  const auto up = v.upload_plan(read(kExamples / "harbour_survey.json"), "harbour_survey.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_EQ(v.plans().size(), 1u);
  EXPECT_EQ(v.upload_plan(read(kExamples / "harbour_survey.json"), "again.json").plan_id, up.plan_id);
  ASSERT_NE(v.parsed_plan(up.plan_id), nullptr);
  const auto started = v.start(up.plan_id);
  ASSERT_TRUE(started.ok()) << started.message;
  const auto rep = v.wait(60);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  EXPECT_EQ(v.status().state, "completed");
  const auto runs = v.runs();
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].outcome, "completed");
  // Every event the runner logged is in the database, seqs 1..N without gaps.
  const auto events = all_events(db.path, *started.run);
  ASSERT_FALSE(events.empty());
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].seq, i + 1);
  EXPECT_EQ(v.status().last_seq, events.back().seq);
  EXPECT_EQ(v.events_after(*started.run, 3, 2).front().seq, 4u);
  // One telemetry row a second of mission time.
  const auto tel = all_telemetry(db.path, *started.run);
  EXPECT_NEAR(static_cast<double>(tel.size()), rep->sim_time_s, 2.0);
  ASSERT_TRUE(v.net().has_value());
  EXPECT_EQ(v.net()->marking.size(), v.net()->mission->net.place_count());
  // A second mission may start once the first has ended.
  EXPECT_TRUE(v.start(up.plan_id).ok());
  EXPECT_EQ(v.start(up.plan_id).code, CommandResult::Code::Conflict);
  EXPECT_TRUE(v.command("abort").ok());
  const auto aborted = v.wait(60);
  ASSERT_TRUE(aborted.has_value());
  EXPECT_EQ(aborted->outcome, "aborted");
}

TEST(Vehicle, PauseHoldsAndResumeContinues) {
  TempDb db("vehicle_pause");
  Vehicle v(options(db.path, 0));
  const auto up = v.upload_plan(read(kExamples / "harbour_survey.json"), "harbour_survey.json");
  ASSERT_TRUE(up.accepted());
  // Scripted operator events (mission time): pause at 600 s, resume at 900 s.
  ASSERT_TRUE(v.start(up.plan_id, {{600.0, "pause"}, {900.0, "resume"}}).ok());
  const auto rep = v.wait(60);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  int pauses = 0, resumes = 0;
  for (const auto& e : all_events(db.path, *v.status().run)) {
    pauses += e.kind == "event" && e.name == "pause";
    resumes += e.kind == "event" && e.name == "resume";
  }
  EXPECT_EQ(pauses, 1);
  EXPECT_EQ(resumes, 1);
}

// The link supervisor (limits.link_timeout_s): a plan flown with nobody on the link.
std::string far_goto(const std::string& policy) {
  return std::string(R"({"gannet_plan": 1, "name": "link", "vehicle": "delfim", "limits": {"link_timeout_s": 30},)") +
         (policy.empty() ? "" : "\"on_link_lost\": \"" + policy + "\",") +
         R"("steps": [{"id": "far", "do": "goto", "to": {"n": 0, "e": 300}, "speed_mps": 1.0}]})";
}

std::vector<std::string> link_trail(const std::string& db, std::int64_t run) {
  std::vector<std::string> out;
  for (const auto& e : all_events(db, run))
    if (e.name.find("link.") != std::string::npos || e.name == "pause" || e.name == "resume")
      out.push_back(e.kind + " " + e.name);
  return out;
}

TEST(LinkSupervisor, SilenceAbortsByDefault) {
  TempDb db("vehicle_link_abort");
  Vehicle v(options(db.path.string(), 400));
  const auto up = v.upload_plan(far_goto(""), "link.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(60);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "aborted");
  EXPECT_LT(rep->sim_time_s, 100.0);  // at the timeout, not at the goal 300 m away
  const auto trail = link_trail(db.path.string(), *v.status().run);
  ASSERT_GE(trail.size(), 2u);
  EXPECT_EQ(trail[0], "alarm link.lost");
  EXPECT_EQ(trail[1], "event link.lost");
  bool alarmed = false;
  for (const auto& a : v.status().alarms) alarmed |= a.name == "link.lost";
  EXPECT_TRUE(alarmed);
}

TEST(LinkSupervisor, HeartbeatsKeepTheMissionGoing) {
  TempDb db("vehicle_link_alive");
  Vehicle v(options(db.path.string(), 100));
  const auto up = v.upload_plan(far_goto(""), "link.json");
  ASSERT_TRUE(v.start(up.plan_id).ok());
  std::optional<RunReport> rep;
  while (!(rep = v.wait(0.02))) v.heartbeat();  // 20 ms wall: 2 s of mission time
  EXPECT_EQ(rep->outcome, "completed");
  EXPECT_TRUE(link_trail(db.path.string(), *v.status().run).empty());
}

TEST(LinkSupervisor, HoldKeepsStationUntilTheLinkReturns) {
  TempDb db("vehicle_link_hold");
  Vehicle v(options(db.path.string(), 100));
  const auto up = v.upload_plan(far_goto("hold"), "link.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  // Silence until the vehicle holds, some more of it, then the link comes back.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!v.status().link_lost && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(v.status().link_lost);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // ~30 s of mission time
  EXPECT_EQ(v.status().state, "paused");
  v.heartbeat();
  std::optional<RunReport> rep;
  while (!(rep = v.wait(0.02))) v.heartbeat();
  EXPECT_EQ(rep->outcome, "completed");
  const std::vector<std::string> want{"alarm link.lost", "event pause", "note link.regained", "event resume"};
  EXPECT_EQ(link_trail(db.path.string(), *v.status().run), want);
}

TEST(LinkSupervisor, ContinueOnlyRaisesTheAlarm) {
  TempDb db("vehicle_link_continue");
  Vehicle v(options(db.path.string(), 400));
  const auto up = v.upload_plan(far_goto("continue"), "link.json");
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(60);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  const std::vector<std::string> want{"alarm link.lost"};
  EXPECT_EQ(link_trail(db.path.string(), *v.status().run), want);
}

/// What the child of run_and_kill does between its polls (every 2 ms of wall time) of the
/// running vehicle, given its mission time; the cycles it lands on depend on the child's timing.
using ChildHook = std::function<void(Vehicle&, double t_s)>;

/// Waits for a checkpoint of the run in `db` past `kill_after_s` of mission time, then kills
/// `child` with SIGKILL.
void kill_after_checkpoint(pid_t child, const std::string& db, double kill_after_s) {
  // Wait for a checkpoint past kill_after_s, then kill -9.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  bool killed = false;
  while (std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (!fs::exists(db)) continue;
    try {
      auto d = storage::Database::open(db);
      auto runs = d.runs();
      if (runs.empty()) continue;
      auto cp = d.last_checkpoint(runs.back().id);
      if (cp && cp->sim_time_s >= kill_after_s) {
        ::kill(child, SIGKILL);
        killed = true;
        break;
      }
    } catch (const std::exception&) {
      // The child may be creating the file; try again.
    }
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(killed) << "no checkpoint past " << kill_after_s << " s within 60 s";
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child exited with " << status;
}

/// Runs the harbour survey in a child process at 400 times real time (started by `started_by`);
/// kills it with SIGKILL once its last checkpoint is past `kill_after_s` of mission time.
void run_and_kill(const std::string& db, double kill_after_s, const ChildHook& hook = {}, const std::string& started_by = "local") {
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    {
      Vehicle v(options(db, 400));
      const auto up = v.upload_plan(read(kExamples / "harbour_survey.json"), "harbour_survey.json");
      if (!up.accepted() || !v.start(up.plan_id, {}, started_by).ok()) ::_exit(3);
      while (!v.wait(0.002))
        if (hook) hook(v, v.status().loop.t_s);
    }
    ::_exit(4);  // finished before the kill: the test's timing assumption failed
  }
  kill_after_checkpoint(child, db, kill_after_s);
}

/// The child posts pause then resume through Vehicle::command at `at_s` (mission times), from
/// `senders` in turn (kLocalSender when none).
ChildHook operator_commands(std::vector<double> at_s, std::vector<std::string> senders = {}) {
  return [at_s = std::move(at_s), senders = std::move(senders), next = std::size_t{0}](Vehicle& v, double t_s) mutable {
    if (next < at_s.size() && t_s >= at_s[next]) {
      (void)v.command(next % 2 == 0 ? "pause" : "resume", senders.empty() ? std::string(kLocalSender) : senders[next % senders.size()]);
      ++next;
    }
  };
}

TEST(VehicleResume, KillNineMidRunThenResumeGivesTheUninterruptedLog) {
  TempDb killed_db("vehicle_killed"), clean_db("vehicle_clean");
  run_and_kill(killed_db.path.string(), 1200.0);
  {
    auto d = storage::Database::open(killed_db.path.string());
    ASSERT_TRUE(d.unfinished_run().has_value());
  }
  // Restart on the same database: the constructor resumes the run.
  std::optional<RunReport> resumed;
  {
    Vehicle v(options(killed_db.path.string(), 0));
    EXPECT_NE(v.status().state, "idle");
    resumed = v.wait(60);
  }
  ASSERT_TRUE(resumed.has_value());
  EXPECT_EQ(resumed->outcome, "completed");
  // The same mission, never interrupted.
  std::optional<RunReport> clean;
  {
    Vehicle v(options(clean_db.path.string(), 0));
    const auto up = v.upload_plan(read(kExamples / "harbour_survey.json"), "harbour_survey.json");
    ASSERT_TRUE(v.start(up.plan_id).ok());
    clean = v.wait(60);
  }
  ASSERT_TRUE(clean.has_value());
  const auto ke = all_events(killed_db.path.string(), 1), ce = all_events(clean_db.path.string(), 1);
  // Contiguous seqs, exactly one resumed event, after an event of mission time >= the kill point.
  int resumed_count = 0;
  for (std::size_t i = 0; i < ke.size(); ++i) {
    EXPECT_EQ(ke[i].seq, i + 1);
    if (ke[i].kind == "resumed") {
      ++resumed_count;
      EXPECT_GE(ke[i].sim_time_s, 1200.0);
    }
  }
  EXPECT_EQ(resumed_count, 1);
  EXPECT_EQ(rows(ke), rows(ce)) << "killed+resumed log differs from the uninterrupted one";
  // Telemetry: the same rows, bit for bit (the replay rebuilt the same vehicle, noise and filters).
  const auto kt = all_telemetry(killed_db.path.string(), 1), ct = all_telemetry(clean_db.path.string(), 1);
  ASSERT_EQ(kt.size(), ct.size());
  for (std::size_t i = 0; i < kt.size(); ++i) {
    EXPECT_EQ(kt[i].sim_time_s, ct[i].sim_time_s) << i;
    EXPECT_EQ(kt[i].true_n_m, ct[i].true_n_m) << i;
    EXPECT_EQ(kt[i].est_e_m, ct[i].est_e_m) << i;
  }
  EXPECT_EQ(resumed->cross_track_rms_m, clean->cross_track_rms_m);
  auto d = storage::Database::open(killed_db.path.string());
  EXPECT_EQ(d.run(1)->outcome, "completed");
  EXPECT_FALSE(d.unfinished_run().has_value());
}

TEST(VehicleResume, OperatorCommandsBeforeTheKillAreReplayedAtTheirCycles) {
  TempDb db("vehicle_killed_ops");
  // The child pauses at 300 s and resumes at 400 s; the kill comes after 800 s.
  run_and_kill(db.path.string(), 800.0, operator_commands({300.0, 400.0}));
  std::optional<RunReport> rep;
  {
    Vehicle v(options(db.path.string(), 0));
    rep = v.wait(60);
  }
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  const auto events = all_events(db.path.string(), 1);
  int pauses = 0, resumes = 0, resumed = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    pauses += events[i].kind == "event" && events[i].name == "pause";
    resumes += events[i].kind == "event" && events[i].name == "resume";
    resumed += events[i].kind == "resumed";
  }
  EXPECT_EQ(pauses, 1);
  EXPECT_EQ(resumes, 1);
  EXPECT_EQ(resumed, 1);
}

TEST(VehicleResume, ACorruptCheckpointFailsTheRunClearlyInsteadOfGuessing) {
  TempDb db("vehicle_corrupt");
  run_and_kill(db.path.string(), 600.0);
  {
    auto d = storage::Database::open(db.path.string());
    const auto run = d.unfinished_run();
    ASSERT_TRUE(run.has_value());
    auto cp = d.last_checkpoint(run->id);
    ASSERT_TRUE(cp.has_value());
    // Tamper: claim the checkpoint is one cycle later than the events it covers.
    auto pos = cp->state.find("\"cycle\":");
    ASSERT_NE(pos, std::string::npos);
    cp->state.insert(pos + 8, "1");
    d.commit_batch(run->id, {}, {}, &*cp);
  }
  Vehicle v(options(db.path.string(), 0));
  EXPECT_EQ(v.status().state, "idle");
  auto d = storage::Database::open(db.path.string());
  EXPECT_EQ(d.run(1)->outcome, "failed");
}

/// "kind name detail" of each entry of `events` whose detail names a sender.
std::vector<std::string> sender_trail(const std::vector<storage::EventRecord>& events) {
  std::vector<std::string> out;
  for (const auto& e : events)
    if (e.detail_json.find("\"from\"") != std::string::npos) out.push_back(e.kind + " " + e.name + " " + e.detail_json);
  return out;
}

TEST(VehicleSender, EachCommandThatChangesTheMissionIsLoggedWithItsSender) {
  TempDb db("vehicle_sender");
  Vehicle v(options(db.path.string(), 50));
  const auto up = v.upload_plan(read(kExamples / "harbour_survey.json"), "harbour_survey.json");
  ASSERT_TRUE(up.accepted());
  const auto started = v.start(up.plan_id, {}, "shore-a");
  ASSERT_TRUE(started.ok());
  const auto wait_for = [&](const char* state) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (v.status().state != state && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return v.status().state == state;
  };
  ASSERT_TRUE(v.command("pause", "shore-b").ok());
  ASSERT_TRUE(wait_for("paused"));
  const auto other = v.upload_plan(far_goto(""), "link.json", "shore-b");
  ASSERT_TRUE(other.accepted());
  ASSERT_TRUE(v.command("resume", "shore-a").ok());
  ASSERT_TRUE(wait_for("running"));
  ASSERT_TRUE(v.command("abort").ok());  // in-process: kLocalSender
  const auto rep = v.wait(30);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "aborted");
  // The hold begins just after the end wait() reports (a release before it is refused, and
  // logs nothing): release once it holds.
  const auto hold_by = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  bool released = false;
  while (!(released = v.release("shore-b").ok()) && std::chrono::steady_clock::now() < hold_by)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(released);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (all_events(db.path.string(), *started.run).back().name != "release" && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const std::vector<std::string> want{
      R"(event start {"from":"shore-a"})",
      R"(event pause {"from":"shore-b"})",
      R"(operator plan.stored {"from":"shore-b","plan_id":")" + other.plan_id + R"("})",
      R"(event resume {"from":"shore-a"})",
      R"(event abort {"from":"local"})",
      R"(operator release {"from":"shore-b"})",
  };
  EXPECT_EQ(sender_trail(all_events(db.path.string(), *started.run)), want);
}

/// The child of the sender resume tests: started by shore-a; pause from shore-b at 300 s,
/// resume from shore-a at 400 s, a plan stored by shore-b at 500 s.
ChildHook two_shores() {
  return [commands = operator_commands({300.0, 400.0}, {"shore-b", "shore-a"}), stored = false](Vehicle& v, double t_s) mutable {
    commands(v, t_s);
    if (!stored && t_s >= 500.0) stored = v.upload_plan(far_goto("hold"), "link.json", "shore-b").accepted();
  };
}

TEST(VehicleResume, SendersOfCommandsBeforeTheKillAreLoggedIdenticallyByTheReplay) {
  TempDb db("vehicle_killed_senders");
  run_and_kill(db.path.string(), 800.0, two_shores(), "shore-a");
  const auto before = all_events(db.path.string(), 1);  // as the killed process logged them
  std::optional<RunReport> rep;
  {
    // The resume replays the run to its checkpoint and refuses unless the replayed log equals
    // the stored one, entry for entry, details (and so senders) included.
    Vehicle v(options(db.path.string(), 0));
    EXPECT_NE(v.status().state, "idle");
    rep = v.wait(60);
  }
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  const auto events = all_events(db.path.string(), 1);
  int resumed = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    resumed += events[i].kind == "resumed";
  }
  EXPECT_EQ(resumed, 1);
  const auto trail = sender_trail(events);
  ASSERT_EQ(trail.size(), 4u);
  EXPECT_EQ(trail[0], R"(event start {"from":"shore-a"})");
  EXPECT_EQ(trail[1], R"(event pause {"from":"shore-b"})");
  EXPECT_EQ(trail[2], R"(event resume {"from":"shore-a"})");
  EXPECT_EQ(trail[3].rfind(R"(operator plan.stored {"from":"shore-b","plan_id":")", 0), 0u) << trail[3];
  // The entries up to the checkpoint are the killed process's, untouched.
  ASSERT_GE(events.size(), before.size());
  const auto first_resumed = std::find_if(events.begin(), events.end(), [](const auto& e) { return e.kind == "resumed"; });
  for (std::size_t i = 0; events.begin() + static_cast<std::ptrdiff_t>(i) < first_resumed; ++i) EXPECT_EQ(events[i], before[i]) << i;
}

TEST(VehicleResume, ACheckpointWhoseRecordedSenderDisagreesWithTheLogFailsTheRun) {
  TempDb db("vehicle_sender_tampered");
  run_and_kill(db.path.string(), 800.0, two_shores(), "shore-a");
  {
    auto d = storage::Database::open(db.path.string());
    const auto run = d.unfinished_run();
    ASSERT_TRUE(run.has_value());
    auto cp = d.last_checkpoint(run->id);
    ASSERT_TRUE(cp.has_value());
    // The checkpoint still agrees with its own replay; the log it covers says shore-b paused.
    const auto pos = cp->state.find(R"("pause","shore-b")");
    ASSERT_NE(pos, std::string::npos) << cp->state.substr(0, 400);
    cp->state.replace(pos, 17, R"("pause","shore-x")");
    d.commit_batch(run->id, {}, {}, &*cp);
  }
  testing::internal::CaptureStderr();
  Vehicle v(options(db.path.string(), 0));
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(v.status().state, "idle");
  EXPECT_NE(err.find("gave a different log"), std::string::npos) << err;
  EXPECT_NE(err.find("shore-x"), std::string::npos) << err;
  auto d = storage::Database::open(db.path.string());
  EXPECT_EQ(d.run(1)->outcome, "failed");
}

TEST(VehicleResume, ApiContactsBeforeTheKillAreReplayedAndStillTrackedAfterTheResume) {
  TempDb db("vehicle_killed_contacts");
  constexpr std::uint32_t kMmsi = 366000001;
  // A radar track reported every 20 s of mission time from 200 s on, 2 km off the survey and
  // drifting north at 0.5 m/s (no encounter: nothing but the tracker sees it).
  const ChildHook radar = [next = 200.0](Vehicle& v, double t_s) mutable {
    if (t_s < next) return;
    ContactInput c;
    c.id = kMmsi;
    c.t_s = t_s;
    c.n_m = -2000.0 + 0.5 * t_s;
    c.e_m = -2000.0;
    c.cog_deg = 0.0;
    c.sog_mps = 0.5;
    c.name = "RADAR 1";
    (void)v.report_contact(c);
    next += 20.0;
  };
  run_and_kill(db.path.string(), 600.0, radar);
  std::uint64_t checkpoint_seq = 0;
  {
    auto d = storage::Database::open(db.path.string());
    const auto cp = d.last_checkpoint(1);
    ASSERT_TRUE(cp.has_value());
    EXPECT_NE(cp->state.find(R"("contacts":[[)"), std::string::npos) << "the checkpoint records no contact";
    checkpoint_seq = cp->last_seq;
  }
  {
    // Real time after the resume: the status is still the replayed state when read.
    testing::internal::CaptureStderr();
    Vehicle v(options(db.path.string(), 1));
    const std::string err = testing::internal::GetCapturedStderr();
    const auto s = v.status();
    ASSERT_EQ(s.state, "running") << err;
    EXPECT_NE(err.find("(replayed)"), std::string::npos) << err;
    EXPECT_GE(s.loop.t_s, 600.0);
    bool tracked = false;
    for (std::size_t i = 0; i < s.loop.contact_count; ++i)
      if (s.loop.contacts[i].id == kMmsi) {
        tracked = true;
        EXPECT_STREQ(s.loop.contacts[i].name.data(), "RADAR 1");
        EXPECT_NEAR(s.loop.contacts[i].sog_mps, 0.5, 0.2);
      }
    EXPECT_TRUE(tracked) << "the API contact is not tracked after the resume";
    // Let the loop fly on a little, so that its log (the resumed entry) is written at the stop.
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (v.status().loop.t_s < s.loop.t_s + 0.5 && std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // The log: contiguous seqs, the contact announced once (by the killed process, before the
  // checkpoint), one resumed entry right after the checkpoint's last event.
  const auto events = all_events(db.path.string(), 1);
  int announced = 0, resumed = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    announced += events[i].name == "contact.new" && events[i].detail_json.find(std::to_string(kMmsi)) != std::string::npos;
    if (events[i].kind == "resumed") {
      ++resumed;
      EXPECT_EQ(events[i].seq, checkpoint_seq + 1);
    }
  }
  EXPECT_EQ(announced, 1);
  EXPECT_EQ(resumed, 1);
}

TEST(VehicleResume, ARunKilledAgainAfterItsResumeResumesAgainWithBothResumedEntries) {
  TempDb killed_db("vehicle_killed_twice");
  run_and_kill(killed_db.path.string(), 600.0, operator_commands({300.0, 400.0}, {"shore-b", "shore-a"}), "shore-a");
  // The second process resumes the run and is killed too, after a checkpoint that covers its
  // own `resumed` entry; the third must replay through that entry.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    {
      Vehicle v(options(killed_db.path.string(), 400));
      (void)v.wait(60);
    }
    ::_exit(4);
  }
  kill_after_checkpoint(child, killed_db.path.string(), 1200.0);
  std::optional<RunReport> resumed;
  {
    Vehicle v(options(killed_db.path.string(), 0));
    EXPECT_NE(v.status().state, "idle");
    resumed = v.wait(60);
  }
  ASSERT_TRUE(resumed.has_value());
  EXPECT_EQ(resumed->outcome, "completed");
  // Seqs 1..N, both resumed entries, and the commands from before the first kill once each.
  const auto ke = all_events(killed_db.path.string(), 1);
  int resumed_count = 0;
  for (std::size_t i = 0; i < ke.size(); ++i) {
    EXPECT_EQ(ke[i].seq, i + 1);
    resumed_count += ke[i].kind == "resumed";
  }
  EXPECT_EQ(resumed_count, 2);
  const auto trail = sender_trail(ke);
  const std::vector<std::string> want{R"(event start {"from":"shore-a"})", R"(event pause {"from":"shore-b"})",
                                      R"(event resume {"from":"shore-a"})"};
  EXPECT_EQ(trail, want);
  auto d = storage::Database::open(killed_db.path.string());
  EXPECT_EQ(d.run(1)->outcome, "completed");
}

}  // namespace
}  // namespace gannet::runtime
