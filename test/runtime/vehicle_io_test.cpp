// The runtime with real drivers in the loop (runtime::VehicleIo over drivers::DriverSet): the
// thruster commands travel over a CAN bus (loopback, docs/actuators.dbc frames) to simulated
// thruster nodes whose reported thrust moves the simulated vehicle; and when no node answers,
// the actuator task's fault becomes the net's `actuators.fault` and the mission runs on_abort.
// Real time (scaled): the CAN driver's timeouts are on the wall clock.
#include <gtest/gtest.h>

#include <filesystem>

#include "gannet/drivers/driver_set.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/runtime/vehicle.hpp"
#include "gannet/runtime/vehicle_io.hpp"
#include "gannet/storage/database.hpp"

namespace gannet::runtime {
namespace {

namespace fs = std::filesystem;

constexpr const char* kPlan = R"({
  "gannet_plan": 1,
  "name": "short-leg",
  "vehicle": "delfim",
  "steps": [{"id": "leg", "do": "goto", "to": {"n": 60, "e": 0}, "speed_mps": 1.5, "timeout_s": 300}],
  "on_abort": [{"id": "stop", "do": "wait", "duration_s": 2}]
})";

std::string config(const std::string& bus, bool nodes) {
  return std::string(R"({"format": "gannet-vehicle-config-1",
    "origin": {"lat_deg": 38.7433, "lon_deg": -9.155, "height_m": 0},
    "drivers": [{"name": "thrusters", "kind": "can_actuators", "uri": "loopback://)") +
         bus + R"(", "simulated_nodes": )" + (nodes ? "true" : "false") +
         R"(, "params": {"period_s": 0.02, "status_timeout_s": 0.3}}]})";
}

struct Fixture {
  fs::path db;
  explicit Fixture(const std::string& tag) : db(fs::temp_directory_path() / (tag + std::to_string(::getpid()) + ".db")) { clean(); }
  ~Fixture() { clean(); }
  void clean() const {
    std::error_code ec;
    for (const char* s : {"", "-wal", "-shm"}) fs::remove(db.string() + s, ec);
  }
};

VehicleOptions with_drivers(const std::string& cfg, const std::string& db) {
  const auto parsed = drivers::parse_driver_config(cfg, "test-config.json");
  EXPECT_TRUE(parsed.config.has_value());
  auto opened = drivers::open_drivers(*parsed.config);
  EXPECT_NE(opened.drivers, nullptr);
  VehicleOptions o;
  o.vehicle = *drivers::resolve_vehicle("delfim").vehicle;
  o.db_path = db;
  o.speedup = 10;  // a 60 m leg in a few seconds of wall time
  o.sim.io = make_driver_io(std::move(opened.drivers));
  return o;
}

TEST(VehicleIo, ThrustersOverCanMoveTheSimulatedVehicleToTheGoal) {
  Fixture f("vio_can");
  Vehicle v(with_drivers(config("vio-can", true), f.db.string()));
  const auto up = v.upload_plan(kPlan, "short.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(120);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "completed");
  EXPECT_GT(rep->track_length_m, 50.0);  // it really moved: the nodes' thrust drove the model
  const auto st = v.status();
  bool driver_listed = false;
  for (const auto& t : st.tasks)
    if (t.name == "driver.thrusters") {
      driver_listed = true;
      EXPECT_EQ(t.faults, 0u) << t.reason;
    }
  EXPECT_TRUE(driver_listed);
  EXPECT_TRUE(st.simulated);  // navigation still simulated
}

TEST(VehicleIo, SilentThrusterNodesFaultTheActuatorsAndTheMissionAborts) {
  Fixture f("vio_nonodes");
  Vehicle v(with_drivers(config("vio-silent", false), f.db.string()));
  const auto up = v.upload_plan(kPlan, "short.json");
  ASSERT_TRUE(up.accepted());
  ASSERT_TRUE(v.start(up.plan_id).ok());
  const auto rep = v.wait(120);
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->outcome, "aborted");
  auto d = storage::Database::open(f.db.string());
  bool fault_event = false, supervisor_fired = false, on_abort_ran = false;
  for (const auto& e : d.events_after(1, 0, 10000)) {
    fault_event |= e.kind == "event" && e.name == "actuators.fault";
    supervisor_fired |= e.kind == "fired" && e.name == "supervisor.actuators.fault";
    on_abort_ran |= e.kind == "fired" && e.step == "stop";
  }
  EXPECT_TRUE(fault_event);
  EXPECT_TRUE(supervisor_fired);
  EXPECT_TRUE(on_abort_ran);
}

}  // namespace
}  // namespace gannet::runtime
