#include "gannet/web/mqtt_client.hpp"

#include <mosquitto.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <condition_variable>
#include <stdexcept>
#include <thread>
#include <utility>

namespace gannet::web {

namespace {

std::once_flag g_lib_init;

std::string mosq_error(int rc) {
  if (rc == MOSQ_ERR_ERRNO) return std::strerror(errno);
  return mosquitto_strerror(rc);
}

void check_readable(const std::string& path, const char* what) {
  if (path.empty()) return;
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(std::string(what) + " " + path + " cannot be read");
}

}  // namespace

std::string BrokerUrl::str() const {
  std::string out = tls ? "mqtts://" : "mqtt://";
  if (!username.empty()) out += username + "@";
  out += host.find(':') != std::string::npos ? "[" + host + "]" : host;
  return out + ":" + std::to_string(port);
}

std::optional<BrokerUrl> parse_broker_url(std::string_view text, std::string& error) {
  BrokerUrl u;
  std::string_view rest;
  if (text.rfind("mqtt://", 0) == 0) {
    rest = text.substr(7);
  } else if (text.rfind("mqtts://", 0) == 0) {
    u.tls = true;
    u.port = 8883;
    rest = text.substr(8);
  } else {
    error = "expected mqtt://HOST[:PORT] or mqtts://HOST[:PORT]";
    return std::nullopt;
  }
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    if (slash + 1 != rest.size()) {
      error = "a broker URL has no path";
      return std::nullopt;
    }
    rest = rest.substr(0, slash);
  }
  if (const auto at = rest.rfind('@'); at != std::string_view::npos) {
    const auto user = rest.substr(0, at);
    rest = rest.substr(at + 1);
    const auto colon = user.find(':');
    u.username = std::string(user.substr(0, colon));
    if (colon != std::string_view::npos) u.password = std::string(user.substr(colon + 1));
    if (u.username.empty()) {
      error = "empty user name before '@'";
      return std::nullopt;
    }
  }
  std::string_view port_text;
  if (!rest.empty() && rest.front() == '[') {
    const auto close = rest.find(']');
    if (close == std::string_view::npos) {
      error = "unclosed '[' in the host";
      return std::nullopt;
    }
    u.host = std::string(rest.substr(1, close - 1));
    rest = rest.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') {
        error = "expected ':PORT' after the host";
        return std::nullopt;
      }
      port_text = rest.substr(1);
    }
  } else {
    const auto colon = rest.rfind(':');
    u.host = std::string(rest.substr(0, colon));
    if (colon != std::string_view::npos) port_text = rest.substr(colon + 1);
  }
  if (u.host.empty()) {
    error = "no host";
    return std::nullopt;
  }
  if (!port_text.empty() || (rest.size() && rest.back() == ':')) {
    unsigned long p = 0;
    std::size_t used = 0;
    try {
      p = std::stoul(std::string(port_text), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != port_text.size() || p == 0 || p > 65535) {
      error = "the port must be a number in 1..65535 (got \"" + std::string(port_text) + "\")";
      return std::nullopt;
    }
    u.port = static_cast<std::uint16_t>(p);
  }
  return u;
}

struct MqttClient::Impl {
  MqttClient* owner = nullptr;
  mosquitto* mosq = nullptr;
  MessageHandler on_message;
  ConnectionHandler on_connection;
  mutable std::mutex mu;
  std::vector<std::pair<std::string, int>> subscriptions;
  std::string last_error;
  bool started = false;
  bool stopping = false;
  std::condition_variable cv;
  std::thread thread;

  std::string connect_now() {
    const auto& o = owner->options_;
    const int rc = mosquitto_connect(mosq, o.url.host.c_str(), o.url.port, static_cast<int>(o.keepalive.count()));
    if (rc == MOSQ_ERR_SUCCESS) return {};
    return "cannot reach the broker " + o.url.str() + ": " + mosq_error(rc);
  }

