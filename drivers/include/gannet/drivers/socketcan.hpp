#pragma once
// Linux SocketCAN (raw AF_CAN sockets), with the kernel structures kept out of this header:
// the packing below works on the 16-byte `struct can_frame` image, and filters on
// `struct can_filter` pairs, so they can be unit-tested on kernels without AF_CAN.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "gannet/drivers/can_bus.hpp"

namespace gannet::drivers {

inline constexpr std::size_t kSocketCanFrameSize = 16;  // sizeof(struct can_frame)

/// Packs `frame` into a `struct can_frame` image (id with CAN_EFF_FLAG / CAN_RTR_FLAG).
void socketcan_pack(const CanFrame& frame, std::span<std::uint8_t, kSocketCanFrameSize> out) noexcept;

/// What an incoming `struct can_frame` image is.
enum class SocketCanKind : std::uint8_t { Data, Error, Invalid };

/// Unpacks a `struct can_frame` image. For error frames (CAN_ERR_FLAG), `error_class` gets the
/// CAN_ERR_* class bits and `state` the controller state they imply (bus-off, passive, warning);
/// `frame` is then untouched.
SocketCanKind socketcan_unpack(std::span<const std::uint8_t, kSocketCanFrameSize> in, CanFrame& frame,
                               std::uint32_t& error_class, CanBusState& state) noexcept;

/// The (can_id, can_mask) pairs for CAN_RAW_FILTER that implement `filters` exactly
/// (extended flag matched through CAN_EFF_FLAG in the mask, remote frames accepted).
std::vector<std::array<std::uint32_t, 2>> socketcan_filters(std::span<const CanFilter> filters);

/// The CAN_RAW_ERR_FILTER mask used: bus-off, controller problems, restarts, protocol errors.
std::uint32_t socketcan_error_mask() noexcept;

}  // namespace gannet::drivers
