#pragma once
// A vehicle on an MQTT broker (`gannet run --broker`, `gannet sim --broker`): publishes its
// status, telemetry, events and plans under gannet/<vehicle>/ and answers the requests and
// commands it receives on gannet/<vehicle>/cmd with the REST API's own routes (docs/api.md
// "MQTT").

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "gannet/runtime/vehicle.hpp"
#include "gannet/web/mqtt_client.hpp"

namespace gannet::web {

struct VehicleBrokerOptions {
  MqttOptions mqtt;  ///< the broker; client_id defaults to "gannet-vehicle-<name>"
  std::string token;          ///< the REST API's token: commands (and reads with protect_reads) need it
  bool protect_reads = false;
  double telemetry_hz = 1.0;  ///< telemetry messages (QoS 0) per second while a run exists
  std::chrono::milliseconds poll_period{10};  ///< how often the vehicle's status is polled (adds to event latency)
  std::chrono::milliseconds status_period{1000};  ///< status republished at most this often between state changes
  std::size_t json_depth = 64;
};

struct VehicleBrokerStats {
  std::uint64_t events = 0;     ///< event messages published
  std::uint64_t telemetry = 0;  ///< telemetry messages published
  std::uint64_t requests = 0;   ///< cmd messages answered
};

/// The vehicle's broker link.
///
/// Topics (QoS, retained): `status` (1, retained: GET /api/status's body, on every state change
/// and at most once per status_period otherwise), `telemetry` (0: the /ws telemetry message),
/// `events` (1: the /ws event message, every event of the current run in seq order, each with
/// its run and seq), `plans` (1, retained: GET /api/plans's body), `online` (1, retained: true,
/// and false as the last will). `cmd` (1) takes `{"id", "method", "target", "body", "token",
/// "from"}` and is answered on `cmd/reply` (1) with `{"id", "status", "body"}` by the same
/// routes, access rules and token as the REST API.
///
/// Nothing is lost to an outage: the event cursor advances only over events the client
/// accepted while connected, and after a reconnection the backlog is published; a reader that
/// still sees a gap (messages in flight when the link broke) asks for it with GET
/// /api/runs/{id}/events?after=SEQ over `cmd`. Threads: one of its own (polls the vehicle,
/// answers requests) plus the MQTT client's; never blocks the control loop.
class VehicleBroker {
 public:
  /// `vehicle` must outlive this object. Throws std::invalid_argument for bad options.
  VehicleBroker(runtime::Vehicle& vehicle, VehicleBrokerOptions options);
  ~VehicleBroker();
  VehicleBroker(const VehicleBroker&) = delete;
  VehicleBroker& operator=(const VehicleBroker&) = delete;

  /// Starts publishing; returns a warning when the broker cannot be reached yet (it is retried).
  std::string start();
  void stop();
  [[nodiscard]] bool connected() const noexcept;
  [[nodiscard]] VehicleBrokerStats stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace gannet::web
