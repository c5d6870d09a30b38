#include "gannet/web/shore_broker.hpp"

#include <unistd.h>

#include <boost/asio/error.hpp>

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "gannet/web/auth.hpp"

namespace gannet::web {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

class BrokerChannel;

}  // namespace

struct ShoreBroker::Impl : std::enable_shared_from_this<ShoreBroker::Impl> {
  Shore& shore;
  ShoreBrokerOptions options;
  std::unique_ptr<MqttClient> client;

  std::mutex mu;
  std::condition_variable replies_cv;
  std::map<std::string, json> statuses;                   ///< latest status of each vehicle seen
  std::map<std::string, std::set<BrokerChannel*>> live;  ///< open link streams by vehicle
  std::map<std::string, std::optional<json>> replies;    ///< requests in flight by id
  std::uint64_t next_id = 1;
  std::set<std::string> known;  ///< vehicles handed to the shore

  Impl(Shore& s, ShoreBrokerOptions o) : shore(s), options(std::move(o)) {
    if (options.mqtt.client_id.empty()) {
      std::random_device rd;
      options.mqtt.client_id = "gannet-shore-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 100000);
    }
  }

  void on_message(const MqttMessage& m);
  void on_connection(bool up);
  HttpResult request(const std::string& vehicle, std::string_view method, std::string_view target, std::string body);
};

namespace {

/// One link session's view of a vehicle on the broker.
class BrokerChannel final : public VehicleChannel {
 public:
  BrokerChannel(std::shared_ptr<ShoreBroker::Impl> broker, std::string vehicle)
      : broker_(std::move(broker)), vehicle_(std::move(vehicle)) {}
  ~BrokerChannel() override {
    std::lock_guard lock(broker_->mu);
    auto it = broker_->live.find(vehicle_);
    if (it != broker_->live.end()) it->second.erase(this);
  }

  boost::system::error_code connect() override {
    const auto deadline = Clock::now() + broker_->options.connect_timeout;
    std::unique_lock lock(broker_->mu);
    while (!(broker_->client->connected() && broker_->statuses.count(vehicle_))) {
      if (Clock::now() >= deadline) return boost::asio::error::not_connected;
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      lock.lock();
    }
    const json& s = broker_->statuses[vehicle_];
    queue_.push_back(json{{"type", "hello"},
                          {"vehicle", s.value("vehicle", vehicle_)},
                          {"run", s.contains("run") ? s["run"] : json(nullptr)},
                          {"last_seq", s.value("last_seq", std::uint64_t{0})},
                          {"state", s.value("state", "unknown")}}
                         .dump());
    remember(s);
    broker_->live[vehicle_].insert(this);
    return {};
  }

  boost::system::error_code read_for(std::string& text, std::chrono::milliseconds timeout) override {
    std::unique_lock lock(broker_->mu);
    cv_.wait_for(lock, timeout, [this] { return broken_ || !queue_.empty(); });
    if (!queue_.empty()) {
      text = std::move(queue_.front());
      queue_.pop_front();
      return {};
    }
    if (broken_) return boost::asio::error::connection_aborted;
    return boost::asio::error::would_block;
  }

  // The broker stream cannot replay: gaps are fetched by the link over cmd.
  boost::system::error_code write(std::string_view) override { return {}; }

  HttpResult request(std::string_view method, std::string_view target, std::string body) override {
    return broker_->request(vehicle_, method, target, std::move(body));
  }

  // Called with broker_->mu held.
  void push(std::string text) {
    if (broken_) return;
    if (queue_.size() >= broker_->options.queue_limit) {
      broken_ = true;  // the link resynchronises from the vehicle's log
    } else {
      queue_.push_back(std::move(text));
    }
    cv_.notify_all();
  }
  void status(const json& s) {
    const json run = s.contains("run") ? s["run"] : json(nullptr);
    const std::string state = s.value("state", "unknown");
    const bool paused = s.value("paused", false);
    if (run == run_ && state == state_ && paused == paused_) return;
    json m{{"type", "state"}, {"run", run}, {"state", state}, {"paused", paused}};
    if (s.contains("plan_id") && s["plan_id"].is_string()) m["plan_id"] = s["plan_id"];
    if (s.contains("t") && s["t"].is_number()) m["t"] = s["t"];
    remember(s);
    push(m.dump());
  }
  void broken() {
    broken_ = true;
    cv_.notify_all();
  }

 private:
  void remember(const json& s) {
    run_ = s.contains("run") ? s["run"] : json(nullptr);
    state_ = s.value("state", "unknown");
    paused_ = s.value("paused", false);
  }

  std::shared_ptr<ShoreBroker::Impl> broker_;
  std::string vehicle_;
  // Guarded by broker_->mu.
  std::condition_variable cv_;
  std::deque<std::string> queue_;
  bool broken_ = false;
  json run_;
  std::string state_;
  bool paused_ = false;
};

}  // namespace

