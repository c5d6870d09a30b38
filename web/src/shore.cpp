#include "gannet/web/shore.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include <boost/asio/error.hpp>

#include "gannet/storage/database.hpp"
#include "gannet/web/json_body.hpp"
#include "gannet/web/json_views.hpp"
#include "gannet/web/track_export.hpp"

namespace gannet::web {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::int64_t wall_ms_now() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool ended(const std::string& outcome) { return outcome == "completed" || outcome == "aborted" || outcome == "failed"; }

// A double in a query string, exactly (JSON number formatting round-trips).
std::string exact(double v) { return json(v).dump(); }

// ---------------------------------------------------------------------------------------------
// The mirror: the shore's own run log. One connection behind a mutex; shore run ids map to
// (vehicle, vehicle run) through the run's config_json {"vehicle_run": N}.

class Mirror {
 public:
  explicit Mirror(const std::string& path) : db_(storage::Database::open(path, {storage::Durability::Normal, 5000})) {
    for (const auto& r : db_.runs()) {
      const auto cfg = json::parse(r.config_json, nullptr, false);
      if (cfg.is_object() && cfg.contains("vehicle_run") && cfg["vehicle_run"].is_number_integer())
        runs_[{r.vehicle, cfg["vehicle_run"].get<std::int64_t>()}] = r.id;
    }
  }

  std::optional<std::int64_t> shore_run(const std::string& vehicle, std::int64_t vrun) const {
    std::lock_guard lock(mu_);
    auto it = runs_.find({vehicle, vrun});
    if (it == runs_.end()) return std::nullopt;
    return it->second;
  }

  bool has_plan(const std::string& id) const {
    std::lock_guard lock(mu_);
    return db_.plan(id).has_value();
  }
  void put_plan(const storage::PlanRecord& p) {
    std::lock_guard lock(mu_);
    db_.put_plan(p);
  }
  std::optional<storage::PlanRecord> plan(const std::string& id) const {
    std::lock_guard lock(mu_);
    return db_.plan(id);
  }
  std::vector<storage::PlanRecord> plans() const {
    std::lock_guard lock(mu_);
    return db_.plans();
  }

  /// Creates the mirror of a vehicle run (its plan must be stored); returns its shore id.
  std::int64_t add_run(const std::string& vehicle, const json& vr) {
    std::lock_guard lock(mu_);
    const auto vrun = vr["run"].get<std::int64_t>();
    if (auto it = runs_.find({vehicle, vrun}); it != runs_.end()) return it->second;
    storage::RunRecord rec;
    rec.plan_hash = vr.value("plan_id", "");
    rec.vehicle = vehicle;
    rec.seed = vr.contains("seed") && vr["seed"].is_number_unsigned() ? vr["seed"].get<std::uint64_t>() : 0;
    rec.started_wall_ms = vr.value("started_wall_ms", std::int64_t{0});
    rec.config_json = json{{"vehicle_run", vrun}, {"vehicle_name", vr.value("vehicle", "")}}.dump();
    const auto id = db_.begin_run(rec);
    runs_[{vehicle, vrun}] = id;
    return id;
  }

  std::optional<storage::RunRecord> run(std::int64_t shore_run) const {
    std::lock_guard lock(mu_);
    return db_.run(shore_run);
  }

  void end_run(std::int64_t shore_run, const std::string& outcome, std::int64_t wall) {
    std::lock_guard lock(mu_);
    const auto r = db_.run(shore_run);
    if (r && r->outcome == "running") db_.end_run(shore_run, outcome, wall);
  }

  std::uint64_t last_seq(std::int64_t shore_run) const {
    std::lock_guard lock(mu_);
    return db_.last_seq(shore_run);
  }

  double last_telemetry_t(std::int64_t shore_run) const {
    std::lock_guard lock(mu_);
    double last = -kInf;
    double from = -kInf;
    while (true) {
      const auto page = db_.telemetry(shore_run, from, kInf, 10000);
      if (page.empty()) break;
      last = page.back().sim_time_s;
      if (page.size() < 10000) break;
      from = std::nextafter(last, kInf);
    }
    return last;
  }

  void append(std::int64_t shore_run, const std::vector<storage::EventRecord>& events,
              const std::vector<storage::TelemetryRecord>& telemetry) {
    std::lock_guard lock(mu_);
    db_.commit_batch(shore_run, events, telemetry, nullptr);
  }

  /// The vehicle's runs as the mirror has them, with vehicle run ids.
  std::vector<storage::RunRecord> runs(const std::string& vehicle) const {
    std::lock_guard lock(mu_);
    std::vector<storage::RunRecord> out;
    for (auto r : db_.runs()) {
      if (r.vehicle != vehicle) continue;
      const auto cfg = json::parse(r.config_json, nullptr, false);
      if (!cfg.is_object() || !cfg.contains("vehicle_run")) continue;
      r.id = cfg["vehicle_run"].get<std::int64_t>();
      out.push_back(std::move(r));
    }
    return out;
  }

  std::vector<storage::EventRecord> events_after(std::int64_t shore_run, std::uint64_t after, std::size_t limit) const {
    std::lock_guard lock(mu_);
    return db_.events_after(shore_run, after, limit);
  }

