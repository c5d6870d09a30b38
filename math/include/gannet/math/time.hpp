#pragma once
// Mission time. Clocks are injected (ARCHITECTURE.md, "Clock"): the loop owns the clock and
// passes `now` down, so simulation never sleeps and runs as fast as the CPU allows.

#include <chrono>
#include <cstdint>

namespace gannet::math {

/// Monotonic mission clock: nanoseconds since the epoch chosen by the loop that owns it
/// (the start of a run). It deliberately has no `now()`; time comes from the injected clock.
struct MissionClock {
  using rep = std::int64_t;
  using period = std::nano;
  using duration = std::chrono::duration<rep, period>;
  using time_point = std::chrono::time_point<MissionClock>;
  static constexpr bool is_steady = true;
};

using Duration = MissionClock::duration;
using Time = MissionClock::time_point;

/// Duration in seconds as a double (for the maths).
constexpr double to_seconds(Duration d) noexcept {
  return std::chrono::duration<double>(d).count();
}

/// Seconds to a Duration, rounded to the nearest nanosecond.
constexpr Duration from_seconds(double s) noexcept {
  return std::chrono::round<Duration>(std::chrono::duration<double>(s));
}

/// Mission time `s` seconds after the epoch.
constexpr Time time_at(double s) noexcept { return Time{from_seconds(s)}; }

/// Seconds since the epoch.
constexpr double seconds_since_epoch(Time t) noexcept { return to_seconds(t.time_since_epoch()); }

}  // namespace gannet::math
