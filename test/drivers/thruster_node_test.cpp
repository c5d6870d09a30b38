#include "gannet/drivers/thruster_node.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/drivers/actuator_task.hpp"
#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/drivers/vehicle_definition.hpp"

namespace gannet::drivers {
namespace {

using namespace std::chrono_literals;
using math::Time;

Time at_ms(std::int64_t ms) { return Time{std::chrono::milliseconds(ms)}; }

/// Controller endpoint + one node on a private loopback bus.
struct Rig {
  explicit Rig(const std::string& bus_name, ThrusterNodeConfig cfg = {})
      : controller(open_loopback_bus(bus_name)), node_bus(open_loopback_bus(bus_name)), node(*node_bus, cfg) {}
  void setpoint(double thrust_n, Time t, bool enable = true) {
    CanFrame f = actuator::encode_setpoint(actuator::kPortNode, {thrust_n, enable, 0});
    f.stamp = t;
    ASSERT_TRUE(controller->send(f));
  }
  std::vector<actuator::Status> statuses() {
    std::vector<actuator::Status> out;
    CanFrame f;
    while (controller->receive(f))
      if (auto s = actuator::decode_status(f, actuator::kPortNode)) out.push_back(*s);
    return out;
  }
  std::unique_ptr<CanBus> controller;
  std::unique_ptr<CanBus> node_bus;
  ThrusterNode node;
};

TEST(ThrusterNode, StartsStoppedUntilTheFirstSetpoint) {
  Rig r("node-start");
  r.node.step(at_ms(0));
  EXPECT_EQ(r.node.applied_thrust_n(), 0.0);
  EXPECT_TRUE(r.node.watchdog_tripped());
  const auto st = r.statuses();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_TRUE(st[0].faults & actuator::kFaultWatchdog);
}

TEST(ThrusterNode, ObeysAndSaturatesSetpoints) {
  ThrusterNodeConfig cfg;
  cfg.max_forward_n = 445.0;
  cfg.max_reverse_n = 300.0;
  Rig r("node-obey", cfg);
  r.setpoint(120.0, at_ms(0));
  r.node.step(at_ms(0));
  EXPECT_DOUBLE_EQ(r.node.applied_thrust_n(), 120.0);
  EXPECT_EQ(r.node.state(), actuator::NodeState::Operational);
  r.setpoint(1000.0, at_ms(10));
  r.node.step(at_ms(10));
  EXPECT_DOUBLE_EQ(r.node.applied_thrust_n(), 445.0);
  r.setpoint(-1000.0, at_ms(20));
  r.node.step(at_ms(20));
  EXPECT_DOUBLE_EQ(r.node.applied_thrust_n(), -300.0);
  r.setpoint(50.0, at_ms(30), false);  // disabled
  r.node.step(at_ms(30));
  EXPECT_EQ(r.node.applied_thrust_n(), 0.0);
  EXPECT_TRUE(r.node.faults() & actuator::kDisabled);
}

TEST(ThrusterNode, WatchdogStopsTheThrusterAfter500msWithoutSetpoint) {
  Rig r("node-watchdog");
  r.setpoint(100.0, at_ms(0));
  for (std::int64_t t = 0; t <= 500; t += 10) {
    r.node.step(at_ms(t));
    ASSERT_EQ(r.node.applied_thrust_n(), 100.0) << t << " ms";
  }
  r.node.step(at_ms(501));
  EXPECT_EQ(r.node.applied_thrust_n(), 0.0);
  EXPECT_TRUE(r.node.watchdog_tripped());
  EXPECT_EQ(r.node.state(), actuator::NodeState::Stopped);
  // The status after the trip says so.
  r.statuses();
  r.node.step(at_ms(700));
  const auto st = r.statuses();
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().faults & actuator::kFaultWatchdog);
  EXPECT_EQ(st.back().thrust_n, 0.0);
  // A new setpoint resumes.
  r.setpoint(80.0, at_ms(710));
  r.node.step(at_ms(710));
  EXPECT_DOUBLE_EQ(r.node.applied_thrust_n(), 80.0);
  EXPECT_FALSE(r.node.watchdog_tripped());
}

TEST(ThrusterNode, EmergencyStopLatchesUntilReleased) {
  Rig r("node-estop");
  r.setpoint(100.0, at_ms(0));
  r.node.step(at_ms(0));
  ASSERT_EQ(r.node.applied_thrust_n(), 100.0);
  r.controller->send(actuator::encode_emergency_stop({true}));
  r.setpoint(100.0, at_ms(10));
  r.node.step(at_ms(10));
  EXPECT_EQ(r.node.applied_thrust_n(), 0.0);
  EXPECT_TRUE(r.node.estop_latched());
  r.setpoint(100.0, at_ms(20));
  r.node.step(at_ms(20));
  EXPECT_EQ(r.node.applied_thrust_n(), 0.0);
  r.controller->send(actuator::encode_emergency_stop({false}));
  r.setpoint(100.0, at_ms(30));
  r.node.step(at_ms(30));
  EXPECT_EQ(r.node.applied_thrust_n(), 100.0);
}

TEST(ThrusterNode, ReportsStatusEvery100msAndHeartbeatEverySecond) {
  Rig r("node-rates");
  std::size_t status = 0;
  std::size_t heartbeats = 0;
  for (std::int64_t t = 0; t < 2000; t += 10) {
    r.setpoint(50.0, at_ms(t));
    r.node.step(at_ms(t));
    CanFrame f;
    while (r.controller->receive(f)) {
      status += actuator::decode_status(f, actuator::kPortNode).has_value();
      heartbeats += actuator::decode_heartbeat(f, actuator::kPortNode).has_value();
    }
  }
  EXPECT_EQ(status, 20u);
  EXPECT_EQ(heartbeats, 2u);
}

TEST(ThrusterNode, StatusReportsSpeedFromTheMeasuredThrust) {
  ThrusterNodeConfig cfg;
  cfg.rpm_max = 3000.0;
  cfg.max_forward_n = 445.0;
  Rig r("node-speed", cfg);
  r.setpoint(222.5, at_ms(0));
  r.node.set_measured_thrust(222.5);
  r.node.step(at_ms(0));
  const auto st = r.statuses();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].speed_rpm, 1500.0);  // T = Tmax·rpm/rpm_max (REFERENCE.md §2.1)
  EXPECT_NEAR(st[0].current_a, 222.5 * cfg.amps_per_newton, 0.005);
  EXPECT_NEAR(st[0].thrust_n, 222.5, 0.05);
}