  std::vector<storage::TelemetryRecord> telemetry(std::int64_t shore_run, double from, double to, std::size_t limit) const {
    std::lock_guard lock(mu_);
    return db_.telemetry(shore_run, from, to, limit);
  }

 private:
  mutable std::mutex mu_;
  mutable storage::Database db_;
  std::map<std::pair<std::string, std::int64_t>, std::int64_t> runs_;
};

// ---------------------------------------------------------------------------------------------
// A vehicle reached directly: its /ws for the live stream and its REST API for reads.

class HttpChannel final : public VehicleChannel {
 public:
  HttpChannel(Url url, std::string token, const ShoreOptions& o)
      : url_(std::move(url)),
        token_(std::move(token)),
        from_(o.name),
        ws_(o.request_timeout, o.idle_timeout, o.vehicle_tls),
        http_(url_, token_, o.request_timeout, o.vehicle_tls) {}
  boost::system::error_code connect() override { return ws_.connect(url_, "/ws", token_); }
  boost::system::error_code read_for(std::string& text, std::chrono::milliseconds timeout) override {
    return ws_.read_for(text, timeout);
  }
  boost::system::error_code write(std::string_view text) override { return ws_.write(text); }
  HttpResult request(std::string_view method, std::string_view target, std::string body) override {
    // The vehicle logs each command with who sent it (two shores may command one fleet).
    return http_.request(method, target, std::move(body), {{"X-Gannet-From", from_}});
  }

 private:
  Url url_;
  std::string token_;
  std::string from_;
  WsClient ws_;
  HttpClient http_;
};

// ---------------------------------------------------------------------------------------------
// One vehicle link: its thread, its live view for the shore's /ws, and its cached status.

class Link final : public LiveSource {
 public:
  Link(std::string name, std::string where, ChannelFactory channels, const ShoreOptions& options, Mirror& mirror)
      : name_(std::move(name)), where_(std::move(where)), channels_(std::move(channels)), options_(options), mirror_(mirror) {}

  void start() { thread_ = std::thread([this] { run(); }); }
  void stop() {
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  const std::string& name() const { return name_; }

  /// Why commands to this vehicle are refused by the shore itself (empty: they are forwarded).
  void refuse_commands(std::string why) { refusal_ = std::move(why); }
  const std::string& command_refusal() const { return refusal_; }

  /// A request of the vehicle's API on a channel of its own (the shore's forwarded commands).
  HttpResult request(const std::string& method, const std::string& target, const std::string& body) {
    auto channel = channels_();
    return channel->request(method, target, body);
  }

  LinkStatus status() const {
    std::lock_guard lock(mu_);
    LinkStatus s;
    s.name = name_;
    s.url = where_;
    s.up = up_;
    s.run = run_;
    s.state = state_;
    s.last_seq = committed_seq_;
    s.connects = connects_;
    s.error = last_error_;
    return s;
  }

  json status_json() const {
    std::lock_guard lock(mu_);
    json s = status_.is_object() ? status_ : json{{"vehicle", name_}, {"state", state_}, {"run", nullptr}};
    // The state is the newest the link knows, which may be newer than the last poll.
    s["state"] = state_;
    s["paused"] = paused_;
    s["link"] = up_ ? "up" : "down";
    return s;
  }

  json geometry(const std::string& plan_id) const {
    std::lock_guard lock(mu_);
    auto it = geometry_.find(plan_id);
    return it == geometry_.end() ? json(nullptr) : it->second;
  }
  std::set<std::string> plan_ids() const {
    std::lock_guard lock(mu_);
    return plan_ids_;
  }

  // LiveSource (shore /ws?vehicle=NAME)
  LiveView view() const override {
    std::lock_guard lock(mu_);
    LiveView v;
    v.vehicle = name_;
    v.state = state_;
    v.run = run_;
    v.plan_id = plan_id_;
    v.last_seq = committed_seq_;
    v.paused = paused_;
    v.generation = generation_;
    v.telemetry = telemetry_;
    if (v.telemetry.is_object()) {
      // The latest sample may predate a state change the vehicle reported after it.
      v.telemetry["state"] = state_;
      v.telemetry["paused"] = paused_;
    }
    return v;
  }
  std::vector<storage::EventRecord> events_after(std::int64_t vrun, std::uint64_t after, std::size_t limit) const override {
    const auto sr = mirror_.shore_run(name_, vrun);
    if (!sr) return {};
    return mirror_.events_after(*sr, after, limit);
  }

 private:
  void run() {
    auto backoff = options_.retry_min;
    while (true) {
      {
        std::lock_guard lock(mu_);
        if (stopping_) return;
      }
      const bool was_up = session();
      {
        std::lock_guard lock(mu_);
        if (up_ && !stopping_) std::fprintf(stderr, "gannet shore: link to %s down, retrying\n", name_.c_str());
        up_ = false;
        ++generation_;
      }
      if (was_up) backoff = options_.retry_min;
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, backoff, [this] { return stopping_; });
      backoff = std::min(backoff * 2, options_.retry_max);
    }
  }

