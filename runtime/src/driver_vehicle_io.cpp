// VehicleIo over a vehicle config's drivers (drivers::DriverSet): navigation sources and CAN
// actuators, as the onboard loop sees them.
#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>

#include "gannet/runtime/vehicle_io.hpp"

namespace gannet::runtime {

namespace {


class DriverVehicleIo final : public VehicleIo {
 public:
  explicit DriverVehicleIo(std::unique_ptr<drivers::DriverSet> set) : set_(std::move(set)) {
    const math::Time now = set_->io().now();
    for (auto& a : set_->actuators()) a.task->start(now);
    last_ = now;
    monitors_.resize(set_->nav().size());
    apply_params({});
  }
  ~DriverVehicleIo() override {
    // Leave the thrusters stopped: one last zero setpoint on every bus.
    const math::Time now = set_->io().now();
    for (auto& a : set_->actuators()) {
      a.task->set_command({now, 0.0, 0.0});
      a.task->update(now, now - last_);
    }
  }

  bool live_navigation() const noexcept override { return !set_->nav().empty(); }

  std::optional<math::GeodeticPosition> driver_origin() const noexcept override {
    if (set_->nav().empty()) return std::nullopt;
    return set_->plane().origin();
  }

  void set_mission_origin(const math::GeodeticPosition& origin) noexcept override {
    // Called where a mission's runner is built (the API's thread) while the loop may be
    // projecting the last mission's fixes: handed over like the health thresholds below, and
    // taken up at the loop's next sense().
    std::lock_guard lock(params_mu_);
    pending_origin_ = origin;
    origin_pending_.store(true, std::memory_order_release);
  }

  void configure_health(const drivers::NavHealthParams& params) noexcept override {
    // A new mission's runner is built on the API's thread while the loop may still be holding
    // station after the last one: handed over, applied by the loop at its next sense().
    std::lock_guard lock(params_mu_);
    pending_params_ = params;
    params_pending_.store(true, std::memory_order_release);
  }

  bool position_source_ok() const noexcept override { return position_ok_; }

  bool poll_health_change(DriverHealthChange& out) noexcept override {
    if (changes_read_ == changes_written_) return false;
    out = changes_[changes_read_++ % changes_.size()];
    return true;
  }

  void sense(math::Time loop_now, NavSink& sink) noexcept override {
    if (origin_pending_.load(std::memory_order_acquire)) {  // once per mission: the lock is not contended
      std::lock_guard lock(params_mu_);
      mission_plane_.emplace(pending_origin_);
      origin_pending_.store(false, std::memory_order_relaxed);
    }
    const math::Time io_now = set_->io().now();
    const math::Duration shift = loop_now - io_now;
    judge_health(io_now);
    for (auto& n : set_->nav()) {
      auto& ch = n.source->channels();
      math::GpsFix g;
      math::HeadingSample h;
      math::DopplerSample d;
      math::ImuSample m;
      while (ch.pop(g)) {
        g.stamp += shift;
        if (mission_plane_) {
          // The drivers project about the config's origin; the mission frame is the plan's.
          const auto p = set_->plane().to_geodetic({g.pos_ned_m.x(), g.pos_ned_m.y(), 0.0});
          g.pos_ned_m = mission_plane_->to_ned_horizontal(p.lat_rad, p.lon_rad);
        }
        sink.push(g);
      }
      while (ch.pop(h)) h.stamp += shift, sink.push(h);
      while (ch.pop(d)) d.stamp += shift, sink.push(d);
      while (ch.pop(m)) m.stamp += shift, sink.push(m);
      tasks::ContactReport c;
      while (ch.pop(c)) {
        c.stamp += shift;
        if (mission_plane_ && c.has_position) {
          const auto p = set_->plane().to_geodetic({c.pos_ned_m.x(), c.pos_ned_m.y(), 0.0});
          c.pos_ned_m = mission_plane_->to_ned_horizontal(p.lat_rad, p.lon_rad);
        }
        sink.push(c);
      }
    }
  }

  math::ThrusterCommand actuate(const math::ThrusterCommand& command, math::Time loop_now) noexcept override {
    const math::Time now = set_->io().now();
    math::ThrusterCommand applied{loop_now, 0.0, 0.0};
    for (auto& a : set_->actuators()) {
      a.task->set_command({now, command.port_n, command.stbd_n});
      a.task->update(now, now - last_);
      tasks::TaskEvent e;
      while (a.task->poll_event(e)) {
        if (e.kind == tasks::TaskEventKind::Fault || e.kind == tasks::TaskEventKind::Failed) {
          std::lock_guard lock(events_mu_);
          events_.emplace_back("actuators.fault");
        }
      }
      const auto fb = a.task->applied();
      applied.port_n += fb.port_n;
      applied.stbd_n += fb.stbd_n;
    }
    set_->step_simulated_nodes(now);
    last_ = now;
    if (set_->actuators().empty()) applied = {loop_now, command.port_n, command.stbd_n};
    return applied;
  }

