#pragma once
// The real drivers of a vehicle, built from the "drivers" section of a vehicle config (the
// `--config VEHICLE.json` of `gannet run` and `gannet drivers`):
//
//   {
//     "format": "gannet-vehicle-config-1",
//     "origin": {"lat_deg": 38.7433, "lon_deg": -9.155, "height_m": 0},   // plan origin of the NED plane
//     "drivers": [
//       {"name": "gnss",    "kind": "nav", "uri": "gpsd://127.0.0.1:2947"},
//       {"name": "gyro",    "kind": "nav", "uri": "serial:///dev/ttyUSB1?baud=4800"},
//       {"name": "dvl",     "kind": "nav", "uri": "udp://0.0.0.0:10110"},
//       {"name": "thrusters", "kind": "can_actuators", "uri": "slcan:///dev/ttyACM0?bitrate=500000",
//        "simulated_nodes": false, "params": {"period_s": 0.05, "status_timeout_s": 0.3}}
//     ]
//   }
//
// "nav" drivers are NavSources (nav_source.hpp); "can_actuators" is a CanBus plus the
// ActuatorTask; with "simulated_nodes": true (loopback buses only) two ThrusterNodes are put on
// the bus, stepped by step_simulated_nodes() from the loop. Other members of the file (the
// vehicle definition, plans) are ignored here.

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/drivers/actuator_task.hpp"
#include "gannet/drivers/can_bus.hpp"
#include "gannet/drivers/driver_io.hpp"
#include "gannet/drivers/nav_source.hpp"
#include "gannet/drivers/thruster_node.hpp"
#include "gannet/math/diagnostic.hpp"
#include "gannet/math/geodesy.hpp"
#include "gannet/tasks/param_schema.hpp"

namespace gannet::drivers {

struct DriverSpec {
  std::string name;
  std::string kind;   ///< "nav" | "can_actuators"
  std::string uri;
  bool simulated_nodes = false;
  tasks::ParamSet params;
};

struct DriverConfig {
  math::GeodeticPosition origin;
  std::vector<DriverSpec> drivers;
};

/// Parses and validates the drivers section; every problem is reported with its JSON pointer
/// (codes: "config.json", "config.format", "config.origin", "config.driver.name",
/// "config.driver.kind", "config.driver.uri", "config.driver.params", "config.driver.duplicate").
struct DriverConfigResult {
  std::optional<DriverConfig> config;
  math::Diagnostics diagnostics;
};
DriverConfigResult parse_driver_config(std::string_view json_text, std::string_view source);

/// The opened drivers. Construction opens every device (failures show in the statuses and are
/// retried); configure errors of the actuator task are returned by open_drivers.
class DriverSet {
 public:
  struct Nav {
    std::string name;
    std::unique_ptr<NavSource> source;
    /// `params.stale_s` of its config entry (seconds, (0, 3600]): overrides the vehicle's
    /// driver_stale for this driver (NavHealthParams::stale_s); 0 when not set.
    double stale_s = 0.0;
  };
  struct Actuators {
    std::string name;
    std::unique_ptr<CanBus> bus;
    std::unique_ptr<ActuatorTask> task;
    std::vector<std::unique_ptr<CanBus>> node_buses;   // simulated nodes only
    std::vector<std::unique_ptr<ThrusterNode>> nodes;
  };

  DriverIo& io() noexcept { return *io_; }
  std::vector<Nav>& nav() noexcept { return nav_; }
  std::vector<Actuators>& actuators() noexcept { return actuators_; }
  const math::LocalTangentPlane& plane() const noexcept { return plane_; }
  /// Steps the simulated thruster nodes (if any) at `now`; the loop calls it after the
  /// actuator tasks' update.
  void step_simulated_nodes(math::Time now) noexcept;

 private:
  friend struct DriverSetBuilder;
  DriverSet(const math::LocalTangentPlane& plane, DriverIo::Clock clock);
  math::LocalTangentPlane plane_;
  std::unique_ptr<DriverIo> io_;
  std::vector<Nav> nav_;
  std::vector<Actuators> actuators_;
};

struct OpenDriversResult {
  std::unique_ptr<DriverSet> drivers;
  math::Diagnostics diagnostics;
};
/// Opens every driver of `config` on a new DriverIo (started) with mission `clock`.
OpenDriversResult open_drivers(const DriverConfig& config, DriverIo::Clock clock = {});

}  // namespace gannet::drivers
