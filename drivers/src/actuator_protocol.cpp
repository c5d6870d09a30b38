#include "gannet/drivers/actuator_protocol.hpp"

#include <algorithm>
#include <cmath>

namespace gannet::drivers::actuator {
namespace {

// Physical value -> raw integer with the DBC's factor, rounded and saturated to the field.
std::int32_t to_raw(double value, double factor, double offset, std::int32_t lo, std::int32_t hi) noexcept {
  if (!std::isfinite(value)) return 0;
  const double raw = std::round((value - offset) / factor);
  return static_cast<std::int32_t>(std::clamp(raw, static_cast<double>(lo), static_cast<double>(hi)));
}

void put_u16(CanFrame& f, std::size_t byte, std::uint16_t v) noexcept {
  f.data[byte] = static_cast<std::uint8_t>(v & 0xFF);
  f.data[byte + 1] = static_cast<std::uint8_t>(v >> 8);
}
std::int16_t get_i16(const CanFrame& f, std::size_t byte) noexcept {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(f.data[byte] | (f.data[byte + 1] << 8)));
}
void put_i16(CanFrame& f, std::size_t byte, std::int32_t v) noexcept {
  put_u16(f, byte, static_cast<std::uint16_t>(static_cast<std::int16_t>(v)));
}

bool is(const CanFrame& f, std::uint32_t id, std::uint8_t min_dlc) noexcept {
  return f.id == id && !f.extended && !f.remote && f.dlc >= min_dlc;
}

}  // namespace

CanFrame encode_setpoint(std::uint8_t node, const Setpoint& s) noexcept {
  CanFrame f;
  f.id = kSetpointBase + node;
  f.dlc = 4;
  put_i16(f, 0, to_raw(s.thrust_n, 0.1, 0.0, -32768, 32767));
  f.data[2] = s.enable ? 1 : 0;
  f.data[3] = s.counter;
  return f;
}

std::optional<Setpoint> decode_setpoint(const CanFrame& f, std::uint8_t node) noexcept {
  if (!is(f, kSetpointBase + node, 4)) return std::nullopt;
  return Setpoint{get_i16(f, 0) * 0.1, (f.data[2] & 1) != 0, f.data[3]};
}

CanFrame encode_status(std::uint8_t node, const Status& s) noexcept {
  CanFrame f;
  f.id = kStatusBase + node;
  f.dlc = 8;
  put_i16(f, 0, to_raw(s.speed_rpm, 1.0, 0.0, -32768, 32767));
  put_i16(f, 2, to_raw(s.current_a, 0.01, 0.0, -32768, 32767));
  f.data[4] = static_cast<std::uint8_t>(to_raw(s.temperature_c, 1.0, -40.0, 0, 255));
  f.data[5] = static_cast<std::uint8_t>(s.faults & 0x1F);
  put_i16(f, 6, to_raw(s.thrust_n, 0.1, 0.0, -32768, 32767));
  return f;
}

std::optional<Status> decode_status(const CanFrame& f, std::uint8_t node) noexcept {
  if (!is(f, kStatusBase + node, 8)) return std::nullopt;
  Status s;
  s.speed_rpm = get_i16(f, 0);
  s.current_a = get_i16(f, 2) * 0.01;
  s.temperature_c = f.data[4] - 40.0;
  s.faults = static_cast<std::uint8_t>(f.data[5] & 0x1F);
  s.thrust_n = get_i16(f, 6) * 0.1;
  return s;
}

CanFrame encode_heartbeat(std::uint8_t node, const Heartbeat& h) noexcept {
  CanFrame f;
  f.id = kHeartbeatBase + node;
  f.dlc = 2;
  f.data[0] = static_cast<std::uint8_t>(h.state);
  f.data[1] = h.counter;
  return f;
}

std::optional<Heartbeat> decode_heartbeat(const CanFrame& f, std::uint8_t node) noexcept {
  if (!is(f, kHeartbeatBase + node, 2) || f.data[0] > 3) return std::nullopt;
  return Heartbeat{static_cast<NodeState>(f.data[0]), f.data[1]};
}

CanFrame encode_emergency_stop(const EmergencyStop& e) noexcept {
  CanFrame f;
  f.id = kEmergencyStopId;
  f.dlc = 2;
  f.data[0] = kEStopMagic;
  f.data[1] = e.engage ? 1 : 0;
  return f;
}

std::optional<EmergencyStop> decode_emergency_stop(const CanFrame& f) noexcept {
  if (!is(f, kEmergencyStopId, 2) || f.data[0] != kEStopMagic) return std::nullopt;
  return EmergencyStop{(f.data[1] & 1) != 0};
}

}  // namespace gannet::drivers::actuator