// ------------------------------------------------------------------------- actuator task

struct TaskRig {
  explicit TaskRig(const std::string& name)
      : controller(open_loopback_bus(name)), port_bus(open_loopback_bus(name)), stbd_bus(open_loopback_bus(name)),
        port(*port_bus, {actuator::kPortNode}), stbd(*stbd_bus, cfg_stbd()), task(*controller) {
    EXPECT_TRUE(task.configure({}).empty());
    EXPECT_TRUE(task.start(Time{}));
  }
  static ThrusterNodeConfig cfg_stbd() {
    ThrusterNodeConfig c;
    c.node = actuator::kStbdNode;
    return c;
  }
  std::vector<tasks::TaskEvent> events() {
    std::vector<tasks::TaskEvent> out;
    tasks::TaskEvent e;
    while (task.poll_event(e)) out.push_back(e);
    return out;
  }
  std::unique_ptr<CanBus> controller, port_bus, stbd_bus;
  ThrusterNode port, stbd;
  ActuatorTask task;
};

bool has(const std::vector<tasks::TaskEvent>& ev, tasks::TaskEventKind kind, std::string_view code) {
  for (const auto& e : ev)
    if (e.kind == kind && e.code == code) return true;
  return false;
}

TEST(ActuatorTask, DrivesBothNodesAndStaysHealthy) {
  TaskRig r("task-ok");
  r.task.set_command({Time{}, 100.0, -40.0});
  for (std::int64_t t = 0; t <= 1000; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  EXPECT_EQ(r.port.applied_thrust_n(), 100.0);
  EXPECT_EQ(r.stbd.applied_thrust_n(), -40.0);
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Ok);
  EXPECT_NEAR(r.task.applied().port_n, 100.0, 0.05);
  EXPECT_NEAR(r.task.applied().stbd_n, -40.0, 0.05);
  EXPECT_FALSE(has(r.events(), tasks::TaskEventKind::Fault, "actuator.status_timeout"));
}

TEST(ActuatorTask, RaisesFaultWhenStatusStopsArrivingAndClearsWhenItResumes) {
  TaskRig r("task-timeout");
  std::int64_t t = 0;
  for (; t <= 500; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  r.events();
  // The starboard node dies: its last status went out at 500 ms.
  for (; t <= 800; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    ASSERT_EQ(r.task.health().level, tasks::HealthLevel::Ok) << t;  // ≤ 300 ms since the last status
  }
  for (; t <= 900; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
  }
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Fault);
  EXPECT_EQ(r.task.health().reason, "actuator.status_timeout");
  EXPECT_TRUE(has(r.events(), tasks::TaskEventKind::Fault, "actuator.status_timeout"));
  for (; t <= 1100; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Ok);
  const auto ev = r.events();
  bool cleared = false;
  for (const auto& e : ev) cleared = cleared || e.kind == tasks::TaskEventKind::FaultCleared;
  EXPECT_TRUE(cleared);
}

TEST(ActuatorTask, RaisesFaultWhenNoNodeEverAnswers) {
  auto controller = open_loopback_bus("task-silent");
  ActuatorTask task(*controller);
  ASSERT_TRUE(task.configure({}).empty());
  ASSERT_TRUE(task.start(Time{}));
  task.update(at_ms(300), 20ms);
  EXPECT_EQ(task.health().level, tasks::HealthLevel::Ok);
  task.update(at_ms(320), 20ms);
  EXPECT_EQ(task.health().level, tasks::HealthLevel::Fault);
}

