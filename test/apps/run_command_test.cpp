// `gannet run --config VEHICLE.json` as an operator starts it: the onboard process serves the
// vehicle API, runs an uploaded plan in (scaled) real time with the config's drivers, and
// stops cleanly on SIGTERM. A real process, a real socket on loopback.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;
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

/// Starts `gannet args...` with stdout on a pipe (stderr to /dev/null), with `state_dir` as
/// its STATE_DIRECTORY (where `gannet run` keeps its run log by default).
void spawn(Process& p, std::vector<std::string> args, const fs::path& state_dir) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  p.pid = ::fork();
  ASSERT_GE(p.pid, 0);
  if (p.pid == 0) {
    ::dup2(fds[1], 1);
    std::freopen("/dev/null", "w", stderr);
    ::close(fds[0]);
    std::vector<char*> argv;
    std::string bin = kGannet.string();
    argv.push_back(bin.data());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::setenv("GANNET_TOKEN", "run-test-token", 1);
    ::setenv("STATE_DIRECTORY", state_dir.c_str(), 1);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  p.out = ::fdopen(fds[0], "r");
}

/// One HTTP/1.1 request over a fresh connection; returns the whole response.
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

nlohmann::json body_of(const std::string& resp) {
  const auto at = resp.find("\r\n\r\n");
  return at == std::string::npos ? nlohmann::json() : nlohmann::json::parse(resp.substr(at + 4), nullptr, false);
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("gannet_run_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

int port_of(Process& p) {
  char line[256] = {};
  if (std::fgets(line, sizeof line, p.out) == nullptr) return 0;
  int port = 0;
  return std::sscanf(line, "listening on http://127.0.0.1:%d/", &port) == 1 ? port : 0;
}

TEST(GannetRun, ServesTheApiAndFliesAnUploadedPlanWithCanThrusters) {
  Process p;
  const fs::path state_dir = fresh_dir("serves");
  spawn(p, {"run", "--config", (kSource / "drivers/configs/delfim-sim-can.json").string(), "--listen", "127.0.0.1:0",
            "--speedup", "20"}, state_dir);
  char line[256] = {};
  ASSERT_NE(std::fgets(line, sizeof line, p.out), nullptr) << "no URL printed";
  int port = 0;
  ASSERT_EQ(std::sscanf(line, "listening on http://127.0.0.1:%d/", &port), 1) << line;

  auto status = body_of(http(port, "GET", "/api/status"));
  EXPECT_EQ(status["state"], "idle");
  EXPECT_EQ(status["vehicle"], "delfim");

  const std::string plan = R"({"gannet_plan": 1, "name": "run-test", "vehicle": "delfim",
    "steps": [{"id": "leg", "do": "goto", "to": {"n": 40, "e": 0}, "speed_mps": 1.5, "timeout_s": 300}]})";
  EXPECT_NE(http(port, "POST", "/api/plans", plan).find("401"), std::string::npos);  // no token
  const std::string created = http(port, "POST", "/api/plans", plan, "run-test-token");
  ASSERT_NE(created.find(" 201 "), std::string::npos) << created;
  const std::string id = body_of(created)["plan_id"];
  const std::string started = http(port, "POST", "/api/mission/start", R"({"plan_id": ")" + id + "\"}", "run-test-token");
  ASSERT_NE(started.find(" 202 "), std::string::npos) << started;

  // 40 m at 1.5 m/s: about 30 s of mission time, 1.5 s of wall time at 20x.
  std::string state;
  for (int i = 0; i < 300 && state != "completed"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = body_of(http(port, "GET", "/api/status"));
    state = status.value("state", "");
  }
  EXPECT_EQ(state, "completed");
  bool driver_seen = false;
  for (const auto& t : status["tasks"]) driver_seen |= t["name"] == "driver.thrusters";
  EXPECT_TRUE(driver_seen) << status.dump();
  // Per-driver health with its reason: the actuator bus, healthy.
  ASSERT_TRUE(status.contains("drivers")) << status.dump();
  ASSERT_EQ(status["drivers"].size(), 1u) << status.dump();
  EXPECT_EQ(status["drivers"][0]["name"], "thrusters");
  EXPECT_EQ(status["drivers"][0]["kind"], "can_actuators");
  EXPECT_EQ(status["drivers"][0]["health"], "ok") << status["drivers"].dump();
  EXPECT_NEAR(status["position"]["n"].get<double>(), 40.0, 6.0);

  ::kill(p.pid, SIGTERM);
  int st = 0;
  ::waitpid(p.pid, &st, 0);
  p.pid = -1;
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
}