  void poll_events(std::vector<std::string>& out) override {
    std::lock_guard lock(events_mu_);
    for (auto& e : events_) out.push_back(std::move(e));
    events_.clear();
  }

  std::vector<DriverHealth> health() const override {
    std::vector<DriverHealth> out;
    for (std::size_t i = 0; i < set_->nav().size(); ++i) {
      const auto& n = set_->nav()[i];
      const auto st = n.source->status();
      const drivers::NavHealth& h = monitors_[i].monitor.health();
      DriverHealth d;
      d.name = n.name;
      d.kind = "nav";
      d.state = std::string(drivers::link_state_name(st.state));
      d.health = std::string(tasks::health_level_name(h.level));
      d.reason = h.reason == drivers::NavHealthReason::None ? std::string() : std::string(drivers::nav_health_reason_name(h.reason));
      d.message = h.message[0] != '\0' ? std::string(h.message.data()) : st.last_error;
      d.nav = h;
      d.accepted = st.accepted, d.rejected = st.rejected, d.checksum_failures = st.checksum_failures;
      d.garbage_bytes = st.garbage_bytes, d.bytes = st.bytes, d.fixes = st.gps_fixes;
      d.depths = st.depths;
      if (st.depths > 0) d.depth_m = st.last_depth_m, d.depth_offset_m = st.last_depth_offset_m;
      out.push_back(std::move(d));
    }
    for (const auto& a : set_->actuators()) {
      const auto& h = a.task->health();
      DriverHealth d;
      d.name = a.name;
      d.kind = "can_actuators";
      d.state = std::string(drivers::can_bus_state_name(a.bus->status().state));
      d.health = std::string(tasks::health_level_name(h.level));
      d.reason = std::string(h.reason);
      out.push_back(std::move(d));
    }
    return out;
  }

 private:
  /// Every navigation driver's counters through its health monitor (on the loop, each sense());
  /// a change of level or reason is queued for the run log.
  void apply_params(const drivers::NavHealthParams& params) noexcept {
    for (std::size_t i = 0; i < monitors_.size(); ++i) {
      drivers::NavHealthParams p = params;
      if (set_->nav()[i].stale_s > 0.0) p.stale_s = set_->nav()[i].stale_s;
      monitors_[i].monitor.set_params(p);
    }
  }

  void judge_health(math::Time io_now) noexcept {
    if (params_pending_.load(std::memory_order_acquire)) {  // once per mission: the lock is not contended
      std::lock_guard lock(params_mu_);
      apply_params(pending_params_);
      params_pending_.store(false, std::memory_order_relaxed);
    }
    bool any_position = false, any_ok = false;
    for (std::size_t i = 0; i < monitors_.size(); ++i) {
      Judged& j = monitors_[i];
      (void)set_->nav()[i].source->channels().read_counters(j.counters);  // unchanged: the last ones
      j.monitor.update(io_now, j.counters);
      const drivers::NavHealth& h = j.monitor.health();
      if (h.position) {
        any_position = true;
        any_ok = any_ok || h.position_ok;
      }
      // Logged: a judged fault (stale, garbage, checksums) appearing, changing or clearing. The
      // link's own ups and downs show in status; staleness follows if one lasts.
      const drivers::NavHealthReason judged =
          h.reason == drivers::NavHealthReason::Link ? drivers::NavHealthReason::None : h.reason;
      if (judged == j.reason) continue;
      j.reason = judged;
      DriverHealthChange& c = changes_[changes_written_++ % changes_.size()];
      if (changes_written_ - changes_read_ > changes_.size()) ++changes_read_;  // full: the oldest goes
      const std::string& name = set_->nav()[i].name;
      const std::size_t len = std::min(name.size(), c.driver.size() - 1);
      std::memcpy(c.driver.data(), name.data(), len);
      c.driver[len] = '\0';
      c.health = h;
    }
    position_ok_ = !any_position || any_ok;
  }

  struct Judged {
    drivers::NavHealthMonitor monitor;
    drivers::NavSensorCounters counters;
    drivers::NavHealthReason reason = drivers::NavHealthReason::None;  ///< last logged
  };
  std::vector<Judged> monitors_;
  std::mutex params_mu_;
  drivers::NavHealthParams pending_params_;
  std::atomic<bool> params_pending_{false};
  math::GeodeticPosition pending_origin_{};
  std::atomic<bool> origin_pending_{false};
  bool position_ok_ = true;
  std::array<DriverHealthChange, 16> changes_{};
  std::uint64_t changes_written_ = 0, changes_read_ = 0;
  std::unique_ptr<drivers::DriverSet> set_;
  std::optional<math::LocalTangentPlane> mission_plane_;
  math::Time last_{};
  std::mutex events_mu_;
  std::vector<std::string> events_;
};

}  // namespace

std::shared_ptr<VehicleIo> make_driver_io(std::unique_ptr<drivers::DriverSet> drivers) {
  return std::make_shared<DriverVehicleIo>(std::move(drivers));
}

}  // namespace gannet::runtime