TEST(ActuatorTask, ReportsTheEmergencyStopAsDegraded) {
  TaskRig r("task-estop");
  for (std::int64_t t = 0; t <= 200; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  ASSERT_TRUE(r.task.emergency_stop(true));
  for (std::int64_t t = 220; t <= 500; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  EXPECT_EQ(r.port.applied_thrust_n(), 0.0);
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Degraded);
  EXPECT_EQ(r.task.health().reason, "actuator.estop");
}

// Real nodes keep sending status while the onboard loop idles between missions; the queue
// fills with old frames. The next mission's first updates must not see them as stale status.
TEST(ActuatorTask, AnIdleGapDoesNotFaultOnTheFramesQueuedMeanwhile) {
  TaskRig r("idle-gap");
  const math::Duration dt = 20ms;
  Time t{};
  for (int k = 0; k < 100; ++k, t += dt) {
    r.task.update(t, dt);
    r.port.step(t);
    r.stbd.step(t);
  }
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Ok);
  for (int k = 0; k < 1000; ++k, t += dt) {  // 20 s idle: 400 status frames, more than the queue holds
    r.port.step(t);
    r.stbd.step(t);
  }
  (void)r.events();
  for (int k = 0; k < 100; ++k, t += dt) {
    r.task.update(t, dt);
    r.port.step(t);
    r.stbd.step(t);
    ASSERT_EQ(r.task.health().level, tasks::HealthLevel::Ok) << k << " " << r.task.health().reason;
  }
  for (const auto& e : r.events()) EXPECT_NE(e.kind, tasks::TaskEventKind::Fault) << e.code;
}

// A gap within the timeout is not a restart: a node that stopped sending is still caught.
TEST(ActuatorTask, AShortGapStillCatchesASilentNode) {
  TaskRig r("short-gap");
  const math::Duration dt = 20ms;
  Time t{};
  for (int k = 0; k < 100; ++k, t += dt) {
    r.task.update(t, dt);
    r.port.step(t);
    r.stbd.step(t);
  }
  for (int k = 0; k < 30; ++k, t += dt) {  // 0.6 s: port keeps sending, the updates go on
    r.task.update(t, dt);
    r.port.step(t);
  }
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Fault);
  EXPECT_EQ(r.task.health().reason, "actuator.status_timeout");
}

TEST(ActuatorTask, UpdateAllocatesNothing) {
  TaskRig r("task-alloc");
  r.task.set_command({Time{}, 10.0, 10.0});
  for (std::int64_t t = 0; t <= 200; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  test::AllocationCounter counter;
  for (std::int64_t t = 220; t <= 2000; t += 20) {
    r.task.update(at_ms(t), 20ms);
    r.port.step(at_ms(t));
    r.stbd.step(at_ms(t));
  }
  EXPECT_EQ(counter.count(), 0u);
}

// Controller -> CAN -> thruster nodes -> vehicle model, against the same model driven directly:
// the only difference allowed is the protocol's 0.1 N resolution and one loop period of
// transport delay. Then the controller stops sending and the watchdog must stop the boat.
TEST(ActuatorPath, EndToEndMatchesDirectDriveAndTheWatchdogStopsTheBoat) {
  const VehicleDefinition morvarid = load_builtin_vehicle("morvarid").vehicle.value();
  SimulatedVehicle via_can(morvarid);
  SimulatedVehicle direct(morvarid);
  via_can.reset(Time{}, {});
  direct.reset(Time{}, {});
  TaskRig r("e2e");
  const math::Duration dt = 20ms;
  Time t{};
  for (int k = 0; k < 3000; ++k, t += dt) {  // 60 s at 50 Hz
    const math::ThrusterCommand cmd{t, 60.04, 60.04};
    r.task.set_command(cmd);
    r.task.update(t, dt);
    r.port.step(t);
    r.stbd.step(t);
    r.port.set_measured_thrust(via_can.truth().thruster_state_n.x());
    r.stbd.set_measured_thrust(via_can.truth().thruster_state_n.y());
    via_can.step({t, r.port.applied_thrust_n(), r.stbd.applied_thrust_n()}, dt);
    direct.step(cmd, dt);
  }
  EXPECT_NEAR(via_can.truth().nu_water.x(), direct.truth().nu_water.x(), 2e-3);
  EXPECT_NEAR(via_can.truth().nu_water.x(), 1.185, 0.01);  // REFERENCE.md §2.1: 2 × 60 N ≈ 1.18 m/s
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Ok);

  // The controller dies: no more setpoints. Within 500 ms the nodes stop the thrusters.
  const Time dead = t;
  for (int k = 0; k < 1500; ++k, t += dt) {
    r.port.step(t);
    r.stbd.step(t);
    if (t - dead > 520ms) {
      ASSERT_EQ(r.port.applied_thrust_n(), 0.0) << math::to_seconds(t - dead);
      ASSERT_EQ(r.stbd.applied_thrust_n(), 0.0);
    }
    via_can.step({t, r.port.applied_thrust_n(), r.stbd.applied_thrust_n()}, dt);
  }
  EXPECT_LT(via_can.truth().nu_water.x(), 0.1);  // 30 s later the boat has nearly stopped
}

}  // namespace
}  // namespace gannet::drivers
