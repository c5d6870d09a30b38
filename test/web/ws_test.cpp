// The /ws live stream over a real WebSocket on loopback: hello, every event in order, replay
// by seq after a reconnection, slow clients, telemetry.
#include "gannet/web/live_hub.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <boost/beast/websocket/error.hpp>

#include "web_fixture.hpp"

namespace gannet::web::test {
namespace {

using namespace std::chrono_literals;

/// Reads messages into `events` (type "event") until one with seq `last_seq` arrived; other
/// messages go to `others`. Fails (returns false) on a read error or 10 s without a message.
bool read_events_until(WsClient& ws, std::uint64_t last_seq, std::vector<json>& events, std::vector<json>* others = nullptr) {
  while (events.empty() || events.back()["seq"].get<std::uint64_t>() < last_seq) {
    std::string text;
    if (auto ec = ws.read_for(text, 10s)) {
      ADD_FAILURE() << "read: " << ec.message() << " after " << events.size() << " events";
      return false;
    }
    auto j = json::parse(text);
    if (j["type"] == "event") events.push_back(std::move(j));
    else if (others) others->push_back(std::move(j));
  }
  return true;
}

void expect_same_events(const std::vector<json>& got, const std::vector<storage::EventRecord>& want, std::size_t from = 0) {
  ASSERT_EQ(got.size(), want.size() - from);
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i]["seq"], want[from + i].seq) << i;
    EXPECT_EQ(got[i]["name"], want[from + i].name) << i;
    EXPECT_EQ(got[i]["kind"], want[from + i].kind) << i;
    EXPECT_EQ(got[i]["t"], want[from + i].sim_time_s) << i;
  }
}

std::int64_t start(ServedVehicle& s, const std::string& plan_id) {
  auto c = s.client();
  const auto r = c.post("/api/mission/start", json{{"plan_id", plan_id}}.dump());
  EXPECT_EQ(r.status, 202u) << r.body;
  return body(r)["run"].get<std::int64_t>();
}

TEST(WebSocket, HelloThenEveryEventOfTheNewRunInSeqOrder) {
  ServedVehicle served;
  const std::string id = served.upload(short_plan());
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  std::string text;
  ASSERT_FALSE(ws.read_for(text, 10s));
  const auto hello = json::parse(text);
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["vehicle"], served.vehicle->name());
  EXPECT_TRUE(hello["run"].is_null());
  EXPECT_EQ(hello["state"], "idle");

  const auto run = start(served, id);
  served.vehicle->wait(30);
  const auto reference = vehicle_events(*served.vehicle, run);
  ASSERT_GT(reference.size(), 5u);
  std::vector<json> events, others;
  ASSERT_TRUE(read_events_until(ws, reference.back().seq, events, &others));
  expect_same_events(events, reference);
  for (const auto& e : events) EXPECT_EQ(e["run"], run);
  bool saw_state = false;
  double newest_t = -1.0;  // of the telemetry before each message
  for (const auto& o : others) {
    if (o["type"] == "telemetry") newest_t = std::max(newest_t, o["t"].get<double>());
    if (o["type"] != "state" || o["run"] != run) continue;
    saw_state = true;
    // A state carries the mission time it is known at, never older than telemetry sent before
    // it: a client can then refuse older samples that would undo it.
    if (newest_t >= 0) {
      ASSERT_TRUE(o.contains("t")) << o.dump();
      EXPECT_GE(o["t"].get<double>(), newest_t) << o.dump();
    }
  }
  EXPECT_TRUE(saw_state);
}

TEST(WebSocket, ReconnectWithAfterSeqGetsExactlyTheMissingEvents) {
  ServedVehicle served;
  const std::string id = served.upload(short_plan());
  const auto run = start(served, id);
  served.vehicle->wait(30);
  const auto reference = vehicle_events(*served.vehicle, run);
  ASSERT_GT(reference.size(), 6u);

  // First connection: everything from the start of the run, but it drops after 4 events.
  std::vector<json> first;
  {
    WsClient ws;
    ASSERT_FALSE(ws.connect(served.url, "/ws"));
    ASSERT_FALSE(ws.write(json{{"type", "subscribe"}, {"run", run}, {"after", 0}}.dump()));
    ASSERT_TRUE(read_events_until(ws, reference[3].seq, first));
  }
  ASSERT_EQ(first.size(), 4u);
  // Reconnection asks for what it missed.
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  ASSERT_FALSE(ws.write(json{{"type", "subscribe"}, {"run", run}, {"after", first.back()["seq"]}}.dump()));
  std::vector<json> rest;
  ASSERT_TRUE(read_events_until(ws, reference.back().seq, rest));
  expect_same_events(rest, reference, 4);
  // And nothing more: no duplicates trail behind (the next message, if any, is not an event).
  std::string text;
  if (!ws.read_for(text, 300ms)) {
    EXPECT_NE(json::parse(text)["type"], "event") << text;
  }
}

