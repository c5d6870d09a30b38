#include "gannet/web/live_hub.hpp"

#include <boost/asio/post.hpp>

#include <algorithm>
#include <cmath>
#include <utility>

#include "gannet/web/json_body.hpp"
#include "gannet/web/json_views.hpp"

namespace gannet::web {

namespace net = boost::asio;
using nlohmann::json;

namespace {

std::int64_t wall_ms_now() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

json run_or_null(const std::optional<std::int64_t>& run) { return run ? json(*run) : json(nullptr); }

// A state message; `t` is the mission time the state is known at (that of the view's latest
// telemetry), so a client can tell older telemetry from newer and never let it undo the state.
json state_message(const LiveView& v, const std::optional<std::int64_t>& run) {
  json m{{"type", "state"}, {"run", run_or_null(run)}, {"state", v.state}, {"plan_id", v.plan_id}, {"paused", v.paused}};
  if (v.telemetry.is_object() && v.telemetry.contains("t") && v.telemetry["t"].is_number()) m["t"] = v.telemetry["t"];
  return m;
}

std::shared_ptr<const std::string> shared_text(const json& j) {
  return std::make_shared<const std::string>(j.dump(-1, ' ', false, json::error_handler_t::replace));
}

}  // namespace

std::string event_message(std::int64_t run, const storage::EventRecord& e) {
  json j = event_json(e);
  j["type"] = "event";
  j["run"] = run;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

LiveHub::LiveHub(net::any_io_executor executor, std::shared_ptr<const LiveSource> source, LiveHubOptions options)
    : strand_(net::make_strand(executor)), timer_(strand_), source_(std::move(source)), options_(options) {}

void LiveHub::start() {
  net::post(strand_, [self = shared_from_this()] {
    self->tick();
    self->schedule();
  });
}

void LiveHub::stop() {
  net::post(strand_, [self = shared_from_this()] {
    self->stopped_ = true;
    self->timer_.cancel();
    self->clients_.clear();
    self->client_count_ = 0;
  });
}

void LiveHub::schedule() {
  if (stopped_) return;
  timer_.expires_after(options_.poll_period);
  timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (ec || self->stopped_) return;
    self->tick();
    self->schedule();
  });
}

void LiveHub::on_open(const std::shared_ptr<WsConnection>& client) {
  net::post(strand_, [self = shared_from_this(), client] {
    if (self->stopped_) return client->close("server shutting down");
    // Poll first so that hello and the live cursor agree with what the source has right now.
    const LiveView v = self->source_->view();
    Client c;
    c.conn = client;
    c.run = v.run;
    // Without a subscribe: the current run, live from the next event.
    c.cursor = v.run ? v.last_seq : 0;
    c.rate_hz = self->options_.default_rate_hz;
    c.next_telemetry = std::chrono::steady_clock::now();
    client->send_reliable(shared_text(
        {{"type", "hello"}, {"vehicle", v.vehicle}, {"run", run_or_null(v.run)}, {"last_seq", v.last_seq}, {"state", v.state}}));
    self->clients_[client->id()] = std::move(c);
    self->client_count_ = self->clients_.size();
  });
}

void LiveHub::on_message(const std::shared_ptr<WsConnection>& client, std::string text) {
  net::post(strand_, [self = shared_from_this(), client, text = std::move(text)] {
    auto it = self->clients_.find(client->id());
    if (it == self->clients_.end()) return;
    auto parsed = parse_json_body(text, kDefaultJsonDepth);
    if (std::holds_alternative<Response>(parsed)) {
      client->send_reliable(shared_text({{"type", "error"}, {"code", "bad_json"}, {"message", "message is not valid JSON"}}));
      return;
    }
    self->subscribe(it->second, std::get<json>(parsed));
  });
}

void LiveHub::subscribe(Client& c, const json& msg) {
  auto error = [&](const std::string& message) {
    c.conn->send_reliable(shared_text({{"type", "error"}, {"code", "bad_json"}, {"message", message}}));
  };
  if (!msg.is_object() || !msg.contains("type") || !msg["type"].is_string()) return error("expected {\"type\": ...}");
  if (msg["type"] != "subscribe") return error("unknown message type " + msg["type"].dump());
  std::optional<std::int64_t> run = c.run;
  std::uint64_t after = c.cursor;
  double rate = c.rate_hz;
  if (msg.contains("run") && !msg["run"].is_null()) {
    if (!msg["run"].is_number_integer() || msg["run"].get<std::int64_t>() < 1) return error("run must be a run id");
    run = msg["run"].get<std::int64_t>();
    after = 0;
  }
  if (msg.contains("after")) {
    if (!msg["after"].is_number_unsigned()) return error("after must be an unsigned integer");
    after = msg["after"].get<std::uint64_t>();
  }
  if (msg.contains("rate_hz")) {
    if (!msg["rate_hz"].is_number()) return error("rate_hz must be a number");
    rate = msg["rate_hz"].get<double>();
    if (!(rate > 0 && rate <= options_.max_rate_hz)) return error("rate_hz must be in (0, 50]");
  }
  c.run = run;
  c.cursor = after;
  c.rate_hz = rate;
  c.next_telemetry = std::chrono::steady_clock::now();
  replay(c);
}

