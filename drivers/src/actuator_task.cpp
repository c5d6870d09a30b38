#include "gannet/drivers/actuator_task.hpp"

#include <algorithm>

namespace gannet::drivers {

using tasks::HealthLevel;
using tasks::ParamType;

const tasks::ParamSchema& ActuatorTask::static_schema() {
  static const tasks::ParamSchema schema{
      {"period_s", ParamType::Real, "s", 0.05, 0.005, 0.25,
       "setpoint period; well inside the nodes' 500 ms watchdog"},
      {"status_timeout_s", ParamType::Real, "s", 0.3, 0.05, 5.0,
       "fault when a node's status (sent every 100 ms) is older than this"},
      {"enable", ParamType::Boolean, "1", true, std::nullopt, std::nullopt,
       "send setpoints with the enable bit set"},
  };
  return schema;
}

tasks::TaskTiming ActuatorTask::timing() const noexcept {
  return {period_, std::chrono::microseconds(50)};
}

void ActuatorTask::do_configure(const tasks::ParamSet& p) {
  period_ = math::from_seconds(tasks::param_real(p, "period_s", 0.05));
  status_timeout_ = math::from_seconds(tasks::param_real(p, "status_timeout_s", 0.3));
  enable_ = tasks::param_bool(p, "enable", true);
}

void ActuatorTask::do_start(math::Time now) noexcept {
  status_ = {};
  status_time_ = {};
  started_ = now;
  updated_ = false;
  next_heartbeat_ = now;
  bus_state_ = CanBusState::Active;
  set_health(HealthLevel::Ok, "", now);
}

bool ActuatorTask::emergency_stop(bool engage) noexcept {
  return bus_.send(actuator::encode_emergency_stop({engage}));
}

math::ThrusterCommand ActuatorTask::applied() const noexcept {
  math::ThrusterCommand c;
  c.stamp = std::max(status_time_[0], status_time_[1]);
  c.port_n = status_[0] ? status_[0]->thrust_n : 0.0;
  c.stbd_n = status_[1] ? status_[1]->thrust_n : 0.0;
  return c;
}

void ActuatorTask::do_update(math::Time now, math::Duration /*dt*/) noexcept {
  // Not updated for longer than the status timeout (the onboard loop idles between missions,
  // while real nodes keep sending): the receive queue holds only old frames (a full queue keeps
  // the oldest). Drop them and watch afresh from now, with the same grace as at start.
  if (updated_ && now - last_update_ > status_timeout_) {
    CanFrame stale;
    while (bus_.receive(stale)) {
    }
    status_ = {};
    status_time_ = {};
    started_ = now;
  }
  updated_ = true;
  last_update_ = now;
  CanEvent e;
  while (bus_.poll_event(e))
    if (e.kind == CanEventKind::StateChanged || e.kind == CanEventKind::ErrorFrame ||
        e.kind == CanEventKind::Closed || e.kind == CanEventKind::Opened)
      bus_state_ = e.state;

  CanFrame f;
  while (bus_.receive(f)) {
    for (std::size_t i = 0; i < 2; ++i) {
      const auto node = static_cast<std::uint8_t>(actuator::kPortNode + i);
      if (const auto s = actuator::decode_status(f, node)) {
        status_[i] = s;
        status_time_[i] = f.stamp == math::Time{} ? now : std::min(f.stamp, now);
      }
    }
  }

  for (std::size_t i = 0; i < 2; ++i) {
    const auto node = static_cast<std::uint8_t>(actuator::kPortNode + i);
    actuator::Setpoint sp;
    sp.thrust_n = i == 0 ? command_.port_n : command_.stbd_n;
    sp.enable = enable_;
    sp.counter = counter_;
    CanFrame out = actuator::encode_setpoint(node, sp);
    out.stamp = now;
    if (bus_.send(out)) ++sent_;
  }
  ++counter_;
  if (now >= next_heartbeat_) {
    CanFrame hb = actuator::encode_heartbeat(actuator::kControllerNode,
                                             {actuator::NodeState::Operational, heartbeat_counter_++});
    hb.stamp = now;
    (void)bus_.send(hb);
    next_heartbeat_ = now + heartbeat_period_;
  }

  // Health, most severe first.
  bool stale = false;
  bool node_fault = false;
  bool estop = false;
  for (std::size_t i = 0; i < 2; ++i) {
    const math::Time last = status_[i] ? status_time_[i] : started_;
    stale = stale || now - last > status_timeout_;
    if (status_[i]) {
      node_fault = node_fault || (status_[i]->faults & (actuator::kFaultOvercurrent | actuator::kFaultOvertemp));
      estop = estop || (status_[i]->faults & actuator::kFaultEStop);
    }
  }
  if (bus_state_ == CanBusState::BusOff || bus_state_ == CanBusState::Down) {
    set_health(HealthLevel::Fault, "can.bus_off", now);
  } else if (stale) {
    set_health(HealthLevel::Fault, "actuator.status_timeout", now);
  } else if (node_fault) {
    set_health(HealthLevel::Fault, "actuator.node_fault", now);
  } else if (estop) {
    set_health(HealthLevel::Degraded, "actuator.estop", now);
  } else if (bus_state_ == CanBusState::ErrorPassive || bus_state_ == CanBusState::ErrorWarning) {
    set_health(HealthLevel::Degraded, "can.error_passive", now);
  } else {
    set_health(HealthLevel::Ok, "", now);
  }
}

}  // namespace gannet::drivers