  // The network loop, with our own reconnection: libmosquitto's gives up for good after some
  // errors (a failed first connection, a TLS or name-resolution failure), and a vehicle at sea
  // must keep trying.
  void run(bool connected_first) {
    using namespace std::chrono_literals;
    auto backoff = std::chrono::milliseconds(1000);
    bool attempt_ok = connected_first;
    while (true) {
      {
        std::lock_guard lock(mu);
        if (stopping) return;
      }
      if (attempt_ok) {
        const auto before = owner->connects_.load();
        int rc = MOSQ_ERR_SUCCESS;
        while (rc == MOSQ_ERR_SUCCESS) {
          {
            std::lock_guard lock(mu);
            if (stopping) return;
          }
          rc = mosquitto_loop(mosq, 100, 1);
        }
        if (owner->connects_.load() != before) backoff = std::chrono::milliseconds(1000);
        std::lock_guard lock(mu);
        if (last_error.empty() || owner->connects_.load() != before)
          last_error = (owner->connects_.load() != before ? "connection lost: " : "cannot connect to the broker " +
                                                                                      owner->options_.url.str() + ": ") +
                       mosq_error(rc);
      }
      {
        std::unique_lock lock(mu);
        if (cv.wait_for(lock, backoff, [this] { return stopping; })) return;
      }
      backoff = std::min(backoff * 2, std::chrono::milliseconds(8000));
      const auto error = connect_now();
      attempt_ok = error.empty();
      if (!attempt_ok) {
        std::lock_guard lock(mu);
        last_error = error;
      }
    }
  }

  static void on_connect(mosquitto* m, void* obj, int rc) {
    auto* self = static_cast<Impl*>(obj);
    if (rc != 0) {
      std::lock_guard lock(self->mu);
      self->last_error = std::string("broker refused the connection: ") + mosquitto_connack_string(rc);
      return;
    }
    std::vector<std::pair<std::string, int>> subs;
    {
      std::lock_guard lock(self->mu);
      subs = self->subscriptions;
      self->last_error.clear();
    }
    for (const auto& [pattern, qos] : subs) mosquitto_subscribe(m, nullptr, pattern.c_str(), qos);
    self->owner->connected_ = true;
    ++self->owner->connects_;
    if (self->on_connection) self->on_connection(true);
  }

  static void on_disconnect(mosquitto*, void* obj, int rc) {
    auto* self = static_cast<Impl*>(obj);
    const bool was = self->owner->connected_.exchange(false);
    // A refused CONNACK already said why; the disconnect that follows it says less.
    if (rc != 0 && was) {
      std::lock_guard lock(self->mu);
      self->last_error = "connection lost: " + mosq_error(rc);
    }
    if (was && self->on_connection) self->on_connection(false);
  }

  static void on_msg(mosquitto*, void* obj, const mosquitto_message* m) {
    auto* self = static_cast<Impl*>(obj);
    if (!self->on_message || m == nullptr || m->topic == nullptr) return;
    MqttMessage out;
    out.topic = m->topic;
    if (m->payload != nullptr && m->payloadlen > 0)
      out.payload.assign(static_cast<const char*>(m->payload), static_cast<std::size_t>(m->payloadlen));
    out.qos = m->qos;
    out.retained = m->retain;
    self->on_message(out);
  }
};

MqttClient::MqttClient(MqttOptions options, MessageHandler on_message, ConnectionHandler on_connection)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  std::call_once(g_lib_init, [] { mosquitto_lib_init(); });
  if (options_.url.host.empty()) throw std::invalid_argument("no broker host");
  if (options_.client_id.empty() || options_.client_id.size() > 23 * 8)
    throw std::invalid_argument("an MQTT client id must be 1..184 characters");
  if (options_.url.tls && options_.tls_ca_file.empty())
    throw std::invalid_argument("mqtts:// needs --tls-ca FILE (the CA that signed the broker's certificate)");
  if (!options_.url.tls && !(options_.tls_ca_file.empty() && options_.tls_cert_file.empty()))
    throw std::invalid_argument("TLS is configured (--tls-ca) but the broker URL " + options_.url.str() +
                                " is plain: refusing to send tokens over a plain link (use mqtts://)");
  check_readable(options_.tls_ca_file, "--tls-ca");
  check_readable(options_.tls_cert_file, "--tls-cert");
  check_readable(options_.tls_key_file, "--tls-key");
  if (options_.tls_cert_file.empty() != options_.tls_key_file.empty())
    throw std::invalid_argument("a client certificate needs both --tls-cert and --tls-key");
  impl_->owner = this;
  impl_->on_message = std::move(on_message);
  impl_->on_connection = std::move(on_connection);
  impl_->mosq = mosquitto_new(options_.client_id.c_str(), true, impl_.get());
  if (impl_->mosq == nullptr) throw std::runtime_error("mosquitto_new failed: " + mosq_error(MOSQ_ERR_ERRNO));
  auto* m = impl_->mosq;
  mosquitto_connect_callback_set(m, &Impl::on_connect);
  mosquitto_disconnect_callback_set(m, &Impl::on_disconnect);
  mosquitto_message_callback_set(m, &Impl::on_msg);
  // Our thread runs the loop (Impl::run); publish() from other threads then only queues.
  mosquitto_threaded_set(m, true);
  // Unbounded in flight: QoS 1 bursts (an event backlog after an outage) are not held back.
  mosquitto_max_inflight_messages_set(m, 0);
  int rc = MOSQ_ERR_SUCCESS;
  if (!options_.url.username.empty()) {
    rc = mosquitto_username_pw_set(m, options_.url.username.c_str(),
                                   options_.url.password.empty() ? nullptr : options_.url.password.c_str());
    if (rc != MOSQ_ERR_SUCCESS) throw std::invalid_argument("broker user name: " + mosq_error(rc));
  }
  if (options_.url.tls) {
    rc = mosquitto_tls_set(m, options_.tls_ca_file.c_str(), nullptr,
                           options_.tls_cert_file.empty() ? nullptr : options_.tls_cert_file.c_str(),
                           options_.tls_key_file.empty() ? nullptr : options_.tls_key_file.c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS) throw std::invalid_argument("TLS files for the broker: " + mosq_error(rc));
  }
  if (!options_.will_topic.empty()) {
    rc = mosquitto_will_set(m, options_.will_topic.c_str(), static_cast<int>(options_.will_payload.size()),
                            options_.will_payload.data(), 1, options_.will_retain);
    if (rc != MOSQ_ERR_SUCCESS) throw std::invalid_argument("last will: " + mosq_error(rc));
  }
}

