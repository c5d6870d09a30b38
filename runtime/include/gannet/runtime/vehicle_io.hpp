#pragma once
// Where the onboard loop's navigation samples come from and where its thruster commands go
// (ARCHITECTURE.md, "sense" and "actuate"). Without one, MissionRunner senses and actuates the
// simulated vehicle directly; with one, the real drivers of a vehicle config (drivers/
// DriverSet) take either or both places:
//   - navigation drivers replace the simulated sensors, and the loop has no simulated plant
//     (true state unknown, metrics on the estimate);
//   - CAN actuators carry the thruster commands; with only simulated thruster nodes on a
//     loopback bus, the simulated vehicle still moves, driven by the thrust the nodes report.

#include <memory>
#include <string>
#include <vector>

#include "gannet/drivers/driver_set.hpp"
#include "gannet/math/signals.hpp"

namespace gannet::runtime {

/// Receives the samples of one sense() (the loop's filters).
class NavSink {
 public:
  virtual ~NavSink() = default;
  virtual void push(const math::GpsFix& s) noexcept = 0;
  virtual void push(const math::HeadingSample& s) noexcept = 0;
  virtual void push(const math::DopplerSample& s) noexcept = 0;
  /// IMU samples (nav drivers sending PGANIMU); a sink without an IMU input ignores them.
  virtual void push(const math::ImuSample&) noexcept {}
};

/// Health of one driver, for status.
struct DriverHealth {
  std::string name;
  std::string kind;   ///< "nav" | "can_actuators"
  std::string state;  ///< link state ("connected", "reconnecting", ...) or bus state
  std::string health; ///< "ok" | "degraded" | "fault" | "stopped"
  std::string reason;
};

class VehicleIo {
 public:
  virtual ~VehicleIo() = default;
  /// True when navigation comes from real sensors (no simulated plant, no true state).
  [[nodiscard]] virtual bool live_navigation() const noexcept = 0;
  /// Hands every sample that arrived up to now to `sink`, re-stamped on the loop's clock
  /// `loop_now` (keeping each sample's age).
  virtual void sense(math::Time loop_now, NavSink& sink) noexcept = 0;
  /// Sends the period's command; returns the thrust the actuators report applied (what moves
  /// the simulated plant when there is one), stamped `loop_now`.
  virtual math::ThrusterCommand actuate(const math::ThrusterCommand& command, math::Time loop_now) noexcept = 0;
  /// Net events raised since the last call ("actuators.fault", "navigation.lost", ...).
  virtual void poll_events(std::vector<std::string>& out) = 0;
  [[nodiscard]] virtual std::vector<DriverHealth> health() const = 0;
};

/// VehicleIo over opened drivers (drivers::open_drivers). Owns them.
std::shared_ptr<VehicleIo> make_driver_io(std::unique_ptr<drivers::DriverSet> drivers);

}  // namespace gannet::runtime
