#pragma once
// What a navigation-sensor driver (NMEA source, gpsd client) hands to the control loop:
// bounded lock-free queues of samples (every sample reaches the filters, in order; a full
// queue drops the newest and counts it) and a status snapshot for supervision and display.

#include <cstdint>
#include <mutex>
#include <string>

#include "gannet/drivers/mailbox.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/tasks/contact_tracker.hpp"

namespace gannet::drivers {

/// Connection state of a driver.
enum class LinkState : std::uint8_t { Connecting, Connected, Backoff, Finished, Failed };
std::string_view link_state_name(LinkState s) noexcept;

/// Status of a navigation-sensor driver (copied out under a mutex; not for the real-time path).
struct NavSensorStatus {
  LinkState state = LinkState::Connecting;
  std::uint64_t bytes = 0;
  std::uint64_t accepted = 0;       ///< sentences / reports decoded
  std::uint64_t rejected = 0;       ///< checksum, malformed, unparseable
  std::uint64_t warnings = 0;       ///< accepted with a malformed time/date field (NmeaSentence::warning)
  std::uint64_t checksum_failures = 0;  ///< of `rejected`: a bad or missing '*hh' checksum (NMEA)
  std::uint64_t garbage_bytes = 0;  ///< bytes outside any sentence other than line ends (NMEA)
  std::uint64_t gps_fixes = 0;
  std::uint64_t headings = 0;
  std::uint64_t dopplers = 0;
  std::uint64_t imus = 0;
  std::uint64_t depths = 0;         ///< echo-sounder readings (NMEA DBT / DPT, gpsd TPV depth)
  std::uint64_t ais_reports = 0;    ///< AIS position and static reports handed on as contacts
  std::uint64_t reconnects = 0;
  std::uint64_t queue_overruns = 0;
  double last_lat_deg = 0.0;        ///< of the last fix, for display
  double last_lon_deg = 0.0;
  double last_heading_deg = 0.0;
  double last_depth_m = 0.0;        ///< below the transducer, of the last reading, for display
  double last_depth_offset_m = std::numeric_limits<double>::quiet_NaN();  ///< its transducer offset (DPT), NaN if unknown
  math::Time last_sample{};         ///< mission time of the last sample of any kind
  math::Time last_fix{};            ///< mission time of the last position fix
  std::string last_error;
};

/// The figures of NavSensorStatus the loop's health monitor reads every cycle (drivers/
/// nav_health.hpp), without the strings: handed over through a latest-value mailbox, so the
/// loop reads them without waiting or allocating.
struct NavSensorCounters {
  LinkState state = LinkState::Connecting;
  std::uint64_t bytes = 0;
  std::uint64_t sentences = 0;          ///< accepted + rejected
  std::uint64_t checksum_failures = 0;
  std::uint64_t garbage_bytes = 0;
  std::uint64_t samples = 0;            ///< fixes, headings, Doppler and IMU samples
  std::uint64_t fixes = 0;
  math::Time last_sample{};
  math::Time last_fix{};

  static NavSensorCounters of(const NavSensorStatus& s) noexcept {
    return {.state = s.state, .bytes = s.bytes, .sentences = s.accepted + s.rejected,
            .checksum_failures = s.checksum_failures, .garbage_bytes = s.garbage_bytes,
            .samples = s.gps_fixes + s.headings + s.dopplers + s.imus + s.depths, .fixes = s.gps_fixes,
            .last_sample = s.last_sample, .last_fix = s.last_fix};
  }
};

/// The outputs of a navigation-sensor driver. Producer: the driver's I/O thread. Consumer:
/// the control loop (pop_* are noexcept, allocation-free, wait-free).
class NavSensorChannels {
 public:
  static constexpr std::size_t kQueueSize = 64;

  bool pop(math::GpsFix& out) noexcept { return gps_.pop(out); }
  bool pop(math::HeadingSample& out) noexcept { return heading_.pop(out); }
  bool pop(math::DopplerSample& out) noexcept { return doppler_.pop(out); }
  bool pop(math::ImuSample& out) noexcept { return imu_.pop(out); }
  /// AIS contacts (gpsd "class": "AIS"), positions in the driver's plane.
  bool pop(tasks::ContactReport& out) noexcept { return contacts_.pop(out); }
  NavSensorStatus status() const {
    std::lock_guard lock(mutex_);
    NavSensorStatus s = status_;
    s.queue_overruns = gps_.overruns() + heading_.overruns() + doppler_.overruns() + imu_.overruns() + contacts_.overruns();
    return s;
  }

  // Producer side.
  void push(const math::GpsFix& s) noexcept { (void)gps_.push(s); }
  void push(const math::HeadingSample& s) noexcept { (void)heading_.push(s); }
  void push(const math::DopplerSample& s) noexcept { (void)doppler_.push(s); }
  void push(const math::ImuSample& s) noexcept { (void)imu_.push(s); }
  void push(const tasks::ContactReport& s) noexcept { (void)contacts_.push(s); }
  /// The newest counters if they changed since the last call (consumer: the loop only).
  bool read_counters(NavSensorCounters& out) noexcept { return counters_.read(out); }
  /// Producer side, the driver's I/O thread only (the mailbox has one writer).
  template <class F>
  void update_status(F&& f) {
    std::lock_guard lock(mutex_);
    f(status_);
    counters_.write(NavSensorCounters::of(status_));
  }

 private:
  SpscQueue<math::GpsFix, kQueueSize> gps_;
  SpscQueue<math::HeadingSample, kQueueSize> heading_;
  SpscQueue<math::DopplerSample, kQueueSize> doppler_;
  SpscQueue<math::ImuSample, kQueueSize> imu_;
  SpscQueue<tasks::ContactReport, kQueueSize> contacts_;
  mutable std::mutex mutex_;
  NavSensorStatus status_;
  LatestValue<NavSensorCounters> counters_;
};

}  // namespace gannet::drivers
