// A whole mission with the onboard stack on real protocols: `gannet hil` is the boat (thruster
// nodes on an slcan pty, NMEA sensors on a pty), `gannet run --config` reads them with its
// serial:// and slcan:// drivers (Gannet reads the pty directly; no gpsd in this loop), the
// plan is uploaded through the API and flown to `completed` in real time. Its survey
// cross-track RMS is compared with `gannet sim`'s for the same plan and seed.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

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

/// Starts `gannet args...` with stdout on a pipe and stderr to `err`.
void spawn(Process& p, std::vector<std::string> args, const fs::path& err) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  p.pid = ::fork();
  ASSERT_GE(p.pid, 0);
  if (p.pid == 0) {
    ::dup2(fds[1], 1);
    std::freopen(err.c_str(), "w", stderr);
    ::close(fds[0]);
    std::vector<char*> argv;
    std::string bin = kGannet.string();
    argv.push_back(bin.data());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::setenv("GANNET_TOKEN", "hil-test-token", 1);
    ::execv(bin.c_str(), argv.data());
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

TEST(GannetHil, TheOnboardStackFliesTheSurveyOnNmeaAndCanToCompleted) {
  const fs::path dir = fs::temp_directory_path() / ("gannet_hil_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path plan = kSource / "test/apps/data/hil_survey.json";

  // The boat: bounded by --duration even if this test dies.
  Process boat;
  spawn(boat, {"hil", "--vehicle", "morvarid", "--origin", "38.53,-28.63", "--start", "0,0,0", "--seed", "1",
               "--nmea", (dir / "nmea").string(), "--can-pty", (dir / "can").string(), "--duration", "500", "--truth",
               (dir / "truth.csv").string()},
        dir / "hil.err");
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, boat.out), nullptr) << read_text(dir / "hil.err");
  ASSERT_NE(std::string(line).find("gannet hil: boat morvarid"), std::string::npos) << line;
  ASSERT_TRUE(fs::is_symlink(dir / "nmea"));
  ASSERT_TRUE(fs::is_symlink(dir / "can"));

  // The onboard process: its frame is the plan's origin; navigation and thrusters from drivers.
  const json config = {
      {"format", "gannet-vehicle-config-1"},
      {"vehicle", "morvarid"},
      {"origin", {{"lat_deg", 38.53}, {"lon_deg", -28.63}, {"height_m", 0}}},
      {"db", (dir / "run.db").string()},
      {"drivers",
       {{{"name", "nav"}, {"kind", "nav"}, {"uri", "serial://" + (dir / "nmea").string() + "?baud=115200"}},
        {{"name", "thrusters"},
         {"kind", "can_actuators"},
         {"uri", "slcan://" + (dir / "can").string() + "?bitrate=500000"},
         {"params", {{"period_s", 0.05}, {"status_timeout_s", 0.3}}}}}}};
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
  while (state != "completed" && state != "aborted" && state != "failed" &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(420)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    status = body_of(http(port, "GET", "/api/status"));
    state = status.value("state", "");
  }
  ASSERT_EQ(state, "completed") << status.dump() << "\n" << read_text(dir / "run.err");
  // Live navigation: no true state in the onboard process.
  EXPECT_FALSE(status.contains("true_position") && !status["true_position"].is_null()) << status.dump();
  for (const auto& t : status["tasks"])
    if (std::string(t.value("name", "")).rfind("driver.", 0) == 0) EXPECT_EQ(t.value("health", "ok"), "ok") << t.dump();

  // The survey's cross-track as the onboard loop scored it (on its estimate), every logged row.
  const json tel = body_of(http(port, "GET", "/api/runs/" + std::to_string(run) + "/telemetry?limit=100000"));
  double sum2 = 0;
  std::size_t n = 0;
  for (const auto& row : tel["telemetry"]) {
    if (row.value("step", "") != "survey" || !row["cross_track_m"].is_number()) continue;
    sum2 += std::pow(row["cross_track_m"].get<double>(), 2);
    ++n;
  }
  ASSERT_GT(n, 500u);  // 10 rows/s over a survey of about 150 s
  const double hil_rms = std::sqrt(sum2 / static_cast<double>(n));

  ::kill(onboard.pid, SIGTERM);
  int st = 0;
  ::waitpid(onboard.pid, &st, 0);
  onboard.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  ::kill(boat.pid, SIGTERM);
  ::waitpid(boat.pid, &st, 0);
  boat.pid = -1;
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << read_text(dir / "hil.err");
  const std::string hil_err = read_text(dir / "hil.err");

  // The same plan and seed in `gannet sim` (simulated sensors, scored on the true track).
  const std::string cmd = kGannet.string() + " sim " + plan.string() + " --seed 1 --quiet --report " +
                          (dir / "sim.json").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const json report = json::parse(read_text(dir / "sim.json"));
  ASSERT_EQ(report["outcome"], "completed");
  const double sim_rms = report["survey_cross_track_rms_m"].get<double>();
  std::printf("survey cross-track RMS: hil %.3f m (%zu rows, estimate), sim %.3f m (truth)\n%s", hil_rms, n, sim_rms,
              hil_err.c_str());
  EXPECT_NEAR(hil_rms, sim_rms, 0.3);
  fs::remove_all(dir);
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
