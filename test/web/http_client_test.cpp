#include "gannet/web/http_client.hpp"

#include <gtest/gtest.h>

#include "gannet/web/shore.hpp"

namespace gannet::web {
namespace {

TEST(Url, ParsesHostPortAndBase) {
  const auto u = parse_url("http://10.0.0.7:8080/vehicle/");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->host, "10.0.0.7");
  EXPECT_EQ(u->port, "8080");
  EXPECT_EQ(u->base, "/vehicle");
  EXPECT_EQ(parse_url("http://delfim")->port, "80");
  EXPECT_EQ(parse_url("http://127.0.0.1:9")->str(), "http://127.0.0.1:9");
}

TEST(Url, HttpsIsTlsWithPort443ByDefault) {
  const auto u = parse_url("https://boat1.lan/v/");
  ASSERT_TRUE(u.has_value());
  EXPECT_TRUE(u->tls);
  EXPECT_EQ(u->host, "boat1.lan");
  EXPECT_EQ(u->port, "443");
  EXPECT_EQ(u->base, "/v");
  EXPECT_EQ(u->str(), "https://boat1.lan:443/v");
  EXPECT_EQ(parse_url("https://10.0.0.11:8443")->port, "8443");
  EXPECT_FALSE(parse_url("http://x:1")->tls);
}

TEST(Url, RefusesOtherSchemesAndBadPorts) {
  EXPECT_FALSE(parse_url("ftp://x:1").has_value());
  EXPECT_FALSE(parse_url("https://:443").has_value());
  EXPECT_FALSE(parse_url("x:1").has_value());
  EXPECT_FALSE(parse_url("http://:80").has_value());
  EXPECT_FALSE(parse_url("http://x:8o").has_value());
  EXPECT_FALSE(parse_url("http://x:").has_value());
}

TEST(ShoreVehicleArg, IsNameEqualsUrl) {
  const auto v = parse_vehicle_arg("delfim=http://127.0.0.1:8080");
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(v->name, "delfim");
  EXPECT_EQ(v->url.port, "8080");
  EXPECT_FALSE(parse_vehicle_arg("http://127.0.0.1:8080").has_value());
  EXPECT_FALSE(parse_vehicle_arg("=http://127.0.0.1:8080").has_value());
  EXPECT_FALSE(parse_vehicle_arg("a/b=http://127.0.0.1:8080").has_value());
  EXPECT_FALSE(parse_vehicle_arg("delfim=127.0.0.1:8080").has_value());
}

TEST(HttpClient, AnUnloadableCaIsATransportErrorAndNamedByTlsCaError) {
  HttpClient c(*parse_url("https://127.0.0.1:1"), "t", std::chrono::milliseconds(500), ClientTls{"/nonexistent/ca.pem"});
  const auto r = c.get("/api/status");
  EXPECT_TRUE(r.error);
  EXPECT_EQ(r.status, 0u);
  EXPECT_NE(tls_ca_error("/nonexistent/ca.pem").find("cannot load the CA certificate /nonexistent/ca.pem"), std::string::npos);
}

TEST(HttpClient, ReportsATransportErrorInsteadOfThrowing) {
  HttpClient c(*parse_url("http://127.0.0.1:1"), "", std::chrono::milliseconds(500));
  const auto r = c.get("/api/status");
  EXPECT_TRUE(r.error);
  EXPECT_EQ(r.status, 0u);
  EXPECT_FALSE(r.ok());
}

}  // namespace
}  // namespace gannet::web
