// The vehicle API over real HTTP on loopback (docs/api.md): uploads, commands and their token,
// limits, errors, reads, static files.
#include "gannet/web/vehicle_api.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <set>

#include "web_fixture.hpp"

namespace gannet::web::test {
namespace {

namespace net = boost::asio;
namespace http = boost::beast::http;

/// Sends `raw` bytes on a fresh connection and reads one response (for requests a well-behaved
/// client would not send: a body announced larger than it is, bad framing).
HttpResult raw_exchange(const Url& url, const std::string& raw) {
  net::io_context ioc;
  net::ip::tcp::socket socket(ioc);
  net::ip::tcp::resolver resolver(ioc);
  HttpResult out;
  net::connect(socket, resolver.resolve(url.host, url.port), out.error);
  if (out.error) return out;
  net::write(socket, net::buffer(raw), out.error);
  if (out.error) return out;
  boost::beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(socket, buffer, res, out.error);
  if (out.error) return out;
  out.status = res.result_int();
  out.body = res.body();
  return out;
}

class ApiTest : public ::testing::Test {
 protected:
  ServedVehicle served;
};

TEST_F(ApiTest, StatusIsOpenToReadAndIdleBeforeAnyMission) {
  auto c = served.client("");
  const auto r = c.get("/api/status");
  ASSERT_EQ(r.status, 200u) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  const auto j = body(r);
  EXPECT_EQ(j["state"], "idle");
  EXPECT_TRUE(j["run"].is_null());
  EXPECT_EQ(j["vehicle"], served.vehicle->name());
}

TEST_F(ApiTest, UploadOfAValidPlanAnswers201WithItsIdAndReport) {
  auto c = served.client();
  const auto r = c.post("/api/plans", read_file(kExamples / "harbour_survey.json"));
  ASSERT_EQ(r.status, 201u) << r.body;
  const auto j = body(r);
  const std::string id = j["plan_id"];
  EXPECT_FALSE(id.empty());
  EXPECT_EQ(j["report"]["errors"].size(), 0u);
  // Same text again: same id, still 201.
  EXPECT_EQ(body(c.post("/api/plans", read_file(kExamples / "harbour_survey.json")))["plan_id"], id);

  const auto list = body(c.get("/api/plans"));
  ASSERT_EQ(list["plans"].size(), 1u);
  EXPECT_EQ(list["plans"][0]["plan_id"], id);
  EXPECT_EQ(list["plans"][0]["name"], "harbour-survey");

  const auto one = body(c.get("/api/plans/" + id));
  EXPECT_EQ(one["plan"]["name"], "harbour-survey");
  ASSERT_TRUE(one["geometry"].is_object());
  bool survey_path = false;
  for (const auto& p : one["geometry"]["paths"]) survey_path |= p["kind"] == "survey_grid" && p["points"].size() > 4;
  EXPECT_TRUE(survey_path) << one["geometry"].dump();
  EXPECT_EQ(one["geometry"]["geofence"].size(), 4u);
  EXPECT_EQ(one["geometry"]["obstacles"].size(), 2u);
}

TEST_F(ApiTest, UploadOfAnInvalidPlanAnswers422WithEveryErrorAndPointer) {
  auto plan = json::parse(read_file(kExamples / "harbour_survey.json"));
  plan["steps"][0]["speed_mps"] = -1.0;
  plan["steps"][1]["do"] = "no_such_primitive";
  auto c = served.client();
  const auto r = c.post("/api/plans", plan.dump());
  ASSERT_EQ(r.status, 422u) << r.body;
  const auto j = body(r);
  EXPECT_EQ(j["error"]["code"], "invalid_plan");
  ASSERT_GE(j["error"]["details"].size(), 2u) << r.body;
  std::set<std::string> pointers;
  for (const auto& d : j["error"]["details"]) {
    EXPECT_TRUE(d.contains("code") && d.contains("message"));
    pointers.insert(d["pointer"].get<std::string>());
  }
  EXPECT_TRUE(pointers.count("/steps/0/speed_mps")) << r.body;
  EXPECT_TRUE(pointers.count("/steps/1/do")) << r.body;
  EXPECT_TRUE(j["report"].is_object());
  EXPECT_TRUE(body(c.get("/api/plans"))["plans"].empty());
}

TEST_F(ApiTest, CommandsWithoutOrWithAWrongTokenAre401) {
  const std::string plan = read_file(kExamples / "harbour_survey.json");
  for (const std::string& token : std::vector<std::string>{"", "wrong-token", std::string(kToken) + "x"}) {
    auto c = served.client(token);
    for (const auto& [target, b] : std::vector<std::pair<std::string, std::string>>{
             {"/api/plans", plan},
             {"/api/mission/start", R"({"plan_id": "x"})"},
             {"/api/mission/pause", ""},
             {"/api/mission/resume", ""},
             {"/api/mission/abort", "{}"},
             {"/api/heartbeat", "{}"}}) {
      const auto r = c.post(target, b);
      EXPECT_EQ(r.status, 401u) << target << " token '" << token << "'";
      EXPECT_EQ(body(r)["error"]["code"], "unauthorized");
      EXPECT_EQ(r.headers.count("www-authenticate"), 1u);
    }
  }
  EXPECT_TRUE(served.vehicle->plans().empty());
}

TEST_F(ApiTest, HeartbeatWithTheTokenKeepsTheLinkAlive) {
  const auto r = served.client().post("/api/heartbeat", "{}");
  ASSERT_EQ(r.status, 200u) << r.body;
  EXPECT_EQ(body(r)["ok"], true);
  EXPECT_EQ(body(r)["link_lost"], false);
  EXPECT_EQ(body(served.client().get("/api/status"))["link_lost"], false);
}

TEST_F(ApiTest, MalformedJsonIs400) {
  auto c = served.client();
  for (const char* b : {R"({"gannet_plan": 1,)", "not json", "{\"a\": [1, 2}"}) {
    const auto r = c.post("/api/plans", b);
    EXPECT_EQ(r.status, 400u) << b;
    EXPECT_EQ(body(r)["error"]["code"], "bad_json");
  }
  const auto r = c.post("/api/mission/start", "[1,2]");
  EXPECT_EQ(r.status, 400u);
  EXPECT_EQ(c.post("/api/mission/start", R"({"plan_id": 7})").status, 400u);
}

TEST_F(ApiTest, JsonDeeperThanTheLimitIs400) {
  auto c = served.client();
  const std::string deep = std::string(65, '[') + std::string(65, ']');
  const auto r = c.post("/api/plans", deep);
  EXPECT_EQ(r.status, 400u);
  EXPECT_NE(body(r)["error"]["message"].get<std::string>().find("deeper"), std::string::npos);
  EXPECT_EQ(c.post("/api/mission/pause", "{\"a\":" + deep + "}").status, 400u);
}

TEST(ApiLimits, BodyOverTheLimitIs413) {
  ServerOptions o;
  o.body_limit_bytes = 1000;
  ServedVehicle served(0, o);
  // Announced over the limit: answered on the header, before the body is sent.
  const auto announced = raw_exchange(served.url, std::string("POST /api/plans HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ") +
                                                      kToken + "\r\nContent-Length: 20000000\r\n\r\n{");
  ASSERT_FALSE(announced.error) << announced.error.message();
  EXPECT_EQ(announced.status, 413u);
  EXPECT_EQ(json::parse(announced.body)["error"]["code"], "too_large");
  // Chunked, so the size shows only while reading.
  std::string chunked = std::string("POST /api/plans HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ") + kToken +
                        "\r\nTransfer-Encoding: chunked\r\n\r\n";
  for (int i = 0; i < 3; ++i) chunked += "3e8\r\n" + std::string(1000, ' ') + "\r\n";
  chunked += "0\r\n\r\n";
  const auto streamed = raw_exchange(served.url, chunked);
  ASSERT_FALSE(streamed.error) << streamed.error.message();
  EXPECT_EQ(streamed.status, 413u);
  // At the limit it is read (and is then just bad JSON).
  auto c = served.client();
  EXPECT_EQ(c.post("/api/plans", std::string(1000, '[')).status, 400u);
}

TEST(ApiLimits, DefaultLimitIs16MiB) {
  ServedVehicle served;
  auto c = served.client();
  const auto r = c.post("/api/plans", std::string((16u << 20) + 1, ' '));
  EXPECT_EQ(r.status, 413u) << r.error.message();
}

TEST_F(ApiTest, UnknownRouteIs404AndWrongMethodIs405) {
  auto c = served.client();
  auto r = c.get("/api/nothing/here");
  EXPECT_EQ(r.status, 404u);
  EXPECT_EQ(body(r)["error"]["code"], "not_found");
  r = c.request("DELETE", "/api/plans");
  EXPECT_EQ(r.status, 405u);
  EXPECT_EQ(body(r)["error"]["code"], "method_not_allowed");
  EXPECT_EQ(r.headers["allow"], "POST, GET");
  EXPECT_EQ(c.get("/api/plans/0000").status, 404u);
  EXPECT_EQ(c.get("/api/runs/99/events").status, 404u);
  EXPECT_EQ(c.get("/api/runs/abc/events").status, 404u);
  EXPECT_EQ(c.get("/api/net").status, 404u);
}

TEST_F(ApiTest, MissionCommandsFollowTheVehicleState) {
  auto c = served.client();
  EXPECT_EQ(c.post("/api/mission/pause", "").status, 409u);
  EXPECT_EQ(body(c.post("/api/mission/start", R"({"plan_id": "nope"})"))["error"]["code"], "not_found");
  const std::string id = served.upload(short_plan());
  const auto started = c.post("/api/mission/start", json{{"plan_id", id}}.dump());
  ASSERT_EQ(started.status, 202u) << started.body;
  const auto run = body(started)["run"].get<std::int64_t>();
  EXPECT_EQ(body(started)["state"], "running");
  served.vehicle->wait(30);
  const auto runs = body(c.get("/api/runs"))["runs"];
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["run"], run);
  EXPECT_EQ(runs[0]["plan_id"], id);
  EXPECT_EQ(runs[0]["outcome"], "completed");
  EXPECT_EQ(c.post("/api/mission/abort", "").status, 409u);