  bool stopping() const {
    std::lock_guard lock(mu_);
    return stopping_;
  }

  bool fail(std::string why) {
    std::lock_guard lock(mu_);
    last_error_ = std::move(why);
    return false;
  }

  // One connection, until it fails or the shore stops. True if it got up.
  bool session() {
    const auto channel = channels_();
    VehicleChannel& ws = *channel;
    VehicleChannel& http = *channel;
    if (auto ec = ws.connect()) return fail("connect: " + ec.message());
    std::string text;
    if (auto ec = ws.read_for(text, options_.request_timeout)) return fail("no hello: " + ec.message());
    const auto hello = json::parse(text, nullptr, false);
    if (!hello.is_object() || hello.value("type", "") != "hello") return fail("no hello from the vehicle");
    // What the live stream will not replay: every run's events and telemetry since the mirror's
    // last, by HTTP, before subscribing from there.
    if (!catch_up_all(http)) return fail(error_.empty() ? "fetching the missed log failed" : error_);
    std::optional<std::int64_t> current;
    if (hello["run"].is_number_integer()) current = hello["run"].get<std::int64_t>();
    json sub = {{"type", "subscribe"}, {"rate_hz", options_.telemetry_rate_hz}};
    if (current) {
      const auto sr = mirror_.shore_run(name_, *current);
      if (!sr) return false;
      sub["run"] = *current;
      sub["after"] = last_seq(*sr);
    }
    if (ws.write(sub.dump())) return false;
    {
      std::lock_guard lock(mu_);
      up_ = true;
      last_error_.clear();
      error_.clear();
      ++connects_;
      if (run_ != current) state_t_ = -std::numeric_limits<double>::infinity();
      run_ = current;
      state_ = hello.value("state", "unknown");
      ++generation_;
    }
    refresh_status(http);
    auto last_flush = Clock::now();
    auto last_status = Clock::now();
    while (!stopping()) {
      const auto ec = ws.read_for(text, std::chrono::milliseconds(100));
      if (ec && ec != boost::asio::error::would_block) {
        flush();
        return true;
      }
      if (!ec) {
        const auto msg = json::parse(text, nullptr, false);
        if (msg.is_object() && !handle(http, msg)) {
          flush();
          return true;
        }
      }
      const auto now = Clock::now();
      if (now - last_flush > std::chrono::milliseconds(100) || pending_count_ > 500) {
        if (!flush()) return true;
        last_flush = now;
      }
      if (now - last_status > std::chrono::seconds(1)) {
        refresh_status(http);
        // The shore is the vehicle's operator link: keep it alive (limits.link_timeout_s).
        // (Refused, harmlessly, by a vehicle whose token the shore does not hold.)
        (void)http.request("POST", "/api/heartbeat", "{}");
        last_status = now;
      }
    }
    flush();
    return true;
  }

  // Fetches GET /api/status into the cache; on a finished run, the runs' outcomes too.
  void refresh_status(VehicleChannel& http) {
    const auto r = http.get("/api/status");
    if (!r.ok()) return;
    auto s = json::parse(r.body, nullptr, false);
    if (!s.is_object()) return;
    std::lock_guard lock(mu_);
    status_ = std::move(s);
    // A poll answered before a state change the stream has already reported must not undo it:
    // its state is taken only when it is of another run or newer in mission time, and never
    // takes an ended run back to running.
    std::optional<std::int64_t> srun;
    if (status_["run"].is_number_integer()) srun = status_["run"].get<std::int64_t>();
    const double t = status_["t"].is_number() ? status_["t"].get<double>() : -std::numeric_limits<double>::infinity();
    const std::string polled = status_.value("state", state_);
    if (srun != run_ || (t > state_t_ && !(ended(state_) && !ended(polled)))) {
      state_ = polled;
      paused_ = status_.value("paused", false);
      if (srun == run_) state_t_ = t;
    }
    if (status_["plan_id"].is_string()) plan_id_ = status_["plan_id"].get<std::string>();
    ++generation_;
  }

  std::uint64_t last_seq(std::int64_t sr) {
    auto it = last_seq_.find(sr);
    if (it == last_seq_.end()) it = last_seq_.emplace(sr, mirror_.last_seq(sr)).first;
    return it->second;
  }
  double last_t(std::int64_t sr) {
    auto it = last_t_.find(sr);
    if (it == last_t_.end()) it = last_t_.emplace(sr, mirror_.last_telemetry_t(sr)).first;
    return it->second;
  }

  bool store_plan(VehicleChannel& http, const std::string& id) {
    {
      std::lock_guard lock(mu_);
      if (geometry_.count(id) && mirror_.has_plan(id)) return true;
    }
    const auto r = http.get("/api/plans/" + id);
    if (!r.ok()) return mirror_.has_plan(id);
    const auto p = json::parse(r.body, nullptr, false);
    if (!p.is_object()) return false;
    mirror_.put_plan({id, p.value("name", ""), p["plan"].is_string() ? p["plan"].get<std::string>() : p["plan"].dump(), "",
                      p.value("stored_wall_ms", std::int64_t{0})});
    std::lock_guard lock(mu_);
    geometry_[id] = p.value("geometry", json(nullptr));
    plan_ids_.insert(id);
    return true;
  }

