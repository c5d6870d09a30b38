#pragma once
// The vehicle API of docs/api.md over a runtime::Vehicle: the REST routes, the /ws live hub and
// the server that carries them (`gannet sim --serve`, `gannet run`).

#include <cstdint>
#include <memory>

#include "gannet/runtime/vehicle.hpp"
#include "gannet/web/live_hub.hpp"
#include "gannet/web/router.hpp"
#include "gannet/web/server.hpp"

namespace gannet::web {

/// The REST routes of docs/api.md for `vehicle` (which must outlive the router). Handlers only
/// translate HTTP to Vehicle calls; `json_depth` bounds request bodies.
[[nodiscard]] Router vehicle_routes(runtime::Vehicle& vehicle, std::size_t json_depth = 64);

/// The /ws source of a vehicle: polls Vehicle::status() (a copy the control thread publishes)
/// and Vehicle::events_after(); never waits on the control loop.
[[nodiscard]] std::shared_ptr<const LiveSource> vehicle_live_source(runtime::Vehicle& vehicle);

/// One vehicle served over HTTP and WebSocket.
class VehicleApi {
 public:
  /// `vehicle` must outlive this object. Nothing is bound until start().
  VehicleApi(runtime::Vehicle& vehicle, ServerOptions options, LiveHubOptions live = {});
  ~VehicleApi();
  VehicleApi(const VehicleApi&) = delete;
  VehicleApi& operator=(const VehicleApi&) = delete;

  /// Binds and serves (throws std::system_error if the address cannot be bound).
  void start();
  void stop();
  [[nodiscard]] std::uint16_t port() const noexcept { return server_->port(); }
  [[nodiscard]] const LiveHub& hub() const noexcept { return *hub_; }

 private:
  std::unique_ptr<Server> server_;
  std::shared_ptr<LiveHub> hub_;  ///< after server_: destroyed before the I/O context it runs on
};

}  // namespace gannet::web
