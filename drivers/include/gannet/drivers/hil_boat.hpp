#pragma once
// The boat of `gannet hil` (hardware in the loop, in the manner of ArduPilot's SITL): the
// vehicle model and its sensors behind the same protocols as the real boat's hardware, so the
// onboard stack cannot tell it from a boat.
//
//   actuator CAN bus (the boat's side) ──▶ two ThrusterNodes (setpoints, watchdog, e-stop,
//                                           status 10 Hz, heartbeat 1 Hz; docs/actuators.dbc)
//                                           │ thrust they apply
//                                           ▼
//                                     SimulatedVehicle (REFERENCE.md §2.1, current, waves)
//                                           │ truth
//                                           ▼
//   NMEA 0183 text  ◀── SimulatedSensorSuite (seeded noise, bias, latency, dropouts):
//     GNSS:    GST, GGA, RMC, VTG per fix (1–10 Hz), positions about `origin` (WGS-84)
//     sensors: ROT + HDT (heading reference), PGANIMU (IMU), VBW (Doppler log)
//
// The nodes sit on an in-process loopback bus bridged to the given bus, so one physical
// endpoint (an slcan pty, a SocketCAN interface) carries both nodes' traffic. The caller owns
// the clock: step(now) advances the model from the previous step to `now` (real time in
// `gannet hil`, any clock in tests). Not thread-safe; one thread steps it.

#include <cstdint>
#include <memory>
#include <string>

#include "gannet/drivers/can_bus.hpp"
#include "gannet/drivers/nmea_encoder.hpp"
#include "gannet/drivers/simulated_sensors.hpp"
#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/drivers/thruster_node.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/math/geodesy.hpp"

namespace gannet::drivers {

struct HilBoatConfig {
  math::GeodeticPosition origin;          ///< of the NED plane the model moves in
  VehicleInitialState start;              ///< pose at time zero, NED about `origin`
  SimulationConfig simulation;            ///< current, waves, seed
  SensorSuiteConfig sensors;              ///< rates, noise, latency, dropouts, seed
  NmeaUtc utc_at_zero{};                  ///< UTC written for mission time zero
  double min_gnss_rate_hz = 1.0;          ///< GNSS rate bounds (receivers: 1–10 Hz)
  double max_gnss_rate_hz = 10.0;
};

/// What the boat sent since the last step, and totals.
struct HilBoatStats {
  std::uint64_t fixes = 0, headings = 0, imus = 0, dopplers = 0;
  std::uint64_t setpoints = 0;       ///< thruster setpoint frames the nodes accepted
  std::uint64_t frames_in = 0;       ///< frames received from the bus
  std::uint64_t frames_out = 0;      ///< status/heartbeat frames put on the bus
};

class HilBoat {
 public:
  /// Throws std::invalid_argument if the GNSS rate is outside [min, max].
  HilBoat(const VehicleDefinition& vehicle, const HilBoatConfig& config, CanBus& bus);
  ~HilBoat();
  HilBoat(const HilBoat&) = delete;
  HilBoat& operator=(const HilBoat&) = delete;

  /// Advances to `now`: bridges CAN frames, steps the nodes, integrates the model holding the
  /// thrust the nodes apply, samples the sensors and appends the sentences due by `now` to
  /// `gnss` and `sensors` (whole lines). `now` before the last step does nothing.
  void step(math::Time now, std::string& gnss, std::string& sensors);

  const VehicleTruth& truth() const noexcept { return vehicle_.truth(); }
  const HilBoatStats& stats() const noexcept { return stats_; }
  const math::LocalTangentPlane& plane() const noexcept { return plane_; }
  /// Thrust the two nodes apply now (port, stbd), after watchdog and e-stop.
  math::Vec2 applied_thrust_n() const noexcept;

 private:
  NmeaUtc utc_of(math::Time t) const noexcept;

  HilBoatConfig config_;
  math::LocalTangentPlane plane_;
  CanBus& bus_;
  std::unique_ptr<CanBus> bridge_;
  std::unique_ptr<CanBus> node_bus_[2];
  std::unique_ptr<ThrusterNode> nodes_[2];
  SimulatedVehicle vehicle_;
  SimulatedSensorSuite sensors_;
  math::Time last_{};
  bool started_ = false;
  HilBoatStats stats_;
};

}  // namespace gannet::drivers