  // A second run, aborted.
  ServedVehicle slow(1.0);
  auto sc = slow.client();
  const std::string sid = slow.upload(short_plan());
  ASSERT_EQ(sc.post("/api/mission/start", json{{"plan_id", sid}}.dump()).status, 202u);
  EXPECT_EQ(sc.post("/api/mission/start", json{{"plan_id", sid}}.dump()).status, 409u);
  EXPECT_EQ(sc.post("/api/mission/pause", "").status, 202u);
  EXPECT_EQ(sc.post("/api/mission/pause", "{}").status, 202u);
  EXPECT_EQ(sc.post("/api/mission/resume", "").status, 202u);
  EXPECT_EQ(sc.post("/api/mission/abort", "").status, 202u);
  slow.vehicle->wait(30);
  EXPECT_EQ(body(sc.get("/api/runs"))["runs"][0]["outcome"], "aborted");
}

TEST_F(ApiTest, ContactReportsAreCheckedWithPointersAndReachTheContactTask) {
  auto c = served.client();
  const std::string good = R"({"id": 235000001, "t": 1.0, "position": {"n": 50, "e": 20}, "cog_deg": 90, "sog_mps": 1.5, "name": "MOTHER"})";
  EXPECT_EQ(body(c.post("/api/contacts", good))["error"]["code"], "conflict");  // no mission yet
  EXPECT_EQ(served.client("wrong").post("/api/contacts", good).status, 401u);
  ServedVehicle slow(1.0);
  auto sc = slow.client();
  ASSERT_EQ(sc.post("/api/mission/start", json{{"plan_id", slow.upload(short_plan())}}.dump()).status, 202u);
  const auto pointers = [&](const std::string& b) {
    const auto r = sc.post("/api/contacts", b);
    EXPECT_EQ(r.status, 400u) << b;
    std::vector<std::string> out;
    const json j = body(r);
    for (const auto& d : j["error"]["details"]) out.push_back(d["pointer"]);
    EXPECT_EQ(j["error"]["code"], "bad_contact") << r.body;
    return out;
  };
  EXPECT_EQ(pointers(R"({"t": 1, "position": {"n": 0, "e": 0}})"), std::vector<std::string>{"/id"});
  EXPECT_EQ(pointers(R"({"id": 0, "t": -1, "position": {"n": 0}})"), (std::vector<std::string>{"/id", "/t", "/position/e"}));
  EXPECT_EQ(pointers(R"({"id": 5, "t": 1, "position": {"lat": 91, "lon": 0}, "cog_deg": 10})"),
            (std::vector<std::string>{"/position/lat", "/sog_mps"}));
  EXPECT_EQ(pointers(R"({"id": 5, "t": 1, "position": [0, 0], "speed": 3})"), (std::vector<std::string>{"/speed", "/position"}));
  EXPECT_EQ(pointers(R"({"id": 5, "t": 1, "position": {"n": 0, "e": 0}, "name": "a name much longer than twenty"})"),
            std::vector<std::string>{"/name"});
  // {lat, lon} needs the plan's origin; this plan has none.
  const auto geo = sc.post("/api/contacts", R"({"id": 5, "t": 1, "position": {"lat": 38.5, "lon": -28.6}})");
  EXPECT_EQ(geo.status, 400u);
  EXPECT_NE(body(geo)["error"]["message"].get<std::string>().find("origin"), std::string::npos);
  ASSERT_EQ(sc.post("/api/contacts", good).status, 202u);
  // The CPA needs the vehicle's own estimate too, which a loaded machine may not have yet when
  // the contact first shows (cpa_m null until then): wait for both.
  json seen = nullptr;
  for (int i = 0; i < 100 && (seen.is_null() || !seen["cpa_m"].is_number()); ++i) {
    const json status = body(sc.get("/api/status"));
    for (const auto& k : status["contacts"])
      if (k["id"] == 235000001) seen = k;
    if (seen.is_null() || !seen["cpa_m"].is_number()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(seen.is_null()) << "the contact never appeared in the status: " << sc.get("/api/status").body;
  EXPECT_EQ(seen["name"], "MOTHER");
  EXPECT_NEAR(seen["cog_deg"].get<double>(), 90.0, 1e-6);
  EXPECT_NEAR(seen["sog_mps"].get<double>(), 1.5, 1e-6);
  EXPECT_TRUE(seen["cpa_m"].is_number());
  EXPECT_EQ(sc.post("/api/mission/abort", "").status, 202u);
  slow.vehicle->wait(30);
}

TEST_F(ApiTest, EventsAfterSeqPageExactlyTheRest) {
  const std::string id = served.upload(short_plan());
  auto c = served.client();
  const auto run = body(c.post("/api/mission/start", json{{"plan_id", id}}.dump()))["run"].get<std::int64_t>();
  served.vehicle->wait(30);
  const auto reference = vehicle_events(*served.vehicle, run);
  ASSERT_GT(reference.size(), 5u);
  const std::string base = "/api/runs/" + std::to_string(run) + "/events";
  const auto all = body(c.get(base));
  ASSERT_EQ(all["events"].size(), reference.size());
  EXPECT_FALSE(all["more"].get<bool>());
  for (std::size_t i = 0; i < reference.size(); ++i) {
    EXPECT_EQ(all["events"][i]["seq"], reference[i].seq);
    EXPECT_EQ(all["events"][i]["name"], reference[i].name);
    EXPECT_EQ(all["events"][i]["t"], reference[i].sim_time_s);
  }
  const auto after = reference[2].seq;
  const auto rest = body(c.get(base + "?after=" + std::to_string(after) + "&limit=2"));
  ASSERT_EQ(rest["events"].size(), 2u);
  EXPECT_EQ(rest["events"][0]["seq"], after + 1);
  EXPECT_TRUE(rest["more"].get<bool>());
  EXPECT_EQ(c.get(base + "?after=-1").status, 400u);
  EXPECT_EQ(c.get(base + "?limit=abc").status, 400u);

  const auto tel = body(c.get("/api/runs/" + std::to_string(run) + "/telemetry?from=10&to=20"));
  ASSERT_FALSE(tel["telemetry"].empty());
  for (const auto& t : tel["telemetry"]) {
    EXPECT_GE(t["t"].get<double>(), 10.0);
    EXPECT_LE(t["t"].get<double>(), 20.0);
    EXPECT_TRUE(t["est"].contains("heading_deg"));
  }
  const auto net = body(c.get("/api/net"));
  EXPECT_EQ(net["run"], run);
  EXPECT_FALSE(net["places"].empty());
  EXPECT_FALSE(net["arcs"].empty());
  EXPECT_EQ(net["dot"].get<std::string>().rfind("digraph", 0), 0u);
}

TEST(ApiAuth, ProtectedReadsNeedTheTokenToo) {
  ServerOptions o;
  o.protect_reads = true;
  ServedVehicle served(0, o);
  auto anonymous = served.client("");
  EXPECT_EQ(anonymous.get("/api/status").status, 401u);
  // The UI's files (no vehicle data) stay open: a browser opening the page sends no token.
  EXPECT_NE(anonymous.get("/").status, 401u);
  auto c = served.client();
  EXPECT_EQ(c.get("/api/status").status, 200u);
  WsClient ws;
  EXPECT_TRUE(ws.connect(served.url, "/ws"));
  EXPECT_FALSE(ws.connect(served.url, "/ws", kToken));
  WsClient by_query;
  EXPECT_FALSE(by_query.connect(served.url, std::string("/ws?token=") + kToken));
}

TEST(ApiStatic, ServesTheUiAndRefusesTraversal) {
  TempDir outside;
  std::ofstream(outside / "secret.txt") << "secret";
  ServedVehicle served;
  const fs::path ui = served.dir / "ui";
  fs::create_directories(ui / "assets");
  std::ofstream(ui / "index.html") << "<!doctype html><title>gannet</title>";
  std::ofstream(ui / "assets" / "app.js") << "console.log('gannet')";
  std::ofstream(served.dir / "vehicle-secret.txt") << "secret";
  fs::create_symlink(outside / "secret.txt", ui / "link.txt");
  auto c = served.client("");
  auto r = c.get("/");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  r = c.get("/assets/app.js");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(c.request("HEAD", "/assets/app.js").status, 200u);
  for (const char* p : {"/../vehicle-secret.txt", "/%2e%2e/vehicle-secret.txt", "/assets/%2e%2e/%2e%2e/vehicle-secret.txt",
                        "/assets/..%2F..%2Fvehicle-secret.txt", "/link.txt", "/nothing.js"}) {
    r = c.get(p);
    EXPECT_TRUE(r.status == 404u || r.status == 400u) << p << " -> " << r.status;
    EXPECT_EQ(r.body.find("secret\""), std::string::npos);
    EXPECT_NE(r.body, "secret");
  }
  EXPECT_EQ(c.post("/index.html", "").status, 405u);
}

TEST_F(ApiTest, GarbageRequestsGet400AndTheServerCarriesOn) {
  for (const std::string raw : {"GARBAGE\r\n\r\n", "GET /api/status HTTP/9.9\r\n\r\n",
                                "GET /api/status HTTP/1.1\r\nContent-Length: nope\r\n\r\n",
                                "POST /api/plans HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n"}) {
    const auto r = raw_exchange(served.url, raw);
    EXPECT_TRUE(r.error || r.status == 400u) << raw << " -> " << r.status;
  }
  auto c = served.client();
  EXPECT_EQ(c.get("/api/status").status, 200u);
}

TEST_F(ApiTest, KeepAliveServesManyRequestsOnOneConnection) {
  auto c = served.client();
  for (int i = 0; i < 50; ++i) ASSERT_EQ(c.get("/api/status").status, 200u) << i;
}

}  // namespace
}  // namespace gannet::web::test
