// A whole mission with the onboard stack on real protocols: `gannet hil` is the boat (thruster
// nodes on an slcan pty, NMEA sensors on a pty), `gannet run --config` reads them with its
// serial:// and slcan:// drivers (Gannet reads the pty directly; no gpsd in this loop), the
// plan is uploaded through the API and flown to `completed` in real time. Its transect
// cross-track RMS on the true track (the boat's, from gannet hil --truth) is compared with
// `gannet sim`'s for the same plan and seed (its true track from its run log), same measure.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <sqlite3.h>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
const fs::path kSource = GANNET_SOURCE_DIR;
const fs::path kGannet = GANNET_BINARY;

struct Process {
  pid_t pid = -1;
  FILE* out = nullptr;
  ~Process() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
    if (out) std::fclose(out);
  }
};

/// Starts `gannet args...` with stdout on a pipe and stderr to `err`. Everything the child
/// needs is built before fork(): the flights run on threads at once, and between fork and exec
/// a child of a threaded process may only make async-signal-safe calls.
void spawn(Process& p, std::vector<std::string> args, const fs::path& err) {
  std::string bin = kGannet.string();
  std::vector<char*> argv;
  argv.push_back(bin.data());
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings = {"GANNET_TOKEN=hil-test-token"};
  for (char** e = environ; *e; ++e)
    if (std::string_view(*e).rfind("GANNET_TOKEN=", 0) != 0) env_strings.emplace_back(*e);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  const std::string err_path = err.string();
  int fds[2];
  ASSERT_EQ(::pipe2(fds, O_CLOEXEC), 0);
  p.pid = ::fork();
  ASSERT_GE(p.pid, 0);
  if (p.pid == 0) {
    ::dup2(fds[1], 1);  // dup2 clears close-on-exec on the copy
    const int fd = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd >= 0) ::dup2(fd, 2);
    ::execve(bin.c_str(), argv.data(), envp.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  p.out = ::fdopen(fds[0], "r");
}

std::string http(int port, const std::string& method, const std::string& path, const std::string& body = {},
                 const std::string& token = {}) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(s);
    return {};
  }
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!token.empty()) req += "Authorization: Bearer " + token + "\r\n";
  req += "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
  (void)::send(s, req.data(), req.size(), 0);
  std::string resp;
  char buf[4096];
  ssize_t n;
  while ((n = ::recv(s, buf, sizeof buf, 0)) > 0) resp.append(buf, static_cast<std::size_t>(n));
  ::close(s);
  return resp;
}

