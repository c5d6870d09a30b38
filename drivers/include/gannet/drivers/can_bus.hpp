#pragma once
// CAN 2.0B buses (REFERENCE.md §1: DELFIM's microcontrollers talk CAN 2.0B) behind one
// interface, with the backend chosen by URI in the vehicle config:
//
//   socketcan://can0                        Linux SocketCAN raw socket (kernel timestamps)
//   slcan:///dev/ttyACM0?bitrate=500000     Lawicel ASCII protocol over a serial device
//   loopback://name                         in-process bus (unit tests, the simulator)
//
// Threading: one thread (the control loop, or the simulated node's owner) calls send() and
// receive() on a given CanBus object; the backends do their device I/O on the DriverIo thread
// and hand frames over through lock-free queues. send()/receive()/poll_event() are noexcept,
// never block and do not allocate. <linux/can.h> stays inside drivers/src.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "gannet/math/time.hpp"

namespace gannet::drivers {

class DriverIo;

/// One CAN 2.0 frame. `id` is 11-bit unless `extended` (29-bit). `stamp` is the reception
/// time on the mission clock (the kernel's timestamp for SocketCAN), unset for frames to send.
struct CanFrame {
  std::uint32_t id = 0;
  bool extended = false;
  bool remote = false;
  std::uint8_t dlc = 0;  ///< 0..8
  std::array<std::uint8_t, 8> data{};
  math::Time stamp{};

  /// Equal id, flags, length and payload bytes (the stamp is not compared).
  friend bool operator==(const CanFrame& a, const CanFrame& b) noexcept {
    if (a.id != b.id || a.extended != b.extended || a.remote != b.remote || a.dlc != b.dlc)
      return false;
    for (std::size_t i = 0; i < a.dlc && i < 8; ++i)
      if (a.data[i] != b.data[i]) return false;
    return true;
  }
  /// True if id, dlc fit their fields.
  bool valid() const noexcept { return dlc <= 8 && id <= (extended ? 0x1FFFFFFFu : 0x7FFu); }
};

/// Receive filter (SocketCAN semantics): a frame passes if (frame.id & mask) == (id & mask)
/// and its extended flag equals `extended`. No filters = receive everything.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
  bool matches(const CanFrame& f) const noexcept {
    return f.extended == extended && (f.id & mask) == (id & mask);
  }
};

/// Bus state as far as the backend can tell.
enum class CanBusState : std::uint8_t {
  Down,          ///< not open (connecting, or waiting to reconnect after an error)
  Active,        ///< open, error-active
  ErrorWarning,  ///< controller error counters above 96
  ErrorPassive,  ///< above 127: the node no longer sends active error flags
  BusOff,        ///< the controller left the bus (TEC > 255); frames cannot be sent
};
std::string_view can_bus_state_name(CanBusState s) noexcept;

/// Health events for the supervisor and the actuator task.
enum class CanEventKind : std::uint8_t { Opened, Closed, ErrorFrame, StateChanged, RxOverrun };
struct CanEvent {
  CanEventKind kind = CanEventKind::Opened;
  CanBusState state = CanBusState::Down;
  std::uint32_t error_class = 0;  ///< SocketCAN CAN_ERR_* class bits of an error frame
  math::Time time{};
};

/// Counters and state, readable from any thread (a snapshot).
struct CanBusStatus {
  CanBusState state = CanBusState::Down;
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_frames = 0;
  std::uint64_t rx_dropped = 0;    ///< RX queue full or filtered out
  std::uint64_t tx_dropped = 0;    ///< TX queue full or bus not open
  std::uint64_t error_frames = 0;
  std::uint64_t garbage = 0;       ///< slcan: lines that are not frames or acknowledgements
  std::uint64_t reconnects = 0;
  std::string last_error;          ///< empty if none
};

/// A CAN bus endpoint (non-virtual interface over the backends' private hooks, DUNE
/// IO::Handle style).
class CanBus {
 public:
  static constexpr std::size_t kQueueSize = 256;

  virtual ~CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  /// Queues `frame` for transmission. False (frame dropped, counted) if it is invalid, the
  /// TX queue is full or the bus is not open.
  bool send(const CanFrame& frame) noexcept { return frame.valid() && do_send(frame); }
  /// Takes the oldest received frame that passed the filters; false if none.
  bool receive(CanFrame& out) noexcept { return do_receive(out); }
  /// Takes the oldest health event; false if none.
  bool poll_event(CanEvent& out) noexcept { return do_poll_event(out); }
  /// Replaces the receive filters (may allocate; call at configuration time).
  void set_filters(std::span<const CanFilter> filters) { do_set_filters(filters); }
  CanBusStatus status() const { return do_status(); }
  const std::string& uri() const noexcept { return uri_; }

 protected:
  explicit CanBus(std::string uri) : uri_(std::move(uri)) {}

 private:
  virtual bool do_send(const CanFrame& frame) noexcept = 0;
  virtual bool do_receive(CanFrame& out) noexcept = 0;
  virtual bool do_poll_event(CanEvent& out) noexcept = 0;
  virtual void do_set_filters(std::span<const CanFilter> filters) = 0;
  virtual CanBusStatus do_status() const = 0;

  std::string uri_;
};

/// Opens a bus by URI (see the top of this file). `io` runs the device I/O (unused by
/// loopback). Devices that fail to open are retried with back-off; the bus reports Down
/// meanwhile. A malformed URI or unknown scheme is an error (`ec` set, nullptr returned).
std::unique_ptr<CanBus> open_can_bus(std::string_view uri, DriverIo& io, std::error_code& ec);

/// An endpoint on the in-process bus `name` (created on first use): every frame sent by one
/// endpoint is received by all the others on that bus (not by itself), stamped with `clock`.
std::unique_ptr<CanBus> open_loopback_bus(std::string_view name, DriverIo* io = nullptr);

}  // namespace gannet::drivers
