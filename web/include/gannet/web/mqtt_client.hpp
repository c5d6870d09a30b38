#pragma once
// An MQTT client over libmosquitto (Debian's libmosquitto-dev): what the vehicle's broker link
// and the shore's broker subscriber use (docs/web.md "Fleets over a broker"). No libmosquitto
// type appears here.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gannet::web {

/// `mqtt://[USER[:PASSWORD]@]HOST[:PORT]` (port 1883) or `mqtts://…` (TLS, port 8883).
struct BrokerUrl {
  bool tls = false;
  std::string host;
  std::uint16_t port = 1883;
  std::string username;  ///< empty: no broker authentication
  std::string password;
  /// As given, without the password (for messages and logs).
  [[nodiscard]] std::string str() const;
};
/// The parsed URL, or nullopt with `error` saying what is wrong with `text`.
[[nodiscard]] std::optional<BrokerUrl> parse_broker_url(std::string_view text, std::string& error);

struct MqttOptions {
  BrokerUrl url;
  std::string client_id;  ///< unique on the broker; a second client with the same id evicts the first
  std::chrono::seconds keepalive{10};
  /// mqtts: the CA that signed the broker's certificate (required for mqtts), and optionally the
  /// client's own certificate and key (brokers that authenticate clients by certificate).
  std::string tls_ca_file;
  std::string tls_cert_file;
  std::string tls_key_file;
  /// Last will: published by the broker when this client vanishes without disconnecting.
  std::string will_topic;
  std::string will_payload;
  bool will_retain = true;
};

/// One incoming message.
struct MqttMessage {
  std::string topic;
  std::string payload;
  int qos = 0;
  bool retained = false;
};

/// An MQTT 3.1.1 client with its own network thread (mosquitto_loop_start). It reconnects by
/// itself with back-off (1 s doubling to 8 s) and re-subscribes every pattern after each
/// reconnection.
///
/// Threads: every method is thread-safe. The callbacks run on the client's network thread and
/// must be quick (queue the work elsewhere); they must not call stop().
class MqttClient {
 public:
  using MessageHandler = std::function<void(const MqttMessage&)>;
  /// `up` is true on each (re)connection, false on each loss.
  using ConnectionHandler = std::function<void(bool up)>;

  /// Checks the options (TLS files readable, and so on) but connects only in start(). Throws
  /// std::invalid_argument naming the bad option.
  MqttClient(MqttOptions options, MessageHandler on_message, ConnectionHandler on_connection = {});
  ~MqttClient();
  MqttClient(const MqttClient&) = delete;
  MqttClient& operator=(const MqttClient&) = delete;

  /// Starts connecting in the background. A broker that cannot be reached now is retried; the
  /// first failure is returned as a message (empty when the first attempt went out).
  std::string start();
  /// Disconnects and joins the network thread. Idempotent.
  void stop();

  /// Subscribes now if connected, and again after every reconnection.
  void subscribe(const std::string& pattern, int qos);
  /// Publishes; false when the client is not connected (the message is then dropped: callers
  /// that must not lose data keep their own cursor and publish again after reconnection).
  bool publish(const std::string& topic, std::string_view payload, int qos, bool retain);

  [[nodiscard]] bool connected() const noexcept { return connected_.load(); }
  /// Successful connections so far.
  [[nodiscard]] std::uint64_t connects() const noexcept { return connects_.load(); }
  /// Why the last connection attempt failed or the connection dropped (empty if never).
  [[nodiscard]] std::string last_error() const;
  [[nodiscard]] const MqttOptions& options() const noexcept { return options_; }

  struct Impl;  ///< defined in mqtt_client.cpp (holds the libmosquitto handle)

 private:
  MqttOptions options_;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> connected_{false};
  std::atomic<std::uint64_t> connects_{0};
};

/// The topics of docs/api.md "MQTT": `gannet/<vehicle>/<leaf>`.
[[nodiscard]] std::string vehicle_topic(std::string_view vehicle, std::string_view leaf);
/// The vehicle and the leaf ("status", "cmd/reply", …) of a `gannet/<vehicle>/<leaf>` topic.
[[nodiscard]] std::optional<std::pair<std::string, std::string>> split_vehicle_topic(std::string_view topic);
/// Whether `name` can be a topic level (no '/', '+', '#', not empty).
[[nodiscard]] bool valid_topic_level(std::string_view name) noexcept;

}  // namespace gannet::web
