#pragma once
// The actuator driver as a system task (REFERENCE.md §1): sends the controller's
// ThrusterCommand to the two thruster nodes over the actuator CAN bus every period, and
// watches their status, heartbeats and the bus itself.
//
// Health and events (tasks/system_task.hpp):
//   Fault "actuator.status_timeout"  a node's status has not arrived for status_timeout_s
//                                    (also if none arrived within status_timeout_s of start)
//   Fault "actuator.node_fault"      a node reports overcurrent or overtemperature
//   Fault "can.bus_off"              the bus controller went bus-off / the bus is down
//   Degraded "actuator.estop"        the nodes report the emergency stop latched
//   Degraded "can.error_passive"     the bus is error-passive or error-warning
//   FaultCleared / Recovered when the condition is gone.
// An update after a gap longer than status_timeout_s (the loop idled) discards the frames
// queued meanwhile and watches afresh, with the start's grace.

#include <array>
#include <optional>

#include "gannet/drivers/actuator_protocol.hpp"
#include "gannet/drivers/can_bus.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::drivers {

/// System task "actuator.thrusters". The bus must outlive the task. set_command() and
/// emergency_stop() are called by the loop between updates; all members run on the loop
/// thread, noexcept and allocation-free except configure().
class ActuatorTask final : public tasks::SystemTask {
 public:
  explicit ActuatorTask(CanBus& bus) noexcept : bus_(bus) {}

  std::string_view name() const noexcept override { return "actuator.thrusters"; }
  const tasks::ParamSchema& schema() const noexcept override { return static_schema(); }
  static const tasks::ParamSchema& static_schema();
  tasks::TaskTiming timing() const noexcept override;

  /// The demand to send from the next update on (newtons, positive ahead).
  void set_command(const math::ThrusterCommand& c) noexcept { command_ = c; }
  /// Sends the emergency stop (engage) or its release now.
  bool emergency_stop(bool engage) noexcept;

  /// Latest status of a node (0 port, 1 starboard) and when it arrived; nullopt if none yet.
  const std::optional<actuator::Status>& status(std::size_t i) const noexcept { return status_[i]; }
  math::Time status_time(std::size_t i) const noexcept { return status_time_[i]; }
  /// The applied thrust reported by the nodes (0 for a node without status).
  math::ThrusterCommand applied() const noexcept;
  std::uint64_t setpoints_sent() const noexcept { return sent_; }

 private:
  void do_configure(const tasks::ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;

  CanBus& bus_;
  math::ThrusterCommand command_{};
  math::Duration period_ = std::chrono::milliseconds(50);
  math::Duration status_timeout_ = std::chrono::milliseconds(300);
  math::Duration heartbeat_period_ = std::chrono::seconds(1);
  bool enable_ = true;
  std::array<std::optional<actuator::Status>, 2> status_{};
  std::array<math::Time, 2> status_time_{};
  math::Time started_{};
  math::Time last_update_{};
  bool updated_ = false;
  math::Time next_heartbeat_{};
  CanBusState bus_state_ = CanBusState::Active;
  std::uint8_t counter_ = 0;
  std::uint8_t heartbeat_counter_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace gannet::drivers
