#include "gannet/drivers/driver_set.hpp"

#include <atomic>
#include <memory>

#include <gtest/gtest.h>

namespace gannet::drivers {
namespace {

const char* kGood = R"({
  "format": "gannet-vehicle-config-1",
  "origin": {"lat_deg": 38.7433, "lon_deg": -9.155},
  "drivers": [
    {"name": "gnss", "kind": "nav", "uri": "file:///dev/null?speed=0"},
    {"name": "thrusters", "kind": "can_actuators", "uri": "loopback://cfg", "simulated_nodes": true,
     "params": {"period_s": 0.02, "enable": false}}
  ]})";

math::Diagnostic only(const DriverConfigResult& r) {
  EXPECT_FALSE(r.config);
  EXPECT_EQ(r.diagnostics.size(), 1u);
  return r.diagnostics.empty() ? math::Diagnostic{} : r.diagnostics[0];
}

std::string with(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

TEST(DriverConfig, ParsesDriversAndParams) {
  const auto r = parse_driver_config(kGood, "v.json");
  ASSERT_TRUE(r.config) << (r.diagnostics.empty() ? "" : r.diagnostics[0].to_string());
  ASSERT_EQ(r.config->drivers.size(), 2u);
  EXPECT_EQ(r.config->drivers[1].kind, "can_actuators");
  EXPECT_TRUE(r.config->drivers[1].simulated_nodes);
  EXPECT_EQ(std::get<double>(r.config->drivers[1].params.at("period_s")), 0.02);
  EXPECT_EQ(std::get<bool>(r.config->drivers[1].params.at("enable")), false);
}

TEST(DriverConfig, RejectsWrongFormat) {
  const auto d = only(parse_driver_config(with("gannet-vehicle-config-1", "v0"), "v.json"));
  EXPECT_EQ(d.code, "config.format");
  EXPECT_EQ(d.pointer, "/format");
}

TEST(DriverConfig, RejectsLatitudeOutOfRange) {
  const auto d = only(parse_driver_config(with("38.7433", "91"), "v.json"));
  EXPECT_EQ(d.code, "config.origin");
  EXPECT_EQ(d.pointer, "/origin/lat_deg");
}

TEST(DriverConfig, RejectsUnknownKind) {
  const auto d = only(parse_driver_config(with("\"kind\": \"nav\"", "\"kind\": \"sonar\""), "v.json"));
  EXPECT_EQ(d.code, "config.driver.kind");
  EXPECT_EQ(d.pointer, "/drivers/0/kind");
}

TEST(DriverConfig, RejectsUriWithoutScheme) {
  const auto d = only(parse_driver_config(with("file:///dev/null?speed=0", "/dev/ttyUSB0"), "v.json"));
  EXPECT_EQ(d.code, "config.driver.uri");
  EXPECT_EQ(d.pointer, "/drivers/0/uri");
}

TEST(DriverConfig, RejectsDuplicateNames) {
  const auto d = only(parse_driver_config(with("\"thrusters\"", "\"gnss\""), "v.json"));
  EXPECT_EQ(d.code, "config.driver.duplicate");
  EXPECT_EQ(d.pointer, "/drivers/1/name");
}

TEST(DriverConfig, SimulatedNodesNeedALoopbackBus) {
  const auto d = only(parse_driver_config(with("loopback://cfg", "socketcan://can0"), "v.json"));
  EXPECT_EQ(d.code, "config.driver.uri");
  EXPECT_EQ(d.pointer, "/drivers/1/uri");
}

TEST(DriverConfig, ActuatorParamsAreValidatedByTheTaskSchema) {
  const auto r = parse_driver_config(with("\"period_s\": 0.02", "\"period_s\": 5.0"), "v.json");
  ASSERT_TRUE(r.config);
  const auto opened = open_drivers(*r.config);
  EXPECT_FALSE(opened.drivers);
  ASSERT_EQ(opened.diagnostics.size(), 1u);
  EXPECT_EQ(opened.diagnostics[0].pointer.rfind("/drivers/1/params", 0), 0u) << opened.diagnostics[0].to_string();
}

TEST(DriverConfig, ANavDriversStaleTimeoutIsSecondsAndValidated) {
  const std::string gnss = R"({"name": "gnss", "kind": "nav", "uri": "file:///dev/null?speed=0"})";
  auto r = parse_driver_config(with(gnss, R"({"name": "gnss", "kind": "nav", "uri": "file:///dev/null?speed=0", "params": {"stale_s": 2.5}})"), "v.json");
  ASSERT_TRUE(r.config);
  auto opened = open_drivers(*r.config);
  ASSERT_TRUE(opened.drivers) << (opened.diagnostics.empty() ? "" : opened.diagnostics[0].to_string());
  EXPECT_DOUBLE_EQ(opened.drivers->nav().at(0).stale_s, 2.5);
  EXPECT_DOUBLE_EQ(open_drivers(*parse_driver_config(kGood, "v.json").config).drivers->nav().at(0).stale_s, 0.0);
  for (const char* bad : {"0", "-1", "4000", "\"soon\""}) {
    r = parse_driver_config(with(gnss, std::string(R"({"name": "gnss", "kind": "nav", "uri": "file:///dev/null?speed=0", "params": {"stale_s": )") + bad + "}}"), "v.json");
    ASSERT_TRUE(r.config) << bad;
    opened = open_drivers(*r.config);
    EXPECT_FALSE(opened.drivers) << bad;
    ASSERT_EQ(opened.diagnostics.size(), 1u) << bad;
    EXPECT_EQ(opened.diagnostics[0].code, "config.driver.params");
    EXPECT_EQ(opened.diagnostics[0].pointer, "/drivers/0/params/stale_s");
  }
}

TEST(DriverConfig, OpensAndDrivesSimulatedNodes) {
  const auto r = parse_driver_config(kGood, "v.json");
  ASSERT_TRUE(r.config);
  // The clock is read by the I/O thread too: share it through an atomic.
  auto ticks = std::make_shared<std::atomic<std::int64_t>>(0);
  math::Time t{};
  auto opened = open_drivers(*r.config, [ticks] { return math::Time{math::Duration{ticks->load()}}; });
  ASSERT_TRUE(opened.drivers);
  auto& a = opened.drivers->actuators().at(0);
  ASSERT_EQ(a.nodes.size(), 2u);
  ASSERT_TRUE(a.task->start(t));
  for (int k = 0; k < 20; ++k, t += std::chrono::milliseconds(20), ticks->store(t.time_since_epoch().count())) {
    a.task->update(t, std::chrono::milliseconds(20));
    opened.drivers->step_simulated_nodes(t);
  }
  EXPECT_TRUE(a.task->status(0).has_value());
  EXPECT_TRUE(a.task->status(1).has_value());
  EXPECT_TRUE(a.task->status(0)->faults & actuator::kDisabled);  // "enable": false
}

}  // namespace
}  // namespace gannet::drivers