void LiveHub::on_close(const std::shared_ptr<WsConnection>& client) {
  net::post(strand_, [self = shared_from_this(), id = client->id()] {
    self->clients_.erase(id);
    self->client_count_ = self->clients_.size();
  });
}

void LiveHub::send_state(const LiveView& v) {
  const auto payload = shared_text(state_message(v, v.run));
  for (auto& [id, c] : clients_) c.conn->send_reliable(payload);
}

void LiveHub::deliver_live(std::int64_t run, std::uint64_t up_to) {
  while (live_seq_ < up_to) {
    const auto events = source_->events_after(run, live_seq_, 1000);
    if (events.empty() || events.back().seq <= live_seq_) break;  // nothing new (yet)
    for (const auto& e : events) {
      if (e.seq <= live_seq_) continue;
      std::shared_ptr<const std::string> payload;
      for (auto& [id, c] : clients_) {
        // At the live edge (or asked to start between the previous event and this one).
        if (c.run != run || c.cursor < live_seq_ || c.cursor >= e.seq) continue;
        if (!payload) payload = std::make_shared<const std::string>(event_message(run, e));
        c.conn->send_reliable(payload);
        c.cursor = e.seq;
      }
      live_seq_ = e.seq;
    }
  }
}

void LiveHub::replay(Client& c) {
  if (!c.run) return;
  const bool on_live = c.run == live_run_;
  if (on_live && c.cursor >= live_seq_) return;  // at the live edge: deliver_live feeds it
  const std::size_t queued = c.conn->queued();
  if (queued >= options_.replay_window) return;
  const auto events = source_->events_after(*c.run, c.cursor, options_.replay_window - queued);
  for (const auto& e : events) {
    if (on_live && e.seq > live_seq_) break;  // the rest comes live, in order
    c.conn->send_reliable(std::make_shared<const std::string>(event_message(*c.run, e)));
    c.cursor = e.seq;
  }
  if (events.empty() && !on_live && live_run_) {
    // Done with a finished run: follow the live one from its start.
    c.run = live_run_;
    c.cursor = 0;
    c.conn->send_reliable(shared_text(state_message(last_, live_run_)));
  }
}

void LiveHub::tick() {
  const LiveView v = source_->view();
  if (v.run != live_run_) {
    // Finish the old run for the clients at its edge, then move them to the new run.
    if (live_run_) deliver_live(*live_run_, ~0ull);
    const auto old_run = live_run_;
    const auto old_seq = live_seq_;
    live_run_ = v.run;
    live_seq_ = 0;
    for (auto& [id, c] : clients_) {
      if (!c.run || (c.run == old_run && c.cursor >= old_seq)) {
        c.run = v.run;
        c.cursor = 0;
      }
    }
  }
  if (!have_last_ || v.run != last_.run || v.state != last_.state || v.paused != last_.paused) {
    if (have_last_) send_state(v);
  }
  last_ = v;
  have_last_ = true;
  if (live_run_ && v.last_seq > live_seq_) deliver_live(*live_run_, v.last_seq);
  for (auto& [id, c] : clients_) replay(c);

  if (v.telemetry.is_null() || clients_.empty()) return;
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, c] : clients_) {
    if (now < c.next_telemetry) continue;
    if (!telemetry_ || telemetry_generation_ != v.generation) {
      json t = v.telemetry;
      t["type"] = "telemetry";
      t["run"] = run_or_null(v.run);
      t["wall_ms"] = wall_ms_now();
      telemetry_ = shared_text(t);
      telemetry_generation_ = v.generation;
    }
    c.conn->send_telemetry(telemetry_);
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / c.rate_hz));
    c.next_telemetry += period;
    if (c.next_telemetry < now) c.next_telemetry = now + period;
  }
}

}  // namespace gannet::web