TEST(WebSocket, SlowClientLosesNoEvents) {
  ServedVehicle served(40.0);  // about 2 s of wall time for 80 s of mission
  const std::string id = served.upload(short_plan());
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  ASSERT_FALSE(ws.write(json{{"type", "subscribe"}, {"rate_hz", 50}}.dump()));
  const auto run = start(served, id);
  // Not reading while the whole mission streams by: events pile up, telemetry is replaced.
  served.vehicle->wait(60);
  const auto reference = vehicle_events(*served.vehicle, run);
  std::vector<json> events, others;
  ASSERT_TRUE(read_events_until(ws, reference.back().seq, events, &others));
  expect_same_events(events, reference);
  bool telemetry = false;
  for (const auto& o : others) telemetry |= o["type"] == "telemetry";
  EXPECT_TRUE(telemetry);
}

TEST(WebSocket, ClientTooSlowForEventsIsDisconnectedWithAReason) {
  ServerOptions o;
  o.ws_queue_limit = 4;
  LiveHubOptions live;
  live.replay_window = 64;  // a replay burst larger than the queue: overflow on the first one
  ServedVehicle served(0, o, live);
  const auto run = start(served, served.upload(short_plan()));
  served.vehicle->wait(30);
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  ASSERT_FALSE(ws.write(json{{"type", "subscribe"}, {"run", run}, {"after", 0}}.dump()));
  std::string text;
  boost::system::error_code ec;
  for (int i = 0; i < 100 && !ec; ++i) ec = ws.read_for(text, 10s);
  EXPECT_EQ(ec, boost::beast::websocket::error::closed) << ec.message();
  EXPECT_EQ(ws.close_code(), 1008);
  EXPECT_EQ(ws.close_reason(), "send queue full: client too slow");
}

TEST(WebSocket, TelemetryCarriesTheLiveState) {
  ServedVehicle served(1.0);
  const std::string id = served.upload(short_plan(600));
  const auto run = start(served, id);
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  json telemetry;
  for (int i = 0; i < 50 && telemetry.is_null(); ++i) {
    std::string text;
    ASSERT_FALSE(ws.read_for(text, 10s));
    auto j = json::parse(text);
    if (j["type"] == "telemetry") telemetry = j;
  }
  ASSERT_FALSE(telemetry.is_null());
  EXPECT_EQ(telemetry["run"], run);
  for (const char* k : {"t", "true", "est", "cmd", "cross_track_m", "step", "progress_pct", "eta_s", "state", "paused", "wall_ms"})
    EXPECT_TRUE(telemetry.contains(k)) << k;
  EXPECT_EQ(telemetry["state"], "running");
  auto c = served.client();
  EXPECT_EQ(c.post("/api/mission/abort", "").status, 202u);
}

TEST(WebSocket, BadClientMessagesGetAnErrorNotADisconnect) {
  ServedVehicle served;
  WsClient ws;
  ASSERT_FALSE(ws.connect(served.url, "/ws"));
  std::string text;
  ASSERT_FALSE(ws.read_for(text, 10s));  // hello
  for (const std::string bad : {"{", R"({"type": "subscribe", "rate_hz": 500})", R"({"type": "dance"})",
                                R"({"type": "subscribe", "after": -3})"}) {
    ASSERT_FALSE(ws.write(bad));
    ASSERT_FALSE(ws.read_for(text, 10s)) << bad;
    const auto j = json::parse(text);
    EXPECT_EQ(j["type"], "error") << bad;
    EXPECT_EQ(j["code"], "bad_json");
  }
  EXPECT_TRUE(ws.is_open());
}

TEST(WebSocket, ConnectionsOverTheLimitAreRefused) {
  ServerOptions o;
  o.max_connections = 2;
  ServedVehicle served(0, o);
  WsClient a, b, c;
  ASSERT_FALSE(a.connect(served.url, "/ws"));
  ASSERT_FALSE(b.connect(served.url, "/ws"));
  EXPECT_TRUE(c.connect(served.url, "/ws"));
  a.close();
  // The slot comes back once the server has seen the close.
  WsClient d;
  bool connected = false;
  for (int i = 0; i < 200 && !connected; ++i) {
    connected = !d.connect(served.url, "/ws");
    if (!connected) std::this_thread::sleep_for(10ms);
  }
  EXPECT_TRUE(connected);
}

TEST(WebSocket, UnknownWebSocketPathIs404) {
  ServedVehicle served;
  WsClient ws;
  EXPECT_TRUE(ws.connect(served.url, "/ws/other"));
}

}  // namespace
}  // namespace gannet::web::test
