#pragma once
// The Lawicel / slcan ASCII protocol spoken by common USB-CAN adapters (CANUSB, CANable
// slcan firmware, USBtin) and by python-can's and Linux's slcan drivers:
//
//   tIIILDD..\r        standard frame: 3 hex id digits, length digit 0-8, 2 hex digits per byte
//   TIIIIIIIILDD..\r   extended frame: 8 hex id digits
//   rIIIL\r RIIIIIIIIL\r  remote frames
//   Sn\r O\r C\r       bitrate (S0 = 10 kbit/s ... S8 = 1 Mbit/s), open, close
//   \r = OK, \a (BEL) = error; "z\r"/"Z\r" = transmit acknowledged (some adapters)
// A received frame may carry a 4-hex-digit timestamp after the data (adapters with "Z1").

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "gannet/drivers/can_bus.hpp"

namespace gannet::drivers {

inline constexpr std::size_t kSlcanMaxLine = 1 + 8 + 1 + 16 + 4 + 1;  // T + id + len + data + ts + \r

/// Writes the slcan line for `frame` (with the trailing '\r') into `out`; returns its length,
/// or 0 if the frame is invalid. noexcept, no allocation.
std::size_t slcan_encode(const CanFrame& frame, std::span<char, kSlcanMaxLine> out) noexcept;

/// The "Sn" setup command for a bitrate in bit/s, or nullopt if slcan has no code for it.
std::optional<char> slcan_bitrate_code(std::uint32_t bitrate) noexcept;

/// Byte-fed slcan line decoder (the receive side). Lines other than frames and
/// acknowledgements (garbage, the peer's own setup commands) are reported as Other/Garbage
/// and never produce a frame.
class SlcanDecoder {
 public:
  enum class Result : std::uint8_t { Pending, Frame, Ack, Error, Command, Garbage };
  static constexpr std::size_t kMaxLine = 64;

  Result feed(char c) noexcept;
  /// The frame decoded by the last feed() that returned Frame.
  const CanFrame& frame() const noexcept { return frame_; }
  /// Adapter timestamp (ms, modulo 60000) of that frame, if it carried one.
  std::optional<std::uint16_t> adapter_timestamp_ms() const noexcept { return timestamp_; }

 private:
  Result finish() noexcept;
  std::array<char, kMaxLine> line_{};
  std::size_t len_ = 0;
  bool overlong_ = false;
  CanFrame frame_{};
  std::optional<std::uint16_t> timestamp_;
};

/// An slcan bus on an already open file descriptor (a pseudo-terminal in tests, a device opened
/// by the caller); takes ownership of `fd`. Sends the setup sequence ("C", "Sn", "O") first.
std::unique_ptr<CanBus> open_slcan_fd(int fd, std::uint32_t bitrate, DriverIo& io);

}  // namespace gannet::drivers
