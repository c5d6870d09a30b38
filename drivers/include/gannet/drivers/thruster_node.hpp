#pragma once
// A simulated thruster microcontroller on the actuator CAN bus (docs/actuators.dbc): what
// `gannet sim` puts on the other end of the bus when the vehicle config asks for CAN
// actuators, so that controller -> CAN -> node -> vehicle model runs end to end.
//
// Behaviour: obeys enabled setpoints (saturated to the thruster's limits); stops the thruster
// (applied thrust 0, fault bit Watchdog, state Stopped) if no setpoint arrives for
// `watchdog` (500 ms); latches at zero on an emergency stop until it is released; reports
// status every `status_period` and a heartbeat every `heartbeat_period`.

#include <cstdint>

#include "gannet/drivers/actuator_protocol.hpp"
#include "gannet/drivers/can_bus.hpp"
#include "gannet/math/time.hpp"

namespace gannet::drivers {

struct ThrusterNodeConfig {
  std::uint8_t node = actuator::kPortNode;
  double max_forward_n = 445.0;     ///< REFERENCE.md §2.1: ±445 N (100 lbf)
  double max_reverse_n = 445.0;
  double rpm_max = 3000.0;          ///< T = Tmax·rpm/rpm_max (REFERENCE.md §2.1) *(choice of rpm_max)*
  double amps_per_newton = 0.09;    ///< ≈ 40 A at 445 N on 24 V *(choice)*
  math::Duration watchdog = std::chrono::milliseconds(500);
  math::Duration status_period = std::chrono::milliseconds(100);
  math::Duration heartbeat_period = std::chrono::seconds(1);
};

/// One simulated node. step() is driven by its owner's thread (the simulator loop): noexcept,
/// allocation-free.
class ThrusterNode {
 public:
  ThrusterNode(CanBus& bus, const ThrusterNodeConfig& config) noexcept;

  /// Processes received frames, runs the watchdog and sends the periodic frames due at `now`.
  void step(math::Time now) noexcept;
  /// The measured thrust of the motor (the model's thruster state), reported in status as
  /// speed and current; by default the applied demand.
  void set_measured_thrust(double thrust_n) noexcept { measured_n_ = thrust_n; measured_set_ = true; }

  /// The thrust the node is demanding from its motor now (0 when stopped).
  double applied_thrust_n() const noexcept { return applied_n_; }
  actuator::NodeState state() const noexcept;
  std::uint8_t faults() const noexcept;
  bool watchdog_tripped() const noexcept { return watchdog_tripped_; }
  bool estop_latched() const noexcept { return estop_; }
  std::uint64_t setpoints_received() const noexcept { return setpoints_; }

 private:
  CanBus& bus_;
  ThrusterNodeConfig config_;
  bool have_setpoint_ = false;
  math::Time last_setpoint_{};
  actuator::Setpoint setpoint_{};
  bool watchdog_tripped_ = true;  // no setpoint yet: stopped
  bool estop_ = false;
  double applied_n_ = 0.0;
  double measured_n_ = 0.0;
  bool measured_set_ = false;
  double temperature_c_ = 25.0;
  math::Time last_step_{};
  bool started_ = false;
  math::Time next_status_{};
  math::Time next_heartbeat_{};
  std::uint8_t heartbeat_counter_ = 0;
  std::uint64_t setpoints_ = 0;
};

}  // namespace gannet::drivers
