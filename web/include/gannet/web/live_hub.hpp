#pragma once
// The WebSocket fan-out of docs/api.md ("WebSocket /ws"): hello, every event in seq order,
// state changes, and telemetry at each client's rate, polled from a LiveSource.

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <nlohmann/json.hpp>

#include "gannet/storage/records.hpp"
#include "gannet/web/server.hpp"

namespace gannet::web {

/// What the hub sees of a vehicle at one poll.
struct LiveView {
  std::string vehicle;
  std::string state = "idle";
  std::optional<std::int64_t> run;
  std::string plan_id;
  std::uint64_t last_seq = 0;  ///< of `run`
  bool paused = false;
  /// Bumps whenever the view changed; telemetry is re-serialised only then.
  std::uint64_t generation = 0;
  /// The telemetry message's fields (TELEMETRY, progress_pct, eta_s, state, paused) without
  /// "type" and "run"; null when there is nothing to report (no run yet).
  nlohmann::json telemetry;
};

/// Where a hub gets its data: the vehicle itself, or the shore's mirror of one. Both methods
/// are called on the hub's strand (an I/O thread) and must be quick and thread-safe.
class LiveSource {
 public:
  virtual ~LiveSource() = default;
  [[nodiscard]] virtual LiveView view() const = 0;
  /// Events of `run` with seq > after, by increasing seq, at most `limit`.
  [[nodiscard]] virtual std::vector<storage::EventRecord> events_after(std::int64_t run, std::uint64_t after,
                                                                       std::size_t limit) const = 0;
};

struct LiveHubOptions {
  std::chrono::milliseconds poll_period{5};  ///< how often the source is polled (bounds the added event latency)
  double default_rate_hz = 5.0;
  double max_rate_hz = 50.0;
  /// Replayed events a lagging client may have queued at once (replay never overflows a queue).
  std::size_t replay_window = 512;
};

/// One vehicle's WebSocket clients.
///
/// Every client has a cursor (run, last seq delivered). Each poll the hub reads the source's new
/// events once, serialises each once and hands the same payload to every client whose cursor is
/// at the live edge (Beast chat-multi); a client behind it (a subscribe with an old `after`, or
/// a new run it has not caught up with) is fed from events_after() in windows that fit its
/// queue. Events are never dropped: a client whose queue overflows is disconnected (see
/// WsConnection::send_reliable). Telemetry is one shared payload per change, sent to each client
/// at its rate and replaced in the queue when stale. The hub never calls into the control loop
/// but through the source's polling methods.
class LiveHub final : public WsEndpoint, public std::enable_shared_from_this<LiveHub> {
 public:
  LiveHub(boost::asio::any_io_executor executor, std::shared_ptr<const LiveSource> source, LiveHubOptions options = {});

  /// Starts polling. Call once, after construction through make_shared.
  void start();
  /// Cancels the poll timer (Server::add_stop_hook). Idempotent.
  void stop();

  void on_open(const std::shared_ptr<WsConnection>& client) override;
  void on_message(const std::shared_ptr<WsConnection>& client, std::string text) override;
  void on_close(const std::shared_ptr<WsConnection>& client) override;

  /// Connected clients (approximate: read from another thread).
  [[nodiscard]] std::size_t clients() const noexcept { return client_count_.load(); }

 private:
  struct Client {
    std::shared_ptr<WsConnection> conn;
    std::optional<std::int64_t> run;  ///< none until a run exists
    std::uint64_t cursor = 0;         ///< last seq delivered (or asked to start after)
    double rate_hz = 5.0;
    std::chrono::steady_clock::time_point next_telemetry{};
  };

  void schedule();
  void tick();
  void deliver_live(std::int64_t run, std::uint64_t up_to);
  void replay(Client& c);
  void send_state(const LiveView& v);
  void subscribe(Client& c, const nlohmann::json& msg);

  boost::asio::strand<boost::asio::any_io_executor> strand_;
  boost::asio::steady_timer timer_;
  std::shared_ptr<const LiveSource> source_;
  LiveHubOptions options_;
  std::map<std::uint64_t, Client> clients_;
  std::atomic<std::size_t> client_count_{0};
  bool stopped_ = false;

  LiveView last_;                ///< the previous poll
  bool have_last_ = false;
  std::optional<std::int64_t> live_run_;
  std::uint64_t live_seq_ = 0;   ///< last event of live_run_ handed to live clients
  std::uint64_t telemetry_generation_ = ~0ull;
  std::shared_ptr<const std::string> telemetry_;
};

/// `{"type": "event", "run", ...EVENT}` for one event.
[[nodiscard]] std::string event_message(std::int64_t run, const storage::EventRecord& e);

}  // namespace gannet::web