  // The shore run for a vehicle run, creating it (and fetching its plan) when new.
  std::optional<std::int64_t> ensure_run(VehicleChannel& http, const json& vr) {
    if (!vr.is_object() || !vr["run"].is_number_integer()) return std::nullopt;
    const auto vrun = vr["run"].get<std::int64_t>();
    const std::string plan_id = vr.value("plan_id", "");
    if (auto sr = mirror_.shore_run(name_, vrun)) {
      // Never merge two logs: the vehicle's run N must be the one the mirror holds as N (not
      // a run of a vehicle whose database was replaced).
      const auto rec = mirror_.run(*sr);
      if (rec && (rec->plan_hash != plan_id || rec->started_wall_ms != vr.value("started_wall_ms", std::int64_t{0}))) {
        error_ = "the vehicle's run " + std::to_string(vrun) + " is not the mirror's run " + std::to_string(vrun) +
                 " (another vehicle database?)";
        if (mismatched_.insert(vrun).second)
          std::fprintf(stderr,
                       "gannet shore: %s: the vehicle's run %lld is not the run %lld of the mirror (another vehicle "
                       "database?); not mirroring it: use another --db or --vehicle name\n",
                       name_.c_str(), static_cast<long long>(vrun), static_cast<long long>(vrun));
        return std::nullopt;
      }
      return sr;
    }
    if (!store_plan(http, plan_id)) return std::nullopt;
    return mirror_.add_run(name_, vr);
  }

  std::optional<std::int64_t> ensure_run_by_id(VehicleChannel& http, std::int64_t vrun) {
    if (auto sr = mirror_.shore_run(name_, vrun)) return sr;
    const auto r = http.get("/api/runs");
    if (!r.ok()) return std::nullopt;
    const auto runs = json::parse(r.body, nullptr, false);
    if (!runs.is_object() || !runs["runs"].is_array()) return std::nullopt;
    for (const auto& vr : runs["runs"]) {
      if (vr.value("run", std::int64_t{-1}) == vrun) return ensure_run(http, vr);
    }
    return std::nullopt;
  }

  bool catch_up_all(VehicleChannel& http) {
    const auto plans = http.get("/api/plans");
    if (!plans.ok()) return false;
    const auto pj = json::parse(plans.body, nullptr, false);
    if (pj.is_object() && pj["plans"].is_array()) {
      for (const auto& p : pj["plans"]) {
        if (p["plan_id"].is_string() && !store_plan(http, p["plan_id"].get<std::string>())) return false;
      }
    }
    const auto r = http.get("/api/runs");
    if (!r.ok()) return false;
    const auto runs = json::parse(r.body, nullptr, false);
    if (!runs.is_object() || !runs["runs"].is_array()) return false;
    for (const auto& vr : runs["runs"]) {
      const auto sr = ensure_run(http, vr);
      if (!sr) return false;
      if (!catch_up_run(http, vr["run"].get<std::int64_t>(), *sr)) return false;
      const std::string outcome = vr.value("outcome", "running");
      if (ended(outcome)) mirror_.end_run(*sr, outcome, vr.value("ended_wall_ms", wall_ms_now()));
    }
    return true;
  }

  // Everything of a run after the mirror's last seq and telemetry time, by HTTP.
  bool catch_up_run(VehicleChannel& http, std::int64_t vrun, std::int64_t sr) {
    if (!flush()) return false;
    const std::string base = "/api/runs/" + std::to_string(vrun);
    while (true) {
      const auto after = last_seq(sr);
      const auto r = http.get(base + "/events?after=" + std::to_string(after) + "&limit=1000");
      if (!r.ok()) return false;
      const auto j = json::parse(r.body, nullptr, false);
      if (!j.is_object() || !j["events"].is_array()) return false;
      for (const auto& ej : j["events"]) add_event(sr, ej);
      if (!flush()) return false;
      if (!j.value("more", false) || j["events"].empty()) break;
    }
    while (true) {
      const double from = last_t(sr);
      std::string target = base + "/telemetry?limit=10000";
      if (std::isfinite(from)) target += "&from=" + exact(std::nextafter(from, kInf));
      const auto r = http.get(target);
      if (!r.ok()) return false;
      const auto j = json::parse(r.body, nullptr, false);
      if (!j.is_object() || !j["telemetry"].is_array()) return false;
      for (const auto& tj : j["telemetry"]) add_telemetry(sr, tj);
      if (!flush()) return false;
      if (!j.value("more", false) || j["telemetry"].empty()) break;
    }
    return true;
  }

  // Queues an event if it is the next one of the run; false if it leaves a gap.
  bool add_event(std::int64_t sr, const json& ej) {
    const auto e = event_from_json(ej);
    if (!e) return true;
    const auto last = last_seq(sr);
    if (e->seq <= last) return true;  // already mirrored (a replay overlapping the fetch)
    if (e->seq != last + 1) return false;
    pending_events_[sr].push_back(*e);
    last_seq_[sr] = e->seq;
    ++pending_count_;
    return true;
  }

