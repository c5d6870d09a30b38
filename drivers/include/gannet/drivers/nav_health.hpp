#pragma once
// Health of a navigation-sensor driver judged from its counters (NavSensorCounters), as the
// control loop's navigation supervisor needs it: is it stale (no sample for longer than its
// own rhythm allows), does it stream garbage (bytes that never form a sentence), do its
// sentences fail their checksums too often over a sliding window?

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "gannet/drivers/nav_sensor.hpp"
#include "gannet/math/time.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::drivers {

/// Thresholds of NavHealthMonitor (the vehicle file's "supervision" section gives them:
/// driver_window, max_checksum_failures, max_garbage, driver_stale; docs/drivers.md).
struct NavHealthParams {
  /// Span of the sliding window the rates are measured over.
  double window_s = 10.0;
  /// Degraded when more than this fraction of the window's sentences failed their checksum
  /// (bad or missing '*hh'); healthy again under half of it.
  double max_checksum_fraction = 0.2;
  /// Degraded when more than this fraction of the window's bytes were outside any sentence;
  /// healthy again under half of it.
  double max_garbage_fraction = 0.5;
  /// Stale after this long without a sample (without a fix, for a driver that gives fixes).
  /// 0: kStalePeriods × the interval the driver has shown, at least kMinStale_s.
  double stale_s = 0.0;
  /// Fewer sentences (or kMinBytes bytes) in the window than this: no rate is judged.
  std::uint64_t min_sentences = 10;

  static constexpr double kStalePeriods = 5.0;
  static constexpr double kMinStale_s = 1.0;
  /// Before the driver's first sample, the interval assumed (a 1 Hz receiver).
  static constexpr double kFirstInterval_s = 1.0;
  static constexpr std::uint64_t kMinBytes = 200;
};

/// Why a driver is not healthy.
enum class NavHealthReason : std::uint8_t { None, Link, NoData, Stale, Garbage, ChecksumRate };
/// "none", "link", "no_data", "stale", "garbage", "checksum_rate".
std::string_view nav_health_reason_name(NavHealthReason r) noexcept;

/// One verdict of NavHealthMonitor. `message` names the figure ("34 % checksum failures over
/// the last 10 s"), without the driver's name.
struct NavHealth {
  tasks::HealthLevel level = tasks::HealthLevel::Ok;
  NavHealthReason reason = NavHealthReason::None;
  /// The driver has given a position fix (it is a position source).
  bool position = false;
  /// A position source whose fixes can be trusted now: not stale, not garbage, checksums fine.
  /// True for a driver that has never given a fix.
  bool position_ok = true;
  double checksum_fraction = 0.0;  ///< over the window; 0 with too few sentences
  double garbage_fraction = 0.0;   ///< over the window; 0 with too few bytes
  double window_span_s = 0.0;      ///< what the window covers so far (≤ window_s)
  std::uint64_t window_sentences = 0, window_checksum_failures = 0, window_bytes = 0, window_garbage_bytes = 0;
  double age_s = 0.0;              ///< since the last sample (last fix for a position source)
  double stale_after_s = 0.0;      ///< the staleness timeout in force
  std::array<char, 96> message{};  ///< "" when healthy
};

/// Judges one navigation driver from its cumulative counters, read once per control cycle.
/// update() is noexcept, allocation-free and O(kSlots); one monitor per driver, on the loop.
class NavHealthMonitor {
 public:
  static constexpr std::size_t kSlots = 32;

  explicit NavHealthMonitor(NavHealthParams params = {}) noexcept : params_(params) {}
  void set_params(const NavHealthParams& params) noexcept;
  const NavHealthParams& params() const noexcept { return params_; }

  /// `now` on the drivers' clock (the counters' stamps are on it).
  void update(math::Time now, const NavSensorCounters& counters) noexcept;
  const NavHealth& health() const noexcept { return health_; }
  /// The interval between samples (fixes, for a position source) the driver has shown; EWMA.
  double interval_s() const noexcept { return interval_s_; }

 private:
  struct Slot {
    math::Time t{};
    std::uint64_t sentences = 0, checksum_failures = 0, bytes = 0, garbage_bytes = 0;
  };
  void observe_interval(const NavSensorCounters& c) noexcept;

  NavHealthParams params_;
  NavHealth health_;
  std::array<Slot, kSlots> ring_{};
  std::size_t head_ = 0, count_ = 0;
  bool started_ = false;
  math::Time start_{};
  std::uint64_t last_count_ = 0;
  math::Time last_stamp_{};
  double interval_s_ = NavHealthParams::kFirstInterval_s;
  bool checksum_bad_ = false, garbage_bad_ = false;
};

}  // namespace gannet::drivers
