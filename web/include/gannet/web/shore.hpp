#pragma once
// The shore station (`gannet shore`): links to one or more vehicles' APIs, a mirror of their
// run logs in its own SQLite database, and the same API for each vehicle under
// /api/vehicles/{name}/… (docs/api.md, "Shore station"; docs/web.md).

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/storage/records.hpp"
#include "gannet/web/http_client.hpp"
#include "gannet/web/live_hub.hpp"
#include "gannet/web/server.hpp"

namespace gannet::web {

/// How a shore link reaches one vehicle: its live stream (the /ws messages of docs/api.md:
/// hello first, then event, telemetry and state) and requests of its REST API. One is made per
/// link session and used from that session's thread only.
class VehicleChannel {
 public:
  virtual ~VehicleChannel() = default;
  /// Opens the live stream; the first message read is the hello.
  virtual boost::system::error_code connect() = 0;
  /// The next live message within `timeout`: would_block when none came; any other error
  /// means the stream is gone (the link reconnects and catches up).
  virtual boost::system::error_code read_for(std::string& text, std::chrono::milliseconds timeout) = 0;
  /// A /ws subscribe message (a stream that cannot replay ignores it).
  virtual boost::system::error_code write(std::string_view text) = 0;
  /// A request of the vehicle's API with its token. Never throws.
  virtual HttpResult request(std::string_view method, std::string_view target, std::string body = {}) = 0;
  HttpResult get(std::string_view target) { return request("GET", target); }
};
using ChannelFactory = std::function<std::unique_ptr<VehicleChannel>()>;

/// One vehicle the shore follows.
struct ShoreVehicle {
  std::string name;   ///< the shore's key for it (`--vehicle NAME=URL`)
  Url url;
  std::string token;  ///< the vehicle's command token (forwarded commands carry it)
};

struct ShoreOptions {
  std::vector<ShoreVehicle> vehicles;
  /// Who the shore is: sent with every request to a vehicle over HTTP (`X-Gannet-From`), so
  /// the vehicle logs which shore sent a command.
  std::string name = "shore";
  /// Verifies https:// vehicles (`--tls-ca`). With a CA set, TLS is required: a vehicle with a
  /// plain http:// URL is never sent a token (its link reads without one, and commands to it
  /// answer 403 `insecure_link` from the shore without reaching it).
  ClientTls vehicle_tls;
  std::string db_path;  ///< the mirror (created if absent; a restart continues from it)
  ServerOptions server; ///< where the shore serves its UI and API, and the shore's own token
  double telemetry_rate_hz = 1.0;  ///< rate of the telemetry mirrored from each vehicle's /ws
  std::chrono::milliseconds retry_min{200};  ///< first back-off after a link drops
  std::chrono::milliseconds retry_max{5000}; ///< back-off doubles up to this
  std::chrono::milliseconds request_timeout{5000};
  /// A link with no message for this long (telemetry keeps a healthy one busy) is dropped.
  std::chrono::milliseconds idle_timeout{5000};
};

/// What GET /api/vehicles shows of a link.
struct LinkStatus {
  std::string name;
  std::string url;
  bool up = false;
  std::optional<std::int64_t> run;  ///< the vehicle's current run (vehicle ids)
  std::string state = "unknown";
  std::uint64_t last_seq = 0;       ///< last event of `run` in the mirror
  std::uint64_t connects = 0;       ///< successful (re)connections so far
  std::string error;                ///< why the link is down (empty when up or not yet known)
};

/// The shore station.
///
/// Threads: one per vehicle link (blocking Beast clients with timeouts), plus the Server's I/O
/// and worker threads. A link connects to the vehicle's /ws, then fetches, for every run the
/// vehicle lists, the events after the mirror's last seq by GET /api/runs/{id}/events?after=
/// (and telemetry after the mirror's last time), then subscribes to the live stream from there.
/// Events are stored only in seq order without gaps (a gap triggers another fetch), so after
/// any outage the mirror equals the vehicle's log: nothing lost, nothing duplicated. A dropped
/// link is retried with exponential back-off. Commands are forwarded with the vehicle's token.
class Shore {
 public:
  /// Opens (or creates) the mirror; throws storage::StorageError if it cannot.
  explicit Shore(ShoreOptions options);
  ~Shore();
  Shore(const Shore&) = delete;
  Shore& operator=(const Shore&) = delete;

  /// Starts the links and the server (throws std::system_error if the address cannot be bound).
  void start();
  /// Stops the links and the server. Idempotent.
  void stop();
  [[nodiscard]] std::uint16_t port() const noexcept;

  /// Follows one more vehicle (thread-safe; a broker subscriber calls it for each vehicle it
  /// discovers). `where` is what GET /api/vehicles shows as its url. False if `name` is taken.
  bool add_vehicle(std::string name, std::string where, ChannelFactory channels);

  [[nodiscard]] std::vector<LinkStatus> links() const;
  /// Every mirrored event of `vehicle`'s run `vehicle_run`, by seq.
  [[nodiscard]] std::vector<storage::EventRecord> mirrored_events(const std::string& vehicle,
                                                                  std::int64_t vehicle_run) const;

  struct Impl;  ///< defined in shore.cpp

 private:
  std::shared_ptr<Impl> impl_;
};

/// Parses `NAME=URL` (URL http[s]://host:port); nullopt with nothing said on error.
[[nodiscard]] std::optional<ShoreVehicle> parse_vehicle_arg(const std::string& arg);

}  // namespace gannet::web