// Crash-safe by default: with neither --db nor a "db" in the config (the shipped configs set
// none), the run log is VEHICLE.db in the state directory, and a `gannet run` killed with -9
// mid-mission resumes the same run when it is started again.
TEST(GannetRun, KeepsItsRunLogInTheStateDirectoryAndResumesAfterAKill9) {
  const fs::path state = fresh_dir("state");
  const std::vector<std::string> args = {"run", "--config", (kSource / "drivers/configs/delfim-sim-can.json").string(),
                                         "--listen", "127.0.0.1:0", "--speedup", "10"};
  std::int64_t run = 0;
  {
    Process p;
    spawn(p, args, state);
    const int port = port_of(p);
    ASSERT_GT(port, 0) << "no URL printed";
    const std::string plan = R"({"gannet_plan": 1, "name": "crash-test", "vehicle": "delfim",
      "steps": [{"id": "leg", "do": "goto", "to": {"n": 600, "e": 0}, "speed_mps": 1.5, "timeout_s": 900}]})";
    const std::string created = http(port, "POST", "/api/plans", plan, "run-test-token");
    ASSERT_NE(created.find(" 201 "), std::string::npos) << created;
    const std::string id = body_of(created)["plan_id"];
    const std::string started = http(port, "POST", "/api/mission/start", R"({"plan_id": ")" + id + "\"}", "run-test-token");
    ASSERT_NE(started.find(" 202 "), std::string::npos) << started;
    run = body_of(started)["run"].get<std::int64_t>();
    double t = 0;
    for (int i = 0; i < 200 && t < 20.0; ++i) {  // 20 s of mission time: past the first checkpoints
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      t = body_of(http(port, "GET", "/api/status")).value("t", 0.0);
    }
    ASSERT_GE(t, 20.0);
    ::kill(p.pid, SIGKILL);
    ::waitpid(p.pid, nullptr, 0);
    p.pid = -1;
  }
  ASSERT_TRUE(fs::exists(state / "delfim.db")) << "no run log in " << state;
  Process again;
  spawn(again, args, state);
  const int port = port_of(again);
  ASSERT_GT(port, 0);
  nlohmann::json status;
  for (int i = 0; i < 100; ++i) {
    status = body_of(http(port, "GET", "/api/status"));
    if (status.value("state", "") == "running" && status.value("t", 0.0) > 0.0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(status["state"], "running") << status.dump();
  EXPECT_EQ(status["run"], run) << status.dump();
  EXPECT_GE(status.value("t", 0.0), 15.0) << "the resumed run starts near where it was killed";
  ::kill(again.pid, SIGTERM);
  ::waitpid(again.pid, nullptr, 0);
  again.pid = -1;
  fs::remove_all(state);
}

TEST(GannetRun, ABadConfigIsOneClearErrorAndExit64) {
  const auto bad = fs::temp_directory_path() / ("gannet_run_bad_" + std::to_string(::getpid()) + ".json");
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs(R"({"format": "gannet-vehicle-config-1", "api": {"listen": 8080}})", f);
    std::fclose(f);
  }
  const std::string cmd = kGannet.string() + " run --config " + bad.string() + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = ::pclose(p);
  fs::remove(bad);
  EXPECT_EQ(WEXITSTATUS(st), 64);
  EXPECT_NE(out.find("/api/listen"), std::string::npos) << out;
  EXPECT_NE(out.find(bad.filename().string()), std::string::npos) << out;
}

}  // namespace