void ShoreBroker::Impl::on_message(const MqttMessage& m) {
  const auto parts = split_vehicle_topic(m.topic);
  if (!parts) return;
  const std::string vehicle = parts->first;
  const std::string leaf = parts->second;
  if (!valid_topic_level(vehicle)) return;
  if (leaf == "cmd/reply") {
    auto reply = json::parse(m.payload, nullptr, false);
    if (!reply.is_object() || !reply.contains("id") || !reply["id"].is_string()) return;
    std::lock_guard lock(mu);
    auto it = replies.find(reply["id"].get<std::string>());
    if (it == replies.end()) return;  // another shore's, or one we gave up on
    it->second = std::move(reply);
    replies_cv.notify_all();
    return;
  }
  bool discovered = false;
  {
    std::lock_guard lock(mu);
    if (leaf == "status") {
      auto s = json::parse(m.payload, nullptr, false);
      if (!s.is_object()) return;
      statuses[vehicle] = s;
      if (auto it = live.find(vehicle); it != live.end())
        for (auto* c : it->second) c->status(s);
      discovered = known.insert(vehicle).second;
    } else if (leaf == "events" || leaf == "telemetry") {
      if (auto it = live.find(vehicle); it != live.end())
        for (auto* c : it->second) c->push(m.payload);
    }
  }
  if (discovered) {
    std::weak_ptr<Impl> weak = shared_from_this();
    const std::string where = options.mqtt.url.str() + "/gannet/" + vehicle;
    shore.add_vehicle(vehicle, where, [weak, vehicle]() -> std::unique_ptr<VehicleChannel> {
      auto self = weak.lock();
      if (!self) throw std::runtime_error("the shore's broker link is gone");
      return std::make_unique<BrokerChannel>(self, vehicle);
    });
  }
}

void ShoreBroker::Impl::on_connection(bool up) {
  if (up) return;
  // Whatever was in flight is lost: every link resynchronises from its vehicle's log.
  std::lock_guard lock(mu);
  for (auto& [vehicle, channels] : live)
    for (auto* c : channels) c->broken();
  replies_cv.notify_all();
}

HttpResult ShoreBroker::Impl::request(const std::string& vehicle, std::string_view method, std::string_view target,
                                      std::string body) {
  HttpResult out;
  std::string id;
  {
    std::lock_guard lock(mu);
    id = options.mqtt.client_id + "-" + std::to_string(next_id++);
    replies[id] = std::nullopt;
  }
  json cmd{{"id", id}, {"method", std::string(method)}, {"target", std::string(target)}, {"from", options.mqtt.client_id}};
  if (!options.token.empty()) cmd["token"] = options.token;
  if (!body.empty()) {
    auto parsed = json::parse(body, nullptr, false);
    cmd["body"] = parsed.is_discarded() ? json(body) : std::move(parsed);
  }
  if (!client->publish(vehicle_topic(vehicle, "cmd"), cmd.dump(), 1, false)) {
    std::lock_guard lock(mu);
    replies.erase(id);
    out.error = boost::asio::error::not_connected;
    return out;
  }
  std::unique_lock lock(mu);
  const bool answered = replies_cv.wait_for(lock, options.request_timeout, [&] {
    return replies[id].has_value() || !client->connected();
  });
  auto reply = std::move(replies[id]);
  replies.erase(id);
  lock.unlock();
  if (!answered || !reply) {
    out.error = client->connected() ? boost::asio::error::timed_out : boost::asio::error::not_connected;
    return out;
  }
  out.status = reply->value("status", 0u);
  const json& b = (*reply)["body"];
  out.body = b.is_string() ? b.get<std::string>() : b.dump();
  out.content_type = "application/json";
  return out;
}

ShoreBroker::ShoreBroker(Shore& shore, ShoreBrokerOptions options)
    : impl_(std::make_shared<Impl>(shore, std::move(options))) {
  Impl* self = impl_.get();
  impl_->client = std::make_unique<MqttClient>(
      impl_->options.mqtt, [self](const MqttMessage& m) { self->on_message(m); },
      [self](bool up) { self->on_connection(up); });
  impl_->client->subscribe("gannet/+/status", 1);
  impl_->client->subscribe("gannet/+/events", 1);
  impl_->client->subscribe("gannet/+/telemetry", 0);
  impl_->client->subscribe("gannet/+/cmd/reply", 1);
}

ShoreBroker::~ShoreBroker() { stop(); }

std::string ShoreBroker::start() { return impl_->client->start(); }

void ShoreBroker::stop() {
  impl_->client->stop();
  // Wake the links' sessions: their streams are gone.
  impl_->on_connection(false);
}

bool ShoreBroker::connected() const noexcept { return impl_->client->connected(); }

}  // namespace gannet::web
