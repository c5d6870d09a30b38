#pragma once
// The drivers' I/O thread: one Boost.Asio io_context run on its own thread, shared by every
// real driver of a vehicle, so that device I/O never runs on (or blocks) the control loop.
// Asio stays out of this header; drivers reach the context through drivers/src.

#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>

#include "gannet/math/time.hpp"

namespace gannet::drivers {

/// Owner of the drivers' io_context and thread. Construct, create the drivers on it, then
/// start(); stop() (or destruction) stops the thread after the drivers' handlers return.
/// `clock` gives mission time (math/time.hpp) and is called from the I/O thread to stamp
/// samples and frames on arrival; by default, steady time since construction.
class DriverIo {
 public:
  using Clock = std::function<math::Time()>;
  DriverIo();
  explicit DriverIo(Clock clock);
  ~DriverIo();
  DriverIo(const DriverIo&) = delete;
  DriverIo& operator=(const DriverIo&) = delete;

  void start();
  void stop() noexcept;
  bool running() const noexcept;
  math::Time now() const { return clock_(); }

  struct Impl;
  Impl& impl() noexcept { return *impl_; }

 private:
  Clock clock_;
  std::unique_ptr<Impl> impl_;
};

/// Reconnection back-off: 0.25 s doubling to 8 s, reset after a successful connection
/// (DUNE's RestartNeeded with a delay).
struct Backoff {
  std::chrono::milliseconds initial{250};
  std::chrono::milliseconds max{8000};
  std::chrono::milliseconds current{250};
  std::chrono::milliseconds next() noexcept {
    const auto d = current;
    current = std::min(max, current * 2);
    return d;
  }
  void reset() noexcept { current = initial; }
};

}  // namespace gannet::drivers
