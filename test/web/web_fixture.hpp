#pragma once
// A real vehicle (simulated, temp run log) served by a real VehicleApi on loopback, and the
// helpers the web tests share. No fakes: requests go over TCP through Beast clients.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/web/http_client.hpp"
#include "gannet/web/vehicle_api.hpp"

namespace gannet::web::test {

namespace fs = std::filesystem;
using nlohmann::json;

inline const fs::path kExamples = fs::path(GANNET_SOURCE_DIR) / "missions" / "examples";
inline constexpr const char* kToken = "test-token-0123456789";

inline std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Out, hold, back: about 80 s of mission time with a handful of events.
inline std::string short_plan(double hold_s = 20) {
  return json{{"gannet_plan", 1},
              {"name", "short-hop"},
              {"vehicle", "delfim"},
              {"steps",
               {{{"id", "out"}, {"do", "goto"}, {"to", {{"n", 40}, {"e", 0}}}, {"speed_mps", 1.5}, {"radius_m", 5}},
                {{"id", "hold"}, {"do", "station_keep"}, {"at", {{"n", 40}, {"e", 0}}}, {"radius_m", 5}, {"duration_s", hold_s}},
                {{"id", "back"}, {"do", "goto"}, {"to", {{"n", 0}, {"e", 0}}}, {"speed_mps", 1.5}, {"radius_m", 5}}}}}
      .dump();
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "gannet-web-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] fs::path operator/(const std::string& name) const { return path_ / name; }
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline runtime::VehicleOptions vehicle_options(const std::string& db, double speedup) {
  runtime::VehicleOptions o;
  o.vehicle = *drivers::resolve_vehicle("delfim").vehicle;
  o.db_path = db;
  o.sim.seed = 7;
  o.speedup = speedup;
  return o;
}

/// A served vehicle. `speedup` 0 runs missions as fast as the CPU allows.
struct ServedVehicle {
  TempDir dir;
  std::unique_ptr<runtime::Vehicle> vehicle;
  std::unique_ptr<VehicleApi> api;
  Url url;

  explicit ServedVehicle(double speedup = 0, ServerOptions server = {}, LiveHubOptions live = {}) {
    vehicle = std::make_unique<runtime::Vehicle>(vehicle_options((dir / "vehicle.db").string(), speedup));
    server.token = kToken;
    if (server.static_dir.empty()) server.static_dir = dir / "ui";
    api = std::make_unique<VehicleApi>(*vehicle, server, live);
    api->start();
    url = *parse_url("http://127.0.0.1:" + std::to_string(api->port()));
  }
  ~ServedVehicle() {
    api->stop();
    api.reset();
    vehicle.reset();
  }

  [[nodiscard]] HttpClient client(const std::string& token = kToken) const { return HttpClient(url, token); }

  /// Uploads through the API; returns the plan id (fails the test otherwise).
  std::string upload(const std::string& plan) {
    auto c = client();
    auto r = c.post("/api/plans", plan);
    EXPECT_EQ(r.status, 201u) << r.body;
    return json::parse(r.body).value("plan_id", "");
  }
};

inline json body(const HttpResult& r) {
  auto j = json::parse(r.body, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON: " << r.body;
  return j;
}

/// Every event of `run` from the vehicle's own log (the reference the clients must match).
inline std::vector<storage::EventRecord> vehicle_events(const runtime::Vehicle& v, std::int64_t run) {
  std::vector<storage::EventRecord> out;
  std::uint64_t after = 0;
  while (true) {
    auto page = v.events_after(run, after, 1000);
    if (page.empty()) break;
    after = page.back().seq;
    out.insert(out.end(), page.begin(), page.end());
  }
  return out;
}

/// Polls `cond` every 5 ms for up to `limit` of wall time (the only waits in these tests: they
/// wait for a state, and never assert on how long it took).
template <class Cond>
bool eventually(Cond cond, std::chrono::milliseconds limit = std::chrono::seconds(30)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return cond();
}

/// A mirror's events equal the vehicle's, field by field.
inline void expect_same_log(const std::vector<storage::EventRecord>& shore, const std::vector<storage::EventRecord>& vehicle) {
  ASSERT_EQ(shore.size(), vehicle.size());
  for (std::size_t i = 0; i < shore.size(); ++i) {
    EXPECT_EQ(shore[i].seq, vehicle[i].seq) << i;
    EXPECT_EQ(shore[i].name, vehicle[i].name) << i;
    EXPECT_EQ(shore[i].kind, vehicle[i].kind) << i;
    EXPECT_EQ(shore[i].step, vehicle[i].step) << i;
    EXPECT_EQ(shore[i].sim_time_s, vehicle[i].sim_time_s) << i;
    EXPECT_EQ(shore[i].wall_ms, vehicle[i].wall_ms) << i;
    EXPECT_EQ(shore[i].detail_json, vehicle[i].detail_json) << i;
  }
}

}  // namespace gannet::web::test
