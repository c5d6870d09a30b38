#pragma once
// Serving a vehicle's API (docs/api.md) from the command line: `gannet sim --serve` and
// `gannet run`. The address, the token, the UI folder; prints the URL to open.

#include <csignal>
#include <memory>
#include <optional>
#include <string>

#include "gannet/runtime/vehicle.hpp"

namespace CLI {
class App;
}

namespace gannet::web {
class VehicleApi;
class VehicleBroker;
struct MqttOptions;
}

namespace gannet::apps {

struct ServeArgs {
  std::string listen;  ///< ADDR:PORT or PORT (127.0.0.1); empty: do not serve
  std::optional<std::string> token;
  bool protect_reads = false;
  std::string ui_dir;  ///< default web/ui/dist of the source tree
  double telemetry_hz = 5.0;
  const char* option = "--serve";  ///< the option `listen` came from, for messages
  std::string tls_cert;  ///< --tls-cert: serve HTTPS/WSS only (with tls_key)
  std::string tls_key;   ///< --tls-key
};

/// Adds --token, --protect-reads, --ui, --telemetry-rate, --tls-cert and --tls-key to `cmd`
/// (the caller adds its own --serve / --listen option into `a.listen`).
void add_serve_options(CLI::App& cmd, ServeArgs& a);

/// Splits "ADDR:PORT" / "PORT". False (and a message on stderr naming `option`) if malformed.
bool parse_listen(const std::string& text, std::string& address, std::uint16_t& port,
                  const char* option = "--serve");

/// Blocks SIGINT and SIGTERM in this thread and every thread it starts afterwards, so that
/// wait_for_signal() receives them. Call before creating the Vehicle and the server.
void block_stop_signals();
/// Waits up to `timeout_s` for SIGINT/SIGTERM; returns the signal or 0.
int wait_for_signal(double timeout_s);

/// Adds --tls-cert and --tls-key (into `cert`, `key`) to `cmd`.
void add_tls_server_options(CLI::App& cmd, std::string& cert, std::string& key);
/// Checks --tls-cert/--tls-key before anything starts: both or neither. False with
/// "gannet COMMAND: what is wrong" on stderr.
bool tls_server_args_ok(const std::string& cert, const std::string& key, const char* command);

/// Starts the API of `vehicle` as `a` says and prints "listening on http[s]://ADDR:PORT/" on
/// stdout (and a generated token on stderr). Throws std::runtime_error with a clear message
/// (a certificate or key that cannot be loaded is named).
std::unique_ptr<web::VehicleApi> start_api(runtime::Vehicle& vehicle, const ServeArgs& a);

/// A broker to publish to or subscribe from (docs/web.md "Fleets over a broker").
struct BrokerArgs {
  std::string url;     ///< mqtt[s]://[USER@]HOST[:PORT]; empty: no broker
  std::string tls_ca;  ///< --tls-ca: the CA of the broker's certificate (mqtts)
};

/// Adds --broker and --tls-ca to `cmd`.
void add_broker_options(CLI::App& cmd, BrokerArgs& a);
/// The client options for `a`. The password of a URL with a user and none comes from
/// $GANNET_BROKER_PASSWORD. Throws std::runtime_error naming what is wrong.
web::MqttOptions broker_options(const BrokerArgs& a);
/// Checks `a` before anything starts: true when there is no broker or its options are good,
/// else false with "gannet COMMAND: what is wrong" on stderr.
bool broker_args_ok(const BrokerArgs& a, const char* command);
/// Resolves the API token once (printing a generated one) and stores it in `a.token`, so that
/// the API and the broker link share it.
void settle_token(ServeArgs& a);
/// Publishes `vehicle` on the broker of `b` with the API's token. Throws std::runtime_error
/// with a clear message; a broker not reachable yet is only a warning on stderr (retried).
std::unique_ptr<web::VehicleBroker> start_broker(runtime::Vehicle& vehicle, const BrokerArgs& b, const ServeArgs& a,
                                                 double telemetry_hz);

}  // namespace gannet::apps
