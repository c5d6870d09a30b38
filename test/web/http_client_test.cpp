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

TEST(Url, RefusesOtherSchemesAndBadPorts) {
  EXPECT_FALSE(parse_url("https://x:1").has_value());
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

TEST(HttpClient, ReportsATransportErrorInsteadOfThrowing) {
  HttpClient c(*parse_url("http://127.0.0.1:1"), "", std::chrono::milliseconds(500));
  const auto r = c.get("/api/status");
  EXPECT_TRUE(r.error);
  EXPECT_EQ(r.status, 0u);
  EXPECT_FALSE(r.ok());
}

}  // namespace
}  // namespace gannet::web
