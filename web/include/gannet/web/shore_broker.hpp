#pragma once
// The shore's side of a broker (`gannet shore --broker URL`): every vehicle that publishes a
// status under gannet/<vehicle>/ is followed by the shore (no list needed), its live stream
// read from the broker and its log read over gannet/<vehicle>/cmd (docs/api.md "MQTT").

#include <chrono>
#include <memory>
#include <string>

#include "gannet/web/mqtt_client.hpp"
#include "gannet/web/shore.hpp"

namespace gannet::web {

struct ShoreBrokerOptions {
  MqttOptions mqtt;   ///< the broker; client_id defaults to "gannet-shore-<pid>-<random>"
  std::string token;  ///< the vehicles' command token (a fleet usually shares one)
  /// How long a request over cmd waits for its reply.
  std::chrono::milliseconds request_timeout{5000};
  /// How long a link session waits for the broker and the vehicle's status before it fails
  /// (and is retried with the shore's back-off).
  std::chrono::milliseconds connect_timeout{2000};
  std::size_t queue_limit = 20000;  ///< live messages a link may have queued before it resynchronises
};

/// Subscribes to gannet/+/{status,events,telemetry,cmd/reply} and feeds each vehicle's link in
/// `shore` (Shore::add_vehicle). The shore's mirror does the rest as for an HTTP link: events
/// are stored by (vehicle, run, seq) in order, duplicates (QoS 1 redelivery) dropped, and a
/// gap, a broker outage or a shore restart is filled from the vehicle's log with GET
/// /api/runs/{id}/events?after=SEQ over cmd.
///
/// Threads: the MQTT client's network thread only queues; each link reads on its own thread.
class ShoreBroker {
 public:
  /// `shore` must outlive this object. Throws std::invalid_argument for bad options.
  ShoreBroker(Shore& shore, ShoreBrokerOptions options);
  ~ShoreBroker();
  ShoreBroker(const ShoreBroker&) = delete;
  ShoreBroker& operator=(const ShoreBroker&) = delete;

  /// Starts subscribing; returns a warning when the broker cannot be reached yet (retried).
  std::string start();
  void stop();
  [[nodiscard]] bool connected() const noexcept;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace gannet::web