  void add_telemetry(std::int64_t sr, const json& tj) {
    const auto t = telemetry_from_json(tj);
    if (!t || !(t->sim_time_s > last_t(sr))) return;
    pending_telemetry_[sr].push_back(*t);
    last_t_[sr] = t->sim_time_s;
    ++pending_count_;
  }

  bool flush() {
    bool ok = true;
    std::set<std::int64_t> runs;
    for (const auto& [sr, v] : pending_events_) runs.insert(sr);
    for (const auto& [sr, v] : pending_telemetry_) runs.insert(sr);
    for (const auto sr : runs) {
      try {
        mirror_.append(sr, pending_events_[sr], pending_telemetry_[sr]);
      } catch (const std::exception& e) {
        // The mirror disagrees with what we thought it held: forget the cache, refetch.
        std::fprintf(stderr, "gannet shore: %s: mirror: %s\n", name_.c_str(), e.what());
        last_seq_.erase(sr);
        last_t_.erase(sr);
        ok = false;
      }
    }
    pending_events_.clear();
    pending_telemetry_.clear();
    pending_count_ = 0;
    std::lock_guard lock(mu_);
    if (run_) {
      if (auto sr = mirror_.shore_run(name_, *run_)) {
        const auto it = last_seq_.find(*sr);
        const auto seq = it == last_seq_.end() ? mirror_.last_seq(*sr) : it->second;
        if (seq != committed_seq_) {
          committed_seq_ = seq;
          ++generation_;
        }
      }
    }
    return ok;
  }

  bool handle(VehicleChannel& http, const json& msg) {
    const std::string type = msg.value("type", "");
    std::optional<std::int64_t> vrun;
    if (msg.contains("run") && msg["run"].is_number_integer()) vrun = msg["run"].get<std::int64_t>();
    if (type == "event" && vrun) {
      const auto sr = ensure_run_by_id(http, *vrun);
      if (!sr) return false;
      if (!add_event(*sr, msg)) {
        // A gap: fetch it (the stream then goes on; what the fetch already got is skipped).
        if (!catch_up_run(http, *vrun, *sr)) return false;
        add_event(*sr, msg);
      }
    } else if (type == "telemetry" && vrun) {
      const auto sr = ensure_run_by_id(http, *vrun);
      if (!sr) return false;
      add_telemetry(*sr, msg);
      json sample = msg;
      sample.erase("type");
      sample.erase("run");
      sample.erase("wall_ms");
      std::lock_guard lock(mu_);
      telemetry_ = std::move(sample);
      // Telemetry and state messages come in order on the stream; a sample is as new as its t.
      const double t = msg.contains("t") && msg["t"].is_number() ? msg["t"].get<double>()
                                                                  : -std::numeric_limits<double>::infinity();
      // A run that has ended does not run again: only a state message (or another run) moves
      // the state off completed or aborted.
      const std::string sampled = msg.contains("state") && msg["state"].is_string() ? msg["state"].get<std::string>() : state_;
      if (run_ != vrun || (t > state_t_ && !(ended(state_) && !ended(sampled)))) {
        state_ = sampled;
        paused_ = msg.value("paused", paused_);
        if (run_ == vrun) state_t_ = std::max(state_t_, t);
      }
      ++generation_;
    } else if (type == "state") {
      if (vrun && !ensure_run_by_id(http, *vrun)) return false;
      const std::string state = msg.value("state", "unknown");
      {
        std::lock_guard lock(mu_);
        if (run_ != vrun) {
          telemetry_ = nullptr;
          state_t_ = -std::numeric_limits<double>::infinity();
        }
        run_ = vrun;
        state_ = state;
        // Newest by definition: nothing timed at or before the latest sample may undo it.
        if (telemetry_.is_object() && telemetry_.contains("t") && telemetry_["t"].is_number())
          state_t_ = std::max(state_t_, telemetry_["t"].get<double>());
        if (msg.contains("t") && msg["t"].is_number()) state_t_ = std::max(state_t_, msg["t"].get<double>());
        paused_ = msg.value("paused", false);
        if (msg.contains("plan_id") && msg["plan_id"].is_string()) plan_id_ = msg["plan_id"].get<std::string>();
        ++generation_;
      }
      if (ended(state) && vrun) {
        // The run's outcome, once the vehicle has closed it.
        flush();
        const auto r = http.get("/api/runs");
        const auto runs = json::parse(r.ok() ? r.body : "{}", nullptr, false);
        if (runs.is_object() && runs["runs"].is_array()) {
          for (const auto& vr : runs["runs"]) {
            const std::string outcome = vr.value("outcome", "running");
            if (vr.value("run", std::int64_t{-1}) == *vrun && ended(outcome)) {
              if (auto sr = mirror_.shore_run(name_, *vrun))
                mirror_.end_run(*sr, outcome, vr.value("ended_wall_ms", wall_ms_now()));
            }
          }
        }
      }
      refresh_status(http);
    }
    return true;
  }

