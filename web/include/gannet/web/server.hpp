#pragma once
// The HTTP/1.1 + WebSocket server under the vehicle API and the shore station (docs/web.md).

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include <boost/asio/any_io_executor.hpp>

#include "gannet/web/http.hpp"
#include "gannet/web/router.hpp"

namespace gannet::web {

/// Limits and set-up of a Server. Defaults are docs/api.md's.
struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;  ///< 0: an ephemeral port (Server::port() tells which)
  std::size_t io_threads = 1;      ///< sockets, WebSocket fan-out, live-hub polling
  std::size_t worker_threads = 2;  ///< route handlers and static files (may block on disk)
  std::size_t body_limit_bytes = 16u << 20;  ///< larger bodies: 413 `too_large`
  std::size_t header_limit_bytes = 16u << 10;
  std::size_t json_depth = 64;               ///< deeper bodies: 400 `bad_json`
  /// Waiting for a request's header (also the keep-alive idle time between requests).
  std::chrono::milliseconds idle_timeout{60'000};
  /// Receiving a request's body once its header arrived, and writing a response.
  std::chrono::milliseconds read_timeout{30'000};
  /// UI files served from `/` (GET/HEAD of paths no route claims); empty: none.
  std::filesystem::path static_dir;
  /// Bearer token for commands (and reads when `protect_reads`). Must not be empty.
  std::string token;
  bool protect_reads = false;
  /// Messages a WebSocket client may have queued (events, plus one pending telemetry) before it
  /// is disconnected as too slow.
  std::size_t ws_queue_limit = 4096;
  std::size_t ws_message_max_bytes = 64u << 10;  ///< client -> server messages
  /// Open connections (HTTP and WebSocket) at most; more are closed as soon as accepted.
  std::size_t max_connections = 1024;
  /// TLS (`--tls-cert`, `--tls-key`): a PEM certificate chain and its private key. When both
  /// are set the server speaks only TLS on its port (HTTPS, WSS); both empty: plain HTTP.
  /// Loaded by start(), which throws naming the file that cannot be loaded.
  std::filesystem::path tls_cert;
  std::filesystem::path tls_key;
  [[nodiscard]] bool tls() const noexcept { return !tls_cert.empty() || !tls_key.empty(); }
};

/// A WebSocket client as the application sees it. Every method is thread-safe and returns at
/// once; delivery happens on the connection's strand.
class WsConnection {
 public:
  virtual ~WsConnection() = default;
  /// Queues a message that must arrive (events, hello, state). When the queue already holds
  /// ServerOptions::ws_queue_limit messages the client is disconnected with close code 1008 and
  /// reason "send queue full: client too slow" instead of buffering without bound.
  virtual void send_reliable(std::shared_ptr<const std::string> text) = 0;
  /// Queues a telemetry sample, replacing one still waiting in the queue (stale telemetry is
  /// dropped, never events).
  virtual void send_telemetry(std::shared_ptr<const std::string> text) = 0;
  /// Closes with a normal close frame and `reason`.
  virtual void close(std::string reason) = 0;
  /// Messages queued and not yet written (a hint for replay pacing).
  [[nodiscard]] virtual std::size_t queued() const noexcept = 0;
  [[nodiscard]] virtual std::uint64_t telemetry_dropped() const noexcept = 0;
  /// The upgrade request (path, query, headers).
  [[nodiscard]] virtual const Request& request() const noexcept = 0;
  [[nodiscard]] virtual std::uint64_t id() const noexcept = 0;
};

/// What serves the WebSocket clients of one endpoint. Called on the connection's strand (an
/// I/O thread): must not block.
class WsEndpoint {
 public:
  virtual ~WsEndpoint() = default;
  virtual void on_open(const std::shared_ptr<WsConnection>& client) = 0;
  virtual void on_message(const std::shared_ptr<WsConnection>& client, std::string text) = 0;
  virtual void on_close(const std::shared_ptr<WsConnection>& client) = 0;
};

/// Picks the endpoint for a WebSocket upgrade request; null answers 404.
using WsResolver = std::function<std::shared_ptr<WsEndpoint>(const Request&)>;

/// An HTTP/1.1 + WebSocket server on its own Asio io_context and threads.
///
/// Sessions follow Beast's advanced server: each connection on a strand, a header/body timeout,
/// body and header limits, keep-alive, one request at a time. Route handlers run on a worker
/// pool so a slow upload never stalls WebSocket delivery. Routes need the token according to
/// their Access; static files and `/ws` follow `protect_reads`. Errors are docs/api.md JSON.
class Server {
 public:
  Server(ServerOptions options, Router router, WsResolver websocket = {});
  /// Stops (as stop()).
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Loads the TLS certificate and key (if any), binds, listens and starts the threads. Throws
  /// std::system_error when the address cannot be bound, std::invalid_argument for an empty
  /// token or only one of tls_cert/tls_key, std::runtime_error naming a certificate or key file
  /// that cannot be loaded (unreadable, not PEM, or a key that is not the certificate's).
  void start();
  /// Closes the listener and every connection and joins the threads. Idempotent.
  void stop();

  /// The bound port (after start()).
  [[nodiscard]] std::uint16_t port() const noexcept;
  [[nodiscard]] const ServerOptions& options() const noexcept;
  /// The I/O context's executor, for timers that must run beside the sessions (live hubs).
  [[nodiscard]] boost::asio::any_io_executor executor();
  /// Called by stop() after the connections are closed and before the I/O threads are joined:
  /// whatever keeps timers on executor() must cancel them here. Register before start().
  void add_stop_hook(std::function<void()> hook);

  struct Impl;  ///< defined in server.cpp (public only so its session classes can name it)

 private:
  std::shared_ptr<Impl> impl_;
};

/// `<source>/web/ui/dist`: where the UI build puts its files.
[[nodiscard]] std::filesystem::path default_static_dir();

}  // namespace gannet::web
