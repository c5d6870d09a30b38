#pragma once
// The thruster protocol on the actuator CAN bus, as defined in docs/actuators.dbc (the source
// of truth; test/drivers/actuator_protocol_test.cpp checks these codecs bit-exact against it).
// CAN 2.0B frames with 11-bit ids, little-endian (Intel) signals, CANopen-style id blocks:
//
//   0x080          EmergencyStop        controller -> all   2 bytes   magic 0xE5, engage bit
//   0x200 + node   ThrusterSetpoint     controller -> node  4 bytes   thrust 0.1 N, enable, counter
//   0x180 + node   ThrusterStatus       node -> controller  8 bytes   rpm, 0.01 A, °C, faults, 0.1 N
//   0x700 + node   Heartbeat            every node, 1 Hz    2 bytes   state, counter
// Nodes: 0 controller, 1 port thruster, 2 starboard thruster.

#include <cstdint>
#include <optional>

#include "gannet/drivers/can_bus.hpp"

namespace gannet::drivers::actuator {

inline constexpr std::uint32_t kEmergencyStopId = 0x080;
inline constexpr std::uint32_t kSetpointBase = 0x200;
inline constexpr std::uint32_t kStatusBase = 0x180;
inline constexpr std::uint32_t kHeartbeatBase = 0x700;
inline constexpr std::uint8_t kEStopMagic = 0xE5;
inline constexpr std::uint8_t kControllerNode = 0;
inline constexpr std::uint8_t kPortNode = 1;
inline constexpr std::uint8_t kStbdNode = 2;

struct Setpoint {
  double thrust_n = 0.0;   ///< saturated to ±3276.7 N and rounded to 0.1 N on the wire
  bool enable = false;
  std::uint8_t counter = 0;
};

enum FaultBits : std::uint8_t {
  kFaultWatchdog = 1u << 0,
  kFaultOvercurrent = 1u << 1,
  kFaultOvertemp = 1u << 2,
  kFaultEStop = 1u << 3,
  kDisabled = 1u << 4,
};

struct Status {
  double speed_rpm = 0.0;        ///< 1 rpm, ±32767
  double current_a = 0.0;        ///< 0.01 A, ±327.67
  double temperature_c = 0.0;    ///< 1 °C, -40..215
  std::uint8_t faults = 0;       ///< FaultBits
  double thrust_n = 0.0;         ///< applied thrust, 0.1 N
};

enum class NodeState : std::uint8_t { Booting = 0, Operational = 1, Stopped = 2, Fault = 3 };

struct Heartbeat {
  NodeState state = NodeState::Booting;
  std::uint8_t counter = 0;
};

struct EmergencyStop {
  bool engage = true;
};

// Encoders: noexcept, no allocation. Decoders return nullopt if the frame is not that message
// (wrong id, extended, remote, short) or, for the e-stop, the magic does not match.
CanFrame encode_setpoint(std::uint8_t node, const Setpoint& s) noexcept;
std::optional<Setpoint> decode_setpoint(const CanFrame& f, std::uint8_t node) noexcept;
CanFrame encode_status(std::uint8_t node, const Status& s) noexcept;
std::optional<Status> decode_status(const CanFrame& f, std::uint8_t node) noexcept;
CanFrame encode_heartbeat(std::uint8_t node, const Heartbeat& h) noexcept;
std::optional<Heartbeat> decode_heartbeat(const CanFrame& f, std::uint8_t node) noexcept;
CanFrame encode_emergency_stop(const EmergencyStop& e) noexcept;
std::optional<EmergencyStop> decode_emergency_stop(const CanFrame& f) noexcept;

}  // namespace gannet::drivers::actuator
