// VehicleIo over a vehicle config's drivers (drivers::DriverSet): navigation sources and CAN
// actuators, as the onboard loop sees them.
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

  void set_mission_origin(const math::GeodeticPosition& origin) noexcept override { mission_plane_.emplace(origin); }

  void sense(math::Time loop_now, NavSink& sink) noexcept override {
    const math::Duration shift = loop_now - set_->io().now();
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
    for (const auto& n : set_->nav()) {
      const auto st = n.source->status();
      const bool ok = st.state == drivers::LinkState::Connected;
      out.push_back({n.name, "nav", std::string(drivers::link_state_name(st.state)), ok ? "ok" : "degraded", st.last_error});
    }
    for (const auto& a : set_->actuators()) {
      const auto& h = a.task->health();
      out.push_back({a.name, "can_actuators", std::string(drivers::can_bus_state_name(a.bus->status().state)),
                     std::string(tasks::health_level_name(h.level)), std::string(h.reason)});
    }
    return out;
  }

 private:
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