  std::string name_;
  std::string where_;  ///< the vehicle's URL, or the broker's
  ChannelFactory channels_;
  std::string refusal_;  ///< set before start(), read-only afterwards
  const ShoreOptions& options_;
  Mirror& mirror_;
  std::thread thread_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  bool up_ = false;
  std::string last_error_;
  std::uint64_t connects_ = 0;
  std::optional<std::int64_t> run_;
  std::string state_ = "unknown";
  /// Mission time (of run_) at which state_ is known to hold; older reports do not change it.
  double state_t_ = -std::numeric_limits<double>::infinity();
  std::string plan_id_;
  bool paused_ = false;
  std::uint64_t committed_seq_ = 0;
  std::uint64_t generation_ = 0;
  json telemetry_;
  json status_;
  std::map<std::string, json> geometry_;
  std::set<std::string> plan_ids_;

  // Link thread only.
  std::map<std::int64_t, std::uint64_t> last_seq_;
  std::map<std::int64_t, double> last_t_;
  std::map<std::int64_t, std::vector<storage::EventRecord>> pending_events_;
  std::map<std::int64_t, std::vector<storage::TelemetryRecord>> pending_telemetry_;
  std::size_t pending_count_ = 0;
  std::set<std::int64_t> mismatched_;
  std::string error_;  ///< why the last catch-up failed, if known
};

}  // namespace

// ---------------------------------------------------------------------------------------------

struct Shore::Impl {
  ShoreOptions options;
  Mirror mirror;
  std::unique_ptr<Server> server;
  mutable std::mutex mu;  ///< guards links and hubs (vehicles found on a broker are added while serving)
  std::vector<std::shared_ptr<Link>> links;
  std::map<std::string, std::shared_ptr<LiveHub>> hubs;  ///< after server: destroyed before its I/O context
  bool started = false;

  std::vector<std::shared_ptr<Link>> all_links() const {
    std::lock_guard lock(mu);
    return links;
  }
  bool add(std::string name, std::string where, ChannelFactory channels);

  explicit Impl(ShoreOptions o) : options(std::move(o)), mirror(options.db_path) {}

  std::shared_ptr<Link> find(const std::string& name) {
    std::lock_guard lock(mu);
    for (auto& l : links) {
      if (l->name() == name) return l;
    }
    return nullptr;
  }

  Router routes();
};

namespace {

Response forward(Link& link, const std::string& method, const std::string& target, const std::string& body,
                 bool command = false) {
  if (command && !link.command_refusal().empty()) return error_response(403, "insecure_link", link.command_refusal());
  auto r = link.request(method, target, body);
  if (r.error) return error_response(503, "unreachable", "vehicle " + link.name() + " is unreachable: " + r.error.message());
  Response out;
  out.status = r.status;
  out.body = std::move(r.body);
  out.content_type = r.content_type.empty() ? "application/json" : r.content_type;
  return out;
}

std::optional<std::int64_t> positive_id(const std::string& text) {
  auto id = parse_i64(text);
  if (!id || *id < 1) return std::nullopt;
  return id;
}

}  // namespace

