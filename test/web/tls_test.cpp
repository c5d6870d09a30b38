// The API over TLS (HTTPS, WSS) and the shore's links to vehicles over it, with a throwaway
// PKI from the openssl CLI: the right CA works, a wrong CA or a certificate for another host is
// refused, and with TLS configured no token ever crosses a plain link (a forwarder on the link
// keeps every byte the shore sent). Also: each forwarded command is logged by the vehicle with
// the shore that sent it.
#include "gannet/web/server.hpp"

#include <gtest/gtest.h>

#include "gannet/web/shore.hpp"
#include "tcp_forwarder.hpp"
#include "test_pki.hpp"
#include "web_fixture.hpp"

namespace gannet::web::test {
namespace {

using namespace std::chrono_literals;
using gannet::test::TestPki;

constexpr const char* kShoreToken = "shore-token-abcdef";

ServerOptions tls_server(const TestPki& pki) {
  ServerOptions o;
  o.tls_cert = pki.server_crt;
  o.tls_key = pki.server_key;
  return o;
}

/// A vehicle served over HTTPS only; `url` is its https:// address.
struct TlsVehicle {
  TempDir pki_dir;
  TestPki pki = gannet::test::make_test_pki(pki_dir.path());
  ServedVehicle served{0, tls_server(pki)};
  Url url = https(served.api->port());