/// j[key] as a string, "" when absent or not a string (telemetry's step is null between steps).
std::string str(const json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

json body_of(const std::string& resp) {
  const auto at = resp.find("\r\n\r\n");
  return at == std::string::npos ? json() : json::parse(resp.substr(at + 4), nullptr, false);
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Point {
  double n = 0, e = 0;
};
struct Leg {
  Point a, b;
};

/// The survey's transects: consecutive waypoints at least `min_length_m` apart (the turns
/// between transects are shorter).
std::vector<Leg> transects(const std::vector<Point>& w, double min_length_m) {
  std::vector<Leg> out;
  for (std::size_t i = 1; i < w.size(); ++i)
    if (std::hypot(w[i].n - w[i - 1].n, w[i].e - w[i - 1].e) >= min_length_m) out.push_back({w[i - 1], w[i]});
  return out;
}

struct Rms {
  double rms_m = 0;
  std::size_t n = 0;
};

/// Cross-track RMS of the track points that lie abreast a transect (their projection falls
/// on it), each against the nearest such transect: the same measure for both runs.
Rms transect_rms(const std::vector<Point>& track, const std::vector<Leg>& legs) {
  double sum2 = 0;
  std::size_t n = 0;
  for (const Point& p : track) {
    double best = 1e18;
    for (const Leg& l : legs) {
      const double dn = l.b.n - l.a.n, de = l.b.e - l.a.e, len = std::hypot(dn, de);
      const double along = ((p.n - l.a.n) * dn + (p.e - l.a.e) * de) / len;
      if (along < 0 || along > len) continue;
      best = std::min(best, std::abs(((p.e - l.a.e) * dn - (p.n - l.a.n) * de) / len));
    }
    if (best < 1e17) sum2 += best * best, ++n;
  }
  return {n ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0, n};
}

/// The true track of the survey step from a `gannet sim --db` run log.
std::vector<Point> sim_true_track(const fs::path& db_path) {
  std::vector<Point> out;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return out;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT true_n_m, true_e_m FROM telemetry WHERE step = 'survey' ORDER BY sim_time_s", -1, &st,
                         nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) out.push_back({sqlite3_column_double(st, 0), sqlite3_column_double(st, 1)});
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(s);
  return ntohs(addr.sin_port);
}

bool have_gpsd() { return std::system("test -x /usr/sbin/gpsd") == 0; }

/// Flies test/apps/data/hil_survey.json through `gannet hil` and `gannet run --config`. The
/// vehicle config's origin is 1 km north of the plan's: the drivers project about it, the
/// mission frame is the plan's (a mix-up would put the boat 1 km outside the geofence).
/// With `via_gpsd`, the GNSS sentences go to their own pty, read by a real gpsd (3.22) that
/// Gannet's gpsd:// client watches; heading, IMU and Doppler stay on the serial pty.
void fly_survey(bool via_gpsd, bool kill_halfway = false) {
  const fs::path dir = fs::temp_directory_path() /
                       ("gannet_hil_" + std::to_string(::getpid()) + (via_gpsd ? "_gpsd" : "") + (kill_halfway ? "_kill" : ""));
  fs::create_directories(dir);
  const fs::path plan = kSource / "test/apps/data/hil_survey.json";

  // The boat: bounded by --duration even if this test dies.
  Process boat;
  std::vector<std::string> hil_args = {"hil", "--vehicle", "morvarid", "--origin", "38.53,-28.63", "--start", "-10,-20,0",
                                       "--seed", "1", "--nmea", (dir / "nmea").string(), "--can-pty",
                                       (dir / "can").string(), "--duration", "500", "--truth", (dir / "truth.csv").string()};
  if (via_gpsd) hil_args.insert(hil_args.end(), {"--gnss", (dir / "gnss").string()});
  spawn(boat, hil_args, dir / "hil.err");
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, boat.out), nullptr) << read_text(dir / "hil.err");
  ASSERT_NE(std::string(line).find("gannet hil: boat morvarid"), std::string::npos) << line;
  ASSERT_TRUE(fs::is_symlink(dir / "nmea"));
  ASSERT_TRUE(fs::is_symlink(dir / "can"));

  Process gpsd;
  int gpsd_port = 0;
  if (via_gpsd) {
    gpsd_port = free_port();
    // Bounded by timeout(1); -b: read only, never reconfigure the "receiver".
    const std::string cmd = "exec timeout 500 /usr/sbin/gpsd -N -n -b -S " + std::to_string(gpsd_port) + " -F " +
                            (dir / "gpsd.sock").string() + " " + (dir / "gnss").string() + " 2>" +
                            (dir / "gpsd.err").string();
    gpsd.pid = ::fork();
    ASSERT_GE(gpsd.pid, 0);
    if (gpsd.pid == 0) {
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }

  // The onboard process: navigation and thrusters from drivers.
  json nav = json::array();
  nav.push_back({{"name", via_gpsd ? "sensors" : "nav"}, {"kind", "nav"}, {"uri", "serial://" + (dir / "nmea").string() + "?baud=115200"}});
  if (via_gpsd) nav.push_back({{"name", "gnss"}, {"kind", "nav"}, {"uri", "gpsd://127.0.0.1:" + std::to_string(gpsd_port)}});
  nav.push_back({{"name", "thrusters"},
                 {"kind", "can_actuators"},
                 {"uri", "slcan://" + (dir / "can").string() + "?bitrate=500000"},
                 // 1 s instead of the default 0.3 s: a shared CI machine is no real-time system,
                 // and two loaded processes have been seen stalling together for over 0.3 s.
                 {"params", {{"period_s", 0.05}, {"status_timeout_s", 1.0}}}});
  const json config = {{"format", "gannet-vehicle-config-1"},
                       {"vehicle", "morvarid"},
                       {"origin", {{"lat_deg", 38.539}, {"lon_deg", -28.63}, {"height_m", 0}}},
                       {"db", (dir / "run.db").string()},
                       {"drivers", nav}};
  std::ofstream(dir / "vehicle.json") << config.dump(2);
  Process onboard;
  spawn(onboard, {"run", "--config", (dir / "vehicle.json").string(), "--listen", "127.0.0.1:0", "--log-rate", "10"},
        dir / "run.err");
  ASSERT_NE(std::fgets(line, sizeof line, onboard.out), nullptr) << read_text(dir / "run.err");
  int port = 0;
  ASSERT_EQ(std::sscanf(line, "listening on http://127.0.0.1:%d/", &port), 1) << line;

  const std::string created = http(port, "POST", "/api/plans", read_text(plan), "hil-test-token");
  ASSERT_NE(created.find(" 201 "), std::string::npos) << created;
  const std::string id = body_of(created)["plan_id"];
  // Let navigation settle on the sensors before starting (as an operator would).
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const std::string started = http(port, "POST", "/api/mission/start", R"({"plan_id": ")" + id + "\"}", "hil-test-token");
  ASSERT_NE(started.find(" 202 "), std::string::npos) << started;
  const int run = body_of(started)["run"];

  json status;
  std::string state;
  const auto t0 = std::chrono::steady_clock::now();
  bool killed = false;
  double t_kill_seen = -1;  // the loop time of the last status before the kill
  while (state != "completed" && state != "aborted" && state != "failed" &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(420)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    status = body_of(http(port, "GET", "/api/status"));
    state = str(status, "state");
    if (kill_halfway && !killed && status.value("t", 0.0) >= 60.0) {
      // Power loss halfway along the first transect; the boat drifts on (its nodes stop the
      // thrusters after 500 ms without setpoints) until the onboard process is back.
      killed = true;
      t_kill_seen = status.value("t", 0.0);
      ::kill(onboard.pid, SIGKILL);
      ::waitpid(onboard.pid, nullptr, 0);
      onboard.pid = -1;
      std::fclose(onboard.out);
      onboard.out = nullptr;
      spawn(onboard, {"run", "--config", (dir / "vehicle.json").string(), "--listen", "127.0.0.1:0", "--log-rate", "10"},
            dir / "run2.err");
      ASSERT_NE(std::fgets(line, sizeof line, onboard.out), nullptr) << read_text(dir / "run2.err");
      ASSERT_EQ(std::sscanf(line, "listening on http://127.0.0.1:%d/", &port), 1) << line;
      state.clear();
    }
  }
  ASSERT_EQ(state, "completed") << status.dump() << "\n" << read_text(dir / "run.err");
  if (kill_halfway) {
    ASSERT_TRUE(killed);
    EXPECT_EQ(status["run"], run) << status.dump();
    // The log: one resumed entry, the survey started once, seqs 1..N without gaps.
    const json ev = body_of(http(port, "GET", "/api/runs/" + std::to_string(run) + "/events?limit=10000"))["events"];
    std::size_t resumed = 0, survey_starts = 0, misfits = 0;
    double t_resumed = -1;
    std::int64_t expect_seq = 1;
    for (const auto& e : ev) {
      EXPECT_EQ(e["seq"].get<std::int64_t>(), expect_seq++) << e.dump();
      if (str(e, "kind") == "resumed") {
        ++resumed;
        t_resumed = e.value("t", e.value("sim_time_s", -1.0));
      }
      misfits += str(e, "name") == "restore.task_state" ? 1u : 0u;
      survey_starts += str(e, "kind") == "fired" && str(e, "name") == "survey.start" ? 1u : 0u;
    }
    EXPECT_EQ(resumed, 1u) << ev.dump();
    EXPECT_EQ(survey_starts, 1u) << ev.dump();
    // Every task's state fitted, and the restore lost at most 1 s of mission progress: the
    // kill came at most ~50 ms (the HTTP round trip, one 10 ms publication) after the status
    // read, so kill time − the resumed (checkpoint) time is bounded by this.
    EXPECT_EQ(misfits, 0u) << ev.dump();
    const double lost_s = t_kill_seen + 0.05 - t_resumed;
    std::printf("killed at t = %.2f s (status), resumed at the checkpoint t = %.2f s: at most %.2f s lost\n", t_kill_seen,
                t_resumed, lost_s);
    EXPECT_GE(t_resumed, 0.0) << ev.dump();
    EXPECT_LE(lost_s, 1.0);
    std::printf("killed at t >= 60 s and restarted: %zu events, completed at t = %.1f s\n%s", ev.size(),
                status.value("t", 0.0), read_text(dir / "run2.err").c_str());
  }
  // Live navigation: no true state in the onboard process.
  EXPECT_FALSE(status.contains("true_position") && !status["true_position"].is_null()) << status.dump();
  std::size_t drivers_seen = 0;
  for (const auto& t : status["tasks"]) {
    if (str(t, "name").rfind("driver.", 0) != 0) continue;
    ++drivers_seen;
    EXPECT_EQ(t.value("faults", -1), 0) << t.dump();
    EXPECT_TRUE(t["state"] == "connected" || t["state"] == "active") << t.dump();
  }
  EXPECT_EQ(drivers_seen, via_gpsd ? 3u : 2u) << status.dump();
  // The navigation drivers' health (driver_vehicle_io.cpp): the boat's streams are healthy, and
  // the GNSS is a position source. Opening the pty mid-stream can cut the first sentence (its
  // tail is garbage, or a checksum failure): at most one.
  std::size_t nav_seen = 0, position_sources = 0;
  for (const auto& d : status["drivers"]) {
    if (d.value("kind", "") != "nav") continue;
    ++nav_seen;
    EXPECT_EQ(d["health"], "ok") << d.dump();
    EXPECT_TRUE(d["reason"].is_null()) << d.dump();
    EXPECT_GT(d["counts"]["accepted"].get<std::uint64_t>(), 100u) << d.dump();
    EXPECT_LE(d["counts"]["checksum_failures"].get<std::uint64_t>(), 1u) << d.dump();
    EXPECT_LE(d["counts"]["garbage_bytes"].get<std::uint64_t>(), 100u) << d.dump();
    position_sources += d.value("position_source", false) ? 1u : 0u;
  }
  EXPECT_EQ(nav_seen, via_gpsd ? 2u : 1u) << status["drivers"].dump();
  EXPECT_EQ(position_sources, 1u) << status["drivers"].dump();
  std::printf("drivers: %s\n", status["drivers"].dump().c_str());

  // The survey's legs (the plan's geometry as the vehicle serves it) and the mission's window.
  const json stored = body_of(http(port, "GET", "/api/plans/" + id));
  std::vector<Point> waypoints;
  for (const auto& path : stored["geometry"]["paths"])
    if (path["step"] == "survey")
      for (const auto& p : path["points"]) waypoints.push_back({p[0].get<double>(), p[1].get<double>()});
  const std::vector<Leg> legs = transects(waypoints, 30.0);
  ASSERT_EQ(legs.size(), 2u) << stored["geometry"].dump();
  const json events = body_of(http(port, "GET", "/api/runs/" + std::to_string(run) + "/events?limit=10000"))["events"];
  ASSERT_GE(events.size(), 2u);
  const std::int64_t wall_from = events.front()["wall_ms"], wall_to = events.back()["wall_ms"];
  // The onboard loop's own figure, on its estimate (it has no truth), for the record.
  const json tel = body_of(http(port, "GET", "/api/runs/" + std::to_string(run) + "/telemetry?limit=100000"));
  double est_sum2 = 0;
  std::size_t est_n = 0;
  for (const auto& row : tel["telemetry"])
    if (str(row, "step") == "survey" && row["cross_track_m"].is_number() && row["cross_track_m"] != 0.0)
      est_sum2 += std::pow(row["cross_track_m"].get<double>(), 2), ++est_n;

  ::kill(onboard.pid, SIGTERM);
  int st = 0;
  ::waitpid(onboard.pid, &st, 0);
  onboard.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  ::kill(boat.pid, SIGTERM);
  ::waitpid(boat.pid, &st, 0);
  boat.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << read_text(dir / "hil.err");
  if (via_gpsd) {
    ::kill(gpsd.pid, SIGTERM);
    ::waitpid(gpsd.pid, nullptr, 0);
    gpsd.pid = -1;
  }
  const std::string hil_err = read_text(dir / "hil.err");

  // The boat's true track during the mission (gannet hil --truth, 10 Hz, wall-clock stamped).
  std::vector<Point> hil_track;
  {
    std::ifstream in(dir / "truth.csv");
    std::string row;
    std::getline(in, row);
    while (std::getline(in, row)) {
      double t = 0, n = 0, e = 0;
      long long wall = 0;
      if (std::sscanf(row.c_str(), "%lf,%lld,%lf,%lf", &t, &wall, &n, &e) == 4 && wall >= wall_from && wall <= wall_to)
        hil_track.push_back({n, e});
    }
  }
  ASSERT_GT(hil_track.size(), 1000u);  // about 150 s at 10 Hz
  if (kill_halfway) {  // the restart changes the flight; its cross-track is not compared
    fs::remove_all(dir);
    return;
  }

  // The same plan and seed in `gannet sim`: its true track from its run log at 10 Hz.
  const std::string cmd = kGannet.string() + " sim " + plan.string() + " --seed 1 --quiet --log-rate 10 --db " +
                          (dir / "sim.db").string() + " --report " + (dir / "sim.json").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const json report = json::parse(read_text(dir / "sim.json"));
  ASSERT_EQ(report["outcome"], "completed");
  const std::vector<Point> sim_track = sim_true_track(dir / "sim.db");
  ASSERT_GT(sim_track.size(), 1000u);

  const Rms hil = transect_rms(hil_track, legs), sim = transect_rms(sim_track, legs);
  std::printf("%s: transect cross-track RMS on the true track: hil %.3f m (%zu of %zu points on the legs), sim %.3f m "
              "(%zu of %zu); the loops' own survey figures: onboard %.3f m (estimate, %zu rows), sim %.3f m (truth)\n%s",
              via_gpsd ? "gpsd" : "direct", hil.rms_m, hil.n, hil_track.size(), sim.rms_m, sim.n, sim_track.size(),
              est_n ? std::sqrt(est_sum2 / static_cast<double>(est_n)) : -1.0, est_n,
              report["survey_cross_track_rms_m"].get<double>(), hil_err.c_str());
  EXPECT_GT(hil.n, 800u);
  EXPECT_GT(sim.n, 800u);
  EXPECT_NEAR(hil.rms_m, sim.rms_m, 0.3);
  fs::remove_all(dir);
}