Router Shore::Impl::routes() {
  Router r;
  Impl* self = this;
  auto link_of = [self](const Request& req) { return self->find(req.params.at("name")); };
  auto no_vehicle = [](const Request& req) { return error_response(404, "not_found", "no vehicle " + req.params.at("name")); };

  r.add("GET", "/api/vehicles", Access::Read, [self](const Request&) {
    json out = json::array();
    for (const auto& l : self->all_links()) {
      const auto s = l->status();
      json v{{"name", s.name}, {"url", s.url}, {"link", s.up ? "up" : "down"}, {"last_seq", s.last_seq},
             {"run", s.run ? json(*s.run) : json(nullptr)}, {"state", s.state},
             {"error", s.error.empty() ? json(nullptr) : json(s.error)}};
      // What the fleet map draws of each vehicle, from its last status (one request for all).
      const json st = l->status_json();
      const auto field = [&](const char* key) { return st.contains(key) ? st[key] : json(nullptr); };
      v["plan_id"] = field("plan_id");
      v["step"] = field("step");
      v["position"] = field("position");
      v["heading_deg"] = field("heading_deg");
      v["progress_pct"] = field("progress_pct");
      const json alarms = field("alarms");
      v["alarms"] = alarms.is_array() ? alarms.size() : 0;
      v["last_alarm"] = alarms.is_array() && !alarms.empty() ? alarms.back() : json(nullptr);
      out.push_back(std::move(v));
    }
    return json_response({{"vehicles", std::move(out)}});
  });

  r.add("GET", "/api/vehicles/{name}/status", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    return l ? json_response(l->status_json()) : no_vehicle(req);
  });

  r.add("GET", "/api/vehicles/{name}/plans", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    // Plans the vehicle listed while linked, and those its mirrored runs used.
    auto ids = l->plan_ids();
    for (const auto& run : self->mirror.runs(l->name())) ids.insert(run.plan_hash);
    json plans = json::array();
    for (const auto& p : self->mirror.plans()) {
      if (ids.count(p.hash)) plans.push_back({{"plan_id", p.hash}, {"name", p.name}, {"stored_wall_ms", p.stored_wall_ms}});
    }
    return json_response({{"plans", std::move(plans)}});
  });

  r.add("GET", "/api/vehicles/{name}/plans/{id}", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    const auto& id = req.params.at("id");
    const auto p = self->mirror.plan(id);
    if (!p) return error_response(404, "not_found", "no plan " + id);
    json plan = json::parse(p->plan_json, nullptr, false);
    if (plan.is_discarded()) plan = p->plan_json;
    return json_response({{"plan_id", p->hash}, {"name", p->name}, {"stored_wall_ms", p->stored_wall_ms},
                          {"plan", std::move(plan)}, {"geometry", l->geometry(id)}});
  });

  r.add("GET", "/api/vehicles/{name}/runs", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    json runs = json::array();
    for (const auto& run : self->mirror.runs(l->name())) runs.push_back(run_json(run));
    return json_response({{"runs", std::move(runs)}});
  });

  r.add("GET", "/api/vehicles/{name}/runs/{id}/events", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    const auto vrun = positive_id(req.params.at("id"));
    const auto sr = vrun ? self->mirror.shore_run(l->name(), *vrun) : std::nullopt;
    if (!sr) return error_response(404, "not_found", "no run " + req.params.at("id") + " in the mirror");
    const auto after = req.query_param("after") ? parse_u64(*req.query_param("after")) : std::optional<std::uint64_t>(0);
    auto limit = req.query_param("limit") ? parse_u64(*req.query_param("limit")) : std::optional<std::uint64_t>(1000);
    if (!after || !limit) return error_response(400, "bad_json", "after and limit must be unsigned integers");
    *limit = std::clamp<std::uint64_t>(*limit, 1, 10000);
    auto events = self->mirror.events_after(*sr, *after, static_cast<std::size_t>(*limit + 1));
    const bool more = events.size() > *limit;
    if (more) events.resize(static_cast<std::size_t>(*limit));
    json out = json::array();
    for (const auto& e : events) out.push_back(event_json(e));
    const auto last = std::max(events.empty() ? *after : events.back().seq, more ? 0 : self->mirror.last_seq(*sr));
    return json_response({{"run", *vrun}, {"events", std::move(out)}, {"last_seq", last}, {"more", more}});
  });

  r.add("GET", "/api/vehicles/{name}/runs/{id}/telemetry", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    const auto vrun = positive_id(req.params.at("id"));
    const auto sr = vrun ? self->mirror.shore_run(l->name(), *vrun) : std::nullopt;
    if (!sr) return error_response(404, "not_found", "no run " + req.params.at("id") + " in the mirror");
    const auto from = req.query_param("from") ? parse_double(*req.query_param("from")) : std::optional<double>(-kInf);
    const auto to = req.query_param("to") ? parse_double(*req.query_param("to")) : std::optional<double>(kInf);
    auto limit = req.query_param("limit") ? parse_u64(*req.query_param("limit")) : std::optional<std::uint64_t>(10000);
    if (!from || !to || !limit) return error_response(400, "bad_json", "from, to and limit must be numbers");
    *limit = std::clamp<std::uint64_t>(*limit, 1, 100000);
    auto rows = self->mirror.telemetry(*sr, *from, *to, static_cast<std::size_t>(*limit + 1));
    const bool more = rows.size() > *limit;
    if (more) rows.resize(static_cast<std::size_t>(*limit));
    json out = json::array();
    for (const auto& t : rows) out.push_back(telemetry_json(t));
    return json_response({{"run", *vrun}, {"telemetry", std::move(out)}, {"more", more}});
  });

  // The live marking is not mirrored: asked of the vehicle.
  r.add("GET", "/api/vehicles/{name}/net", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    return l ? forward(*l, "GET", "/api/net", "") : no_vehicle(req);
  });

  // The plan editor's routes and run exports are the vehicle's own: asked of it, with the query.
  auto query_of = [](const Request& req) {
    const auto q = req.target.find('?');
    return q == std::string::npos ? std::string() : req.target.substr(q);
  };
  r.add("GET", "/api/vehicles/{name}/primitives", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    return l ? forward(*l, "GET", "/api/primitives", "") : no_vehicle(req);
  });
  for (const char* what : {"check", "import"}) {
    r.add("POST", std::string("/api/vehicles/{name}/plans/") + what, Access::Read, [=](const Request& req) {
      const auto l = link_of(req);
      return l ? forward(*l, "POST", std::string("/api/plans/") + what + query_of(req), req.body)
               : no_vehicle(req);
    });
  }
  r.add("GET", "/api/vehicles/{name}/runs/{id}/export", Access::Read, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    const auto id = positive_id(req.params.at("id"));
    if (!id) return error_response(404, "not_found", "no run " + req.params.at("id"));
    const std::string run = std::to_string(*id);
    auto res = forward(*l, "GET", "/api/runs/" + run + "/export" + query_of(req), "");
    const auto format = parse_track_format(req.query_param("format").value_or("geojson"));
    if (res.status == 200 && format)
      res.headers.emplace_back("Content-Disposition", "attachment; filename=\"run-" + run + "." + track_extension(*format) + "\"");
    return res;
  });

  r.add("POST", "/api/vehicles/{name}/plans", Access::Command, [=](const Request& req) {
    const auto l = link_of(req);
    return l ? forward(*l, "POST", "/api/plans", req.body, true) : no_vehicle(req);
  });

  r.add("POST", "/api/vehicles/{name}/mission/{command}", Access::Command, [=](const Request& req) {
    const auto l = link_of(req);
    if (!l) return no_vehicle(req);
    const auto& c = req.params.at("command");
    if (c != "start" && c != "pause" && c != "resume" && c != "abort")
      return error_response(404, "not_found", "no mission command " + c);
    return forward(*l, "POST", "/api/mission/" + c, req.body, true);
  });
  return r;
}