  static Url https(std::uint16_t port) { return *parse_url("https://127.0.0.1:" + std::to_string(port)); }
  [[nodiscard]] HttpClient client(const std::filesystem::path& ca, const std::string& token = kToken) const {
    return HttpClient(url, token, 5s, ClientTls{ca.string()});
  }
};

// OpenSSL's reason, in the ssl error category: "certificate verify failed (SSL routines)".
bool is_verify_failure(const boost::system::error_code& ec) {
  return ec && ec.message().find("certificate verify failed") != std::string::npos;
}

ShoreOptions shore_options(const TempDir& dir, const std::string& name) {
  ShoreOptions o;
  o.db_path = (dir / (name + ".db")).string();
  o.name = name;
  o.server.token = kShoreToken;
  o.retry_min = 20ms;
  o.retry_max = 200ms;
  o.idle_timeout = 2s;
  o.request_timeout = 2s;
  return o;
}

TEST(TlsServer, HttpsApiAnswersAClientWithTheRightCa) {
  TlsVehicle v;
  auto c = v.client(v.pki.ca);
  const auto status = c.get("/api/status");
  ASSERT_FALSE(status.error) << status.error.message();
  EXPECT_EQ(status.status, 200u);
  EXPECT_EQ(body(status)["vehicle"], "delfim");
  // A command with the token, on the same kept-alive TLS connection.
  const auto uploaded = c.post("/api/plans", short_plan(5));
  ASSERT_EQ(uploaded.status, 201u) << uploaded.body;
  const auto started = c.post("/api/mission/start", json{{"plan_id", body(uploaded)["plan_id"]}}.dump());
  EXPECT_EQ(started.status, 202u) << started.body;
  EXPECT_EQ(v.client(v.pki.ca, "wrong").post("/api/mission/abort", "{}").status, 401u);
}

TEST(TlsServer, ClientWithTheWrongCaIsRefusedBeforeSendingAnything) {
  TlsVehicle v;
  auto c = v.client(v.pki.other_ca);
  const auto r = c.get("/api/status");
  EXPECT_TRUE(is_verify_failure(r.error)) << r.error.message();
  EXPECT_EQ(r.status, 0u);
  WsClient ws(2s, 5s, ClientTls{v.pki.other_ca.string()});
  EXPECT_TRUE(is_verify_failure(ws.connect(v.url, "/ws", kToken)));
}

TEST(TlsServer, CertificateOfAnotherHostIsRefused) {
  TempDir pki_dir;
  const auto pki = gannet::test::make_test_pki(pki_dir.path());
  ServerOptions so;
  so.tls_cert = pki.other_host_crt;  // signed by the right CA, but for 10.9.8.7
  so.tls_key = pki.other_host_key;
  ServedVehicle served(0, so);
  HttpClient c(TlsVehicle::https(served.api->port()), kToken, 5s, ClientTls{pki.ca.string()});
  EXPECT_TRUE(is_verify_failure(c.get("/api/status").error));
}

TEST(TlsServer, PlainHttpToATlsPortGetsNoAnswer) {
  TlsVehicle v;
  HttpClient plain(*parse_url("http://127.0.0.1:" + std::to_string(v.served.api->port())), kToken, 2s);
  const auto r = plain.get("/api/status");
  EXPECT_TRUE(r.error) << r.status << " " << r.body;
  EXPECT_EQ(r.status, 0u);
}

TEST(TlsServer, UnloadableCertificateOrKeyIsNamed) {
  TempDir dir;
  const auto pki = gannet::test::make_test_pki(dir.path());
  auto start_with = [&](const fs::path& cert, const fs::path& key) -> std::string {
    ServerOptions o;
    o.token = kToken;
    o.tls_cert = cert;
    o.tls_key = key;
    Server s(o, Router{});
    try {
      s.start();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "started";
  };
  const auto missing = (dir / "missing.crt").string();
  EXPECT_NE(start_with(missing, pki.server_key).find("certificate " + missing), std::string::npos);
  // A key that is not the certificate's.
  const auto other_key = start_with(pki.server_crt, pki.other_host_key);
  EXPECT_NE(other_key.find("key " + pki.other_host_key.string()), std::string::npos) << other_key;
  EXPECT_NE(start_with(pki.server_crt, "").find("--tls-key"), std::string::npos);
  EXPECT_EQ(start_with(pki.server_crt, pki.server_key), "started");
}

TEST(TlsServer, WssStreamsTheHelloAndEveryEvent) {
  TlsVehicle v;
  auto c = v.client(v.pki.ca);
  const auto id = body(c.post("/api/plans", short_plan(5)))["plan_id"].get<std::string>();
  const auto run = body(c.post("/api/mission/start", json{{"plan_id", id}}.dump()))["run"].get<std::int64_t>();
  ASSERT_TRUE(v.served.vehicle->wait(60).has_value());
  const auto reference = vehicle_events(*v.served.vehicle, run);
  ASSERT_FALSE(reference.empty());

  WsClient ws(5s, 10s, ClientTls{v.pki.ca.string()});
  ASSERT_FALSE(ws.connect(v.url, "/ws", kToken));
  std::string text;
  ASSERT_FALSE(ws.read_for(text, 10s));
  EXPECT_EQ(json::parse(text)["type"], "hello");
  ASSERT_FALSE(ws.write(json{{"type", "subscribe"}, {"run", run}, {"after", 0}}.dump()));
  std::vector<std::uint64_t> seqs;
  while (seqs.size() < reference.size()) {
    ASSERT_FALSE(ws.read_for(text, 10s));
    const auto j = json::parse(text);
    if (j["type"] == "event" && j["run"] == run) seqs.push_back(j["seq"]);
  }
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], reference[i].seq);
  ws.close();
}

TEST(TlsShore, MirrorsAVehicleOverHttpsAndServesItsOwnApiOverHttps) {
  TlsVehicle v;
  auto c = v.client(v.pki.ca);
  const auto id = body(c.post("/api/plans", short_plan(5)))["plan_id"].get<std::string>();
  const auto first = body(c.post("/api/mission/start", json{{"plan_id", id}}.dump()))["run"].get<std::int64_t>();
  ASSERT_TRUE(v.served.vehicle->wait(60).has_value());

  TempDir dir;
  auto o = shore_options(dir, "shore-a");
  o.vehicles.push_back({"delfim", v.url, kToken});
  o.vehicle_tls.ca_file = v.pki.ca.string();
  o.server.tls_cert = v.pki.server_crt;  // the shore serves HTTPS too (same CA, same host)
  o.server.tls_key = v.pki.server_key;
  Shore shore(o);
  shore.start();
  const auto reference = vehicle_events(*v.served.vehicle, first);
  ASSERT_TRUE(eventually([&] { return shore.mirrored_events("delfim", first).size() == reference.size(); }));
  expect_same_log(shore.mirrored_events("delfim", first), reference);

  HttpClient sc(TlsVehicle::https(shore.port()), kShoreToken, 5s, ClientTls{v.pki.ca.string()});
  // The shore's status poll is apart from its event mirror: wait for it rather than race it.
  ASSERT_TRUE(eventually([&] {
    const auto vs = body(sc.get("/api/vehicles"))["vehicles"];
    return vs.size() == 1 && vs[0]["link"] == "up" && vs[0]["plan_id"] == id;
  }));
  const auto vehicles = body(sc.get("/api/vehicles"))["vehicles"];
  ASSERT_EQ(vehicles.size(), 1u);
  EXPECT_EQ(vehicles[0]["url"], v.url.str());
  EXPECT_EQ(vehicles[0]["link"], "up");
  // What the fleet map draws, from the vehicle's last status (the position as of the shore's
  // last poll: the vehicle keeps station after the end, so it is not compared).
  const auto vstatus = body(c.get("/api/status"));
  EXPECT_EQ(vehicles[0]["plan_id"], id);
  EXPECT_TRUE(vehicles[0]["position"]["n"].is_number() && vehicles[0]["position"]["e"].is_number());
  EXPECT_TRUE(vehicles[0]["heading_deg"].is_number());
  EXPECT_EQ(vehicles[0]["step"], vstatus["step"]);
  EXPECT_EQ(vehicles[0]["alarms"], vstatus["alarms"].size());
  EXPECT_EQ(vehicles[0]["last_alarm"].is_null(), vstatus["alarms"].empty());
  // A command through the shore reaches the vehicle over TLS with the vehicle's token.
  const auto started = sc.post("/api/vehicles/delfim/mission/start", json{{"plan_id", id}}.dump());
  ASSERT_EQ(started.status, 202u) << started.body;
  const auto second = body(started)["run"].get<std::int64_t>();
  ASSERT_TRUE(v.served.vehicle->wait(60).has_value());
  const auto ref2 = vehicle_events(*v.served.vehicle, second);
  ASSERT_TRUE(eventually([&] { return shore.mirrored_events("delfim", second).size() == ref2.size(); }));
  expect_same_log(shore.mirrored_events("delfim", second), ref2);

  // The shore's /ws over WSS.
  WsClient ws(5s, 10s, ClientTls{v.pki.ca.string()});
  ASSERT_FALSE(ws.connect(TlsVehicle::https(shore.port()), "/ws?vehicle=delfim"));
  std::string text;
  ASSERT_FALSE(ws.read_for(text, 10s));
  EXPECT_EQ(json::parse(text)["type"], "hello");
  ws.close();
  shore.stop();
}

TEST(TlsShore, LinkWithTheWrongCaStaysDownAndSaysWhy) {
  TlsVehicle v;
  TempDir dir;
  auto o = shore_options(dir, "shore-a");
  o.vehicles.push_back({"delfim", v.url, kToken});
  o.vehicle_tls.ca_file = v.pki.other_ca.string();
  Shore shore(o);
  shore.start();
  ASSERT_TRUE(eventually([&] { return !shore.links()[0].error.empty(); }));
  const auto link = shore.links()[0];
  EXPECT_FALSE(link.up);
  EXPECT_NE(link.error.find("certificate verify failed"), std::string::npos) << link.error;
  EXPECT_EQ(link.connects, 0u);
  HttpClient sc(*parse_url("http://127.0.0.1:" + std::to_string(shore.port())), kShoreToken);
  const auto vehicles = body(sc.get("/api/vehicles"))["vehicles"];
  EXPECT_NE(vehicles[0]["error"].get<std::string>().find("certificate verify failed"), std::string::npos);
  shore.stop();
}

TEST(TlsShore, PlainVehicleLinkNeverCarriesTheTokenWhenTlsIsConfigured) {
  ServedVehicle served;  // plain HTTP, open reads
  const std::string id = served.upload(short_plan(5));
  auto c = served.client();
  const auto run = body(c.post("/api/mission/start", json{{"plan_id", id}}.dump()))["run"].get<std::int64_t>();
  ASSERT_TRUE(served.vehicle->wait(60).has_value());
  TcpForwarder link("127.0.0.1", served.api->port());  // what a listener on the radio hears

  TempDir pki_dir;
  const auto pki = gannet::test::make_test_pki(pki_dir.path());
  TempDir dir;
  auto o = shore_options(dir, "shore-a");
  o.vehicles.push_back({"delfim", *parse_url("http://127.0.0.1:" + std::to_string(link.port())), kToken});
  o.vehicle_tls.ca_file = pki.ca.string();
  Shore shore(o);
  shore.start();
  // The mirror works from the open reads...
  const auto reference = vehicle_events(*served.vehicle, run);
  ASSERT_TRUE(eventually([&] { return shore.mirrored_events("delfim", run).size() == reference.size(); }));
  expect_same_log(shore.mirrored_events("delfim", run), reference);
  // ...and commands are refused by the shore itself, never sent.
  HttpClient sc(*parse_url("http://127.0.0.1:" + std::to_string(shore.port())), kShoreToken);
  const auto refused = sc.post("/api/vehicles/delfim/mission/start", json{{"plan_id", id}}.dump());
  EXPECT_EQ(refused.status, 403u);
  EXPECT_EQ(body(refused)["error"]["code"], "insecure_link");
  shore.stop();

  const std::string heard = link.sent();
  EXPECT_NE(heard.find("GET /api/runs"), std::string::npos);  // the capture did see the link's traffic
  EXPECT_EQ(heard.find(kToken), std::string::npos);
  EXPECT_EQ(heard.find("Authorization"), std::string::npos);
  EXPECT_EQ(heard.find("authorization"), std::string::npos);
  EXPECT_EQ(heard.find("/api/mission/start"), std::string::npos);
  EXPECT_EQ(served.vehicle->runs().size(), 1u);
}

TEST(ShoreCommands, VehicleLogsWhichOfTwoShoresSentEachCommand) {
  ServedVehicle served(1.0);  // real time: the mission still runs when the second shore aborts it
  const std::string id = served.upload(short_plan(600));
  TempDir dir;
  auto oa = shore_options(dir, "shore-a");
  oa.vehicles.push_back({"delfim", served.url, kToken});
  auto ob = shore_options(dir, "shore-b");
  ob.vehicles.push_back({"delfim", served.url, kToken});
  Shore a(oa), b(ob);
  a.start();
  b.start();
  HttpClient ca(*parse_url("http://127.0.0.1:" + std::to_string(a.port())), kShoreToken);
  HttpClient cb(*parse_url("http://127.0.0.1:" + std::to_string(b.port())), kShoreToken);
  testing::internal::CaptureStderr();
  const auto started = ca.post("/api/vehicles/delfim/mission/start", json{{"plan_id", id}}.dump());
  eventually([&] { return served.vehicle->status().state == "running"; });
  const auto aborted = cb.post("/api/vehicles/delfim/mission/abort", "{}");
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(started.status, 202u) << started.body;
  EXPECT_EQ(aborted.status, 202u) << aborted.body;
  EXPECT_NE(log.find("gannet: command POST /api/mission/start from shore-a"), std::string::npos) << log;
  EXPECT_NE(log.find("gannet: command POST /api/mission/abort from shore-b"), std::string::npos) << log;
  b.stop();
  a.stop();
}

}  // namespace
}  // namespace gannet::web::test