// Three flights of the survey, at once: each is real time and mostly waits, so one test
// flies them side by side (separate boats, ptys, ports and run logs) instead of one after the
// other. Each flight's failures are reported under its own name.
//   direct: Gannet reads the NMEA pty itself;
//   kill -9: the onboard process is killed halfway along the first transect and restarted
//            with the same config and run log: the run is restored from its checkpoint
//            (docs/runtime.md, "with real drivers in the loop") and flown to completed;
//   gpsd:   a real gpsd between the GNSS receiver and the onboard stack.
TEST(GannetHil, TheOnboardStackFliesTheSurveyDirectAcrossAKillNineAndThroughGpsd) {
  auto flight = [](const char* name, bool via_gpsd, bool kill_halfway) {
    return std::thread([=] {
      SCOPED_TRACE(name);
      fly_survey(via_gpsd, kill_halfway);
    });
  };
  std::vector<std::thread> flights;
  flights.push_back(flight("direct", false, false));
  flights.push_back(flight("kill -9", false, true));
  if (have_gpsd())
    flights.push_back(flight("gpsd", true, false));
  else
    std::printf("gpsd not installed (apt-get install gpsd): the gpsd flight is skipped\n");
  for (auto& f : flights) f.join();
}

// The boat's CAN side against an independent slcan implementation: python-can on the boat's
// pty sends setpoints as a controller would; the nodes apply them, report status at 10 Hz and
// heartbeats, and stop (watchdog bit, zero thrust) once the setpoints stop.
TEST(GannetHil, ThrusterNodesAnswerAPythonCanController) {
  if (std::system("/usr/bin/python3 -c 'import can, serial' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-can not installed for /usr/bin/python3 (apt-get install python3-can)";
  const fs::path dir = fs::temp_directory_path() / ("gannet_hil_can_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Process boat;
  spawn(boat, {"hil", "--vehicle", "morvarid", "--nmea", (dir / "nmea").string(), "--can-pty", (dir / "can").string(), "--duration", "20"},
        dir / "hil.err");
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, boat.out), nullptr) << read_text(dir / "hil.err");
  const std::string cmd = "/usr/bin/python3 " + (kSource / "test/drivers/peers/hil_thruster_peer.py").string() +
                          " --channel " + (dir / "can").string() + " --seconds 3 --port-n 100 --stbd-n -50";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  ASSERT_EQ(::pclose(p), 0) << out;
  const json r = json::parse(out);
  for (const auto& [node, thrust] : {std::pair{"1", 100.0}, std::pair{"2", -50.0}}) {
    const json& s = r["status"][node];
    EXPECT_GE(s["count"].get<int>(), 25) << r.dump();  // 10 Hz for 3 s
    EXPECT_NEAR(s["thrust_n"].get<double>(), thrust, 0.05) << r.dump();
    EXPECT_EQ(s["faults"].get<int>(), 0) << r.dump();
    const json& q = r["silent"][node];
    EXPECT_EQ(q["thrust_n"].get<double>(), 0.0) << r.dump();
    EXPECT_EQ(q["faults"].get<int>() & 1, 1) << r.dump();  // watchdog
  }
  for (const char* node : {"1", "2"}) {
    const json& beats = r["heartbeats"][node];
    EXPECT_GE(beats.size(), 3u) << r.dump();
    EXPECT_NE(std::find(beats.begin(), beats.end(), 1), beats.end()) << r.dump();  // operational
    EXPECT_EQ(beats.back(), 2) << r.dump();                                          // stopped
  }
  ::kill(boat.pid, SIGTERM);
  int st = 0;
  ::waitpid(boat.pid, &st, 0);
  boat.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  fs::remove_all(dir);
}

// gannet hil refuses bad options with one clear line and exit 64.
TEST(GannetHil, BadOptionsAreOneClearErrorAndExit64) {
  for (const auto& [args, expect] : std::vector<std::pair<std::string, std::string>>{
           {"--can-pty /tmp/x", "--nmea"},
           {"--nmea /tmp/gannet_hil_bad_n --can-pty /tmp/gannet_hil_bad_c --origin 95,0", "--origin"},
           {"--nmea /tmp/gannet_hil_bad_n --can-pty /tmp/gannet_hil_bad_c --current 0.2", "--current"},
           {"--nmea /tmp/gannet_hil_bad_n --can-pty /tmp/gannet_hil_bad_c --vehicle nosuchboat", "nosuchboat"},
           {"--nmea /tmp/gannet_hil_bad_n", "--can-pty"},
           {"--nmea /tmp/gannet_hil_bad_n --can-pty /tmp/gannet_hil_bad_c --gnss-rate 20", "--gnss-rate"}}) {
    const std::string cmd = kGannet.string() + " hil " + args + " 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    const int st = ::pclose(p);
    EXPECT_EQ(WEXITSTATUS(st), 64) << args << ": " << out;
    EXPECT_NE(out.find(expect), std::string::npos) << args << ": " << out;
  }
}

// One frame: with a latitude/longitude navigation source, a plan without an origin is refused
// at upload (point.needs_origin at /origin) and one whose origin is far from the vehicle
// config's is accepted with a warning. The nav driver need not be reachable for this.
TEST(GannetRun, LatLonNavigationNeedsThePlanOriginAndWarnsWhenItIsFar) {
  const fs::path dir = fs::temp_directory_path() / ("gannet_frame_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const json config = {{"format", "gannet-vehicle-config-1"},
                       {"vehicle", "morvarid"},
                       {"origin", {{"lat_deg", 38.53}, {"lon_deg", -28.63}, {"height_m", 0}}},
                       {"db", (dir / "run.db").string()},
                       {"drivers", {{{"name", "gnss"}, {"kind", "nav"}, {"uri", "tcp://127.0.0.1:9"}}}}};
  std::ofstream(dir / "vehicle.json") << config.dump(2);
  Process onboard;
  spawn(onboard, {"run", "--config", (dir / "vehicle.json").string(), "--listen", "127.0.0.1:0"}, dir / "run.err");
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, onboard.out), nullptr) << read_text(dir / "run.err");
  int port = 0;
  ASSERT_EQ(std::sscanf(line, "listening on http://127.0.0.1:%d/", &port), 1) << line;

  const std::string no_origin = R"({"gannet_plan": 1, "name": "no-origin", "vehicle": "morvarid",
    "steps": [{"id": "leg", "do": "goto", "to": {"n": 40, "e": 0}, "speed_mps": 1.0, "timeout_s": 300}]})";
  const std::string refused = http(port, "POST", "/api/plans", no_origin, "hil-test-token");
  ASSERT_NE(refused.find(" 422 "), std::string::npos) << refused;
  const json details = body_of(refused)["error"]["details"];
  bool found = false;
  for (const auto& d : details) found |= d["code"] == "point.needs_origin" && d["pointer"] == "/origin";
  EXPECT_TRUE(found) << details.dump();

  // 0.1° of latitude north of the config's origin: about 11 km.
  const std::string far = R"({"gannet_plan": 1, "name": "far", "vehicle": "morvarid", "origin": {"lat": 38.63, "lon": -28.63},
    "steps": [{"id": "leg", "do": "goto", "to": {"n": 40, "e": 0}, "speed_mps": 1.0, "timeout_s": 300}]})";
  const std::string accepted = http(port, "POST", "/api/plans", far, "hil-test-token");
  ASSERT_NE(accepted.find(" 201 "), std::string::npos) << accepted;
  const json warnings = body_of(accepted)["report"]["warnings"];
  found = false;
  for (const auto& w : warnings)
    found |= w["code"] == "origin.far_from_vehicle" && w["pointer"] == "/origin" &&
             w["message"].get<std::string>().find("11.1 km") != std::string::npos;
  EXPECT_TRUE(found) << warnings.dump();

  // Near the config's origin (300 m): no warning.
  const std::string near = R"({"gannet_plan": 1, "name": "near", "vehicle": "morvarid", "origin": {"lat": 38.5327, "lon": -28.63},
    "steps": [{"id": "leg", "do": "goto", "to": {"n": 40, "e": 0}, "speed_mps": 1.0, "timeout_s": 300}]})";
  const std::string ok = http(port, "POST", "/api/plans", near, "hil-test-token");
  ASSERT_NE(ok.find(" 201 "), std::string::npos) << ok;
  for (const auto& w : body_of(ok)["report"]["warnings"]) EXPECT_NE(w["code"], "origin.far_from_vehicle") << w.dump();

  ::kill(onboard.pid, SIGTERM);
  int st = 0;
  ::waitpid(onboard.pid, &st, 0);
  onboard.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  fs::remove_all(dir);
}

}  // namespace