Shore::Shore(ShoreOptions options) : impl_(std::make_shared<Impl>(std::move(options))) {
  auto& I = *impl_;
  Impl* self = impl_.get();
  I.server = std::make_unique<Server>(I.options.server, I.routes(), [self](const Request& req) -> std::shared_ptr<WsEndpoint> {
    if (req.path != "/ws") return nullptr;
    auto name = req.query_param("vehicle");
    std::lock_guard lock(self->mu);
    if (!name && self->hubs.size() == 1) return self->hubs.begin()->second;
    if (!name) return nullptr;
    auto it = self->hubs.find(*name);
    return it == self->hubs.end() ? nullptr : it->second;
  });
  for (const auto& v : I.options.vehicles) {
    const ShoreOptions* o = &I.options;
    // With TLS configured the token never crosses a plain link: such a vehicle is mirrored
    // from its open reads only, and commands to it are refused here (docs/web.md).
    const bool plain_refused = !v.url.tls && !o->vehicle_tls.ca_file.empty();
    const std::string token = plain_refused ? std::string() : v.token;
    I.add(v.name, v.url.str(), [url = v.url, token, o] { return std::make_unique<HttpChannel>(url, token, *o); });
    if (plain_refused) {
      I.find(v.name)->refuse_commands("vehicle " + v.name + " is linked over plain " + v.url.str() +
                                      " while TLS is configured (--tls-ca): the shore does not send its token in "
                                      "clear; give the vehicle an https:// URL");
    }
  }
}

bool Shore::Impl::add(std::string name, std::string where, ChannelFactory channels) {
  std::lock_guard lock(mu);
  for (const auto& l : links) {
    if (l->name() == name) return false;
  }
  auto link = std::make_shared<Link>(name, std::move(where), std::move(channels), options, mirror);
  // The hub only reads the link through LiveSource; the link outlives it (both owned here).
  auto hub = std::make_shared<LiveHub>(server->executor(), std::shared_ptr<const LiveSource>(link, link.get()));
  links.push_back(link);
  hubs[name] = hub;
  if (started) {
    hub->start();
    link->start();
  }
  return true;
}

Shore::~Shore() { stop(); }

void Shore::start() {
  auto& I = *impl_;
  std::lock_guard lock(I.mu);
  if (I.started) return;
  I.server->start();
  for (auto& [name, hub] : I.hubs) hub->start();
  for (auto& l : I.links) l->start();
  I.started = true;
}

void Shore::stop() {
  auto& I = *impl_;
  std::vector<std::shared_ptr<Link>> links;
  std::vector<std::shared_ptr<LiveHub>> hubs;
  {
    std::lock_guard lock(I.mu);
    if (!I.started) return;
    I.started = false;
    links = I.links;
    for (auto& [name, hub] : I.hubs) hubs.push_back(hub);
  }
  for (auto& l : links) l->stop();
  for (auto& h : hubs) h->stop();
  I.server->stop();
}

bool Shore::add_vehicle(std::string name, std::string where, ChannelFactory channels) {
  return impl_->add(std::move(name), std::move(where), std::move(channels));
}

std::uint16_t Shore::port() const noexcept { return impl_->server->port(); }

std::vector<LinkStatus> Shore::links() const {
  std::vector<LinkStatus> out;
  for (const auto& l : impl_->all_links()) out.push_back(l->status());
  return out;
}

std::vector<storage::EventRecord> Shore::mirrored_events(const std::string& vehicle, std::int64_t vehicle_run) const {
  const auto sr = impl_->mirror.shore_run(vehicle, vehicle_run);
  if (!sr) return {};
  std::vector<storage::EventRecord> out;
  std::uint64_t after = 0;
  while (true) {
    auto page = impl_->mirror.events_after(*sr, after, 1000);
    if (page.empty()) break;
    after = page.back().seq;
    out.insert(out.end(), page.begin(), page.end());
  }
  return out;
}

std::optional<ShoreVehicle> parse_vehicle_arg(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) return std::nullopt;
  auto url = parse_url(arg.substr(eq + 1));
  if (!url) return std::nullopt;
  const std::string name = arg.substr(0, eq);
  if (name.find_first_of("/?#&= ") != std::string::npos) return std::nullopt;
  return ShoreVehicle{name, *url, ""};
}

}  // namespace gannet::web