MqttClient::~MqttClient() {
  stop();
  if (impl_->mosq != nullptr) mosquitto_destroy(impl_->mosq);
}

std::string MqttClient::start() {
  {
    std::lock_guard lock(impl_->mu);
    if (impl_->started) return {};
    impl_->started = true;
    impl_->stopping = false;
  }
  std::string error = impl_->connect_now();
  if (!error.empty()) {
    std::lock_guard lock(impl_->mu);
    impl_->last_error = error;
    error += " (retrying in the background)";
  }
  impl_->thread = std::thread([this, ok = error.empty()] { impl_->run(ok); });
  return error;
}

void MqttClient::stop() {
  {
    std::lock_guard lock(impl_->mu);
    if (!impl_->started) return;
    impl_->started = false;
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
  // What was queued last (a vehicle's "online": false) goes out before the DISCONNECT.
  if (connected_) {
    mosquitto_disconnect(impl_->mosq);
    for (int i = 0; i < 10 && mosquitto_loop(impl_->mosq, 20, 1) == MOSQ_ERR_SUCCESS; ++i) {
    }
  }
  connected_ = false;
}

void MqttClient::subscribe(const std::string& pattern, int qos) {
  {
    std::lock_guard lock(impl_->mu);
    impl_->subscriptions.emplace_back(pattern, qos);
  }
  if (connected_) mosquitto_subscribe(impl_->mosq, nullptr, pattern.c_str(), qos);
}

bool MqttClient::publish(const std::string& topic, std::string_view payload, int qos, bool retain) {
  if (!connected_) return false;
  const int rc = mosquitto_publish(impl_->mosq, nullptr, topic.c_str(), static_cast<int>(payload.size()), payload.data(),
                                   qos, retain);
  return rc == MOSQ_ERR_SUCCESS;
}

std::string MqttClient::last_error() const {
  std::lock_guard lock(impl_->mu);
  return impl_->last_error;
}

std::string vehicle_topic(std::string_view vehicle, std::string_view leaf) {
  std::string out = "gannet/";
  out += vehicle;
  out += '/';
  out += leaf;
  return out;
}

std::optional<std::pair<std::string, std::string>> split_vehicle_topic(std::string_view topic) {
  constexpr std::string_view kPrefix = "gannet/";
  if (topic.rfind(kPrefix, 0) != 0) return std::nullopt;
  topic.remove_prefix(kPrefix.size());
  const auto slash = topic.find('/');
  if (slash == std::string_view::npos || slash == 0 || slash + 1 == topic.size()) return std::nullopt;
  return std::make_pair(std::string(topic.substr(0, slash)), std::string(topic.substr(slash + 1)));
}

bool valid_topic_level(std::string_view name) noexcept {
  return !name.empty() && name.find_first_of("/+#") == std::string_view::npos;
}

}  // namespace gannet::web
