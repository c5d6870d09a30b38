#pragma once
// Where the onboard loop's navigation samples come from and where its thruster commands go
// (ARCHITECTURE.md, "sense" and "actuate"). Without one, MissionRunner senses and actuates the
// simulated vehicle directly; with one, the real drivers of a vehicle config (drivers/
// DriverSet) take either or both places:
//   - navigation drivers replace the simulated sensors, and the loop has no simulated plant
//     (true state unknown, metrics on the estimate);
//   - CAN actuators carry the thruster commands; with only simulated thruster nodes on a
//     loopback bus, the simulated vehicle still moves, driven by the thrust the nodes report.

#include <array>
#include <cstdint>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "gannet/drivers/driver_set.hpp"
#include "gannet/drivers/nav_health.hpp"
#include "gannet/math/geodesy.hpp"
#include "gannet/math/signals.hpp"

namespace gannet::runtime {

/// A plan whose origin is farther than this from the vehicle config's origin (the drivers'
/// projection origin) is reported at upload ("origin.far_from_vehicle", a warning): the
/// mission is still flown in the plan's frame, but the plan is likely meant for another place.
inline constexpr double kOriginWarningDistanceM = 5000.0;

/// Receives the samples of one sense() (the loop's filters).
class NavSink {
 public:
  virtual ~NavSink() = default;
  virtual void push(const math::GpsFix& s) noexcept = 0;
  virtual void push(const math::HeadingSample& s) noexcept = 0;
  virtual void push(const math::DopplerSample& s) noexcept = 0;
  /// IMU samples (nav drivers sending PGANIMU); a sink without an IMU input ignores them.
  virtual void push(const math::ImuSample&) noexcept {}
  /// Other vessels (AIS through gpsd), positions in the mission frame.
  virtual void push(const tasks::ContactReport&) noexcept {}
};

/// Health of one driver, for status.
struct DriverHealth {
  std::string name;
  std::string kind;   ///< "nav" | "can_actuators"
  std::string state;  ///< link state ("connected", "reconnecting", ...) or bus state
  std::string health; ///< "ok" | "degraded" | "fault" | "stopped"
  std::string reason; ///< nav: drivers::nav_health_reason_name ("" when ok); else the task's
  std::string message;  ///< nav: the figure ("34 % checksum failures over the last 10 s"), or the link's last error
  /// Navigation drivers: the judged figures (drivers::NavHealth) and the counters since start.
  std::optional<drivers::NavHealth> nav;
  std::uint64_t accepted = 0, rejected = 0, checksum_failures = 0, garbage_bytes = 0, bytes = 0, fixes = 0;
  /// Echo-sounder readings (NMEA DBT / DPT, gpsd TPV depth): how many, and the last one below
  /// the transducer with its transducer offset (NaN unknown) when there was one.
  std::uint64_t depths = 0;
  std::optional<double> depth_m;
  double depth_offset_m = std::numeric_limits<double>::quiet_NaN();
};

/// A navigation driver's health changed (drivers::NavHealthMonitor's verdict): an `alarm`
/// "driver.degraded" or a `note` "driver.recovered" in the run log. Fixed size, made on the
/// loop without allocating.
struct DriverHealthChange {
  std::array<char, 32> driver{};
  drivers::NavHealth health;
};

class VehicleIo {
 public:
  virtual ~VehicleIo() = default;
  /// True when navigation comes from real sensors (no simulated plant, no true state).
  [[nodiscard]] virtual bool live_navigation() const noexcept = 0;
  /// The origin the drivers project latitude/longitude about (the vehicle config's), when
  /// navigation is live; nullopt otherwise.
  [[nodiscard]] virtual std::optional<math::GeodeticPosition> driver_origin() const noexcept { return std::nullopt; }
  /// One frame: from now on, sense() gives positions in NED about `origin` (the plan's),
  /// whatever origin the drivers project about. Called by the loop at mission start.
  virtual void set_mission_origin(const math::GeodeticPosition& /*origin*/) noexcept {}
  /// Hands every sample that arrived up to now to `sink`, re-stamped on the loop's clock
  /// `loop_now` (keeping each sample's age).
  virtual void sense(math::Time loop_now, NavSink& sink) noexcept = 0;
  /// Sends the period's command; returns the thrust the actuators report applied (what moves
  /// the simulated plant when there is one), stamped `loop_now`.
  virtual math::ThrusterCommand actuate(const math::ThrusterCommand& command, math::Time loop_now) noexcept = 0;
  /// Net events raised since the last call ("actuators.fault", "navigation.lost", ...).
  virtual void poll_events(std::vector<std::string>& out) = 0;
  [[nodiscard]] virtual std::vector<DriverHealth> health() const = 0;
  /// The navigation drivers' health thresholds (the vehicle file's): a mission's runner gives
  /// them when it is built (any thread); they apply from the next sense().
  virtual void configure_health(const drivers::NavHealthParams& /*params*/) noexcept {}
  /// False when the drivers that give positions are all degraded (stale, garbage, checksums),
  /// judged at the last sense(); true when no driver has given a position yet (then the
  /// estimate's own validity is what the navigation supervisor sees). noexcept, no allocation.
  [[nodiscard]] virtual bool position_source_ok() const noexcept { return true; }
  /// The next health change since the last call; false when there is none. noexcept, no allocation.
  virtual bool poll_health_change(DriverHealthChange& /*out*/) noexcept { return false; }
};

/// VehicleIo over opened drivers (drivers::open_drivers). Owns them.
std::shared_ptr<VehicleIo> make_driver_io(std::unique_ptr<drivers::DriverSet> drivers);

}  // namespace gannet::runtime
