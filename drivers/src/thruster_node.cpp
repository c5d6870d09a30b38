#include "gannet/drivers/thruster_node.hpp"

#include <algorithm>
#include <cmath>

namespace gannet::drivers {

ThrusterNode::ThrusterNode(CanBus& bus, const ThrusterNodeConfig& config) noexcept
    : bus_(bus), config_(config) {}

actuator::NodeState ThrusterNode::state() const noexcept {
  if (!started_) return actuator::NodeState::Booting;
  if (watchdog_tripped_ || estop_ || !setpoint_.enable) return actuator::NodeState::Stopped;
  return actuator::NodeState::Operational;
}

std::uint8_t ThrusterNode::faults() const noexcept {
  std::uint8_t f = 0;
  if (watchdog_tripped_) f |= actuator::kFaultWatchdog;
  if (estop_) f |= actuator::kFaultEStop;
  if (!setpoint_.enable) f |= actuator::kDisabled;
  return f;
}

void ThrusterNode::step(math::Time now) noexcept {
  if (!started_) {
    started_ = true;
    last_step_ = now;
    next_status_ = now;
    next_heartbeat_ = now;
  }
  CanFrame f;
  while (bus_.receive(f)) {
    if (const auto e = actuator::decode_emergency_stop(f)) {
      estop_ = e->engage;
    } else if (const auto s = actuator::decode_setpoint(f, config_.node)) {
      setpoint_ = *s;
      have_setpoint_ = true;
      // The frame's stamp is when it reached the bus; a frame without one counts as now.
      last_setpoint_ = f.stamp == math::Time{} ? now : std::min(f.stamp, now);
      ++setpoints_;
    }
  }
  watchdog_tripped_ = !have_setpoint_ || now - last_setpoint_ > config_.watchdog;
  const double demand = std::clamp(setpoint_.thrust_n, -config_.max_reverse_n, config_.max_forward_n);
  applied_n_ = (watchdog_tripped_ || estop_ || !setpoint_.enable) ? 0.0 : demand;

  const double dt = math::to_seconds(now - last_step_);
  last_step_ = now;
  const double motor_n = measured_set_ ? measured_n_ : applied_n_;
  const double current = std::abs(motor_n) * config_.amps_per_newton;
  // Winding temperature: first order towards 25 °C + 0.02 °C/A², 300 s time constant (choice).
  const double target = 25.0 + 0.02 * current * current;
  if (dt > 0.0) temperature_c_ += (target - temperature_c_) * std::min(1.0, dt / 300.0);

  if (now >= next_status_) {
    const double tmax = motor_n >= 0.0 ? config_.max_forward_n : config_.max_reverse_n;
    actuator::Status st;
    st.speed_rpm = tmax > 0.0 ? config_.rpm_max * motor_n / tmax : 0.0;
    st.current_a = current;
    st.temperature_c = temperature_c_;
    st.faults = faults();
    st.thrust_n = applied_n_;
    CanFrame out = actuator::encode_status(config_.node, st);
    out.stamp = now;
    (void)bus_.send(out);
    next_status_ += config_.status_period;
    if (next_status_ <= now) next_status_ = now + config_.status_period;
  }
  if (now >= next_heartbeat_) {
    CanFrame out = actuator::encode_heartbeat(config_.node, {state(), heartbeat_counter_++});
    out.stamp = now;
    (void)bus_.send(out);
    next_heartbeat_ += config_.heartbeat_period;
    if (next_heartbeat_ <= now) next_heartbeat_ = now + config_.heartbeat_period;
  }
}

}  // namespace gannet::drivers
