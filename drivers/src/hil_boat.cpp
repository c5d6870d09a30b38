#include "gannet/drivers/hil_boat.hpp"

#include <atomic>
#include <cmath>
#include <stdexcept>

#include "gannet/drivers/actuator_protocol.hpp"

namespace gannet::drivers {

namespace {

std::string unique_bus_name() {
  static std::atomic<unsigned> n{0};
  return "gannet-hil-" + std::to_string(n.fetch_add(1));
}

ThrusterNodeConfig node_config(std::uint8_t node, const VehicleDefinition& v) {
  ThrusterNodeConfig c;
  c.node = node;
  c.max_forward_n = v.thrusters.max_forward_n;
  c.max_reverse_n = v.thrusters.max_reverse_n;
  return c;
}

}  // namespace

HilBoat::HilBoat(const VehicleDefinition& vehicle, const HilBoatConfig& config, CanBus& bus)
    : config_(config),
      plane_(config.origin),
      bus_(bus),
      vehicle_(vehicle, config.simulation),
      sensors_(config.sensors) {
  const double gnss_hz = config.sensors.gps.timing.rate_hz;
  if (!(gnss_hz >= config.min_gnss_rate_hz && gnss_hz <= config.max_gnss_rate_hz))
    throw std::invalid_argument("GNSS rate " + std::to_string(gnss_hz) + " Hz outside 1..10 Hz");
  const std::string name = unique_bus_name();
  bridge_ = open_loopback_bus(name);
  const std::uint8_t ids[2] = {actuator::kPortNode, actuator::kStbdNode};
  for (int i = 0; i < 2; ++i) {
    node_bus_[i] = open_loopback_bus(name);
    nodes_[i] = std::make_unique<ThrusterNode>(*node_bus_[i], node_config(ids[i], vehicle));
  }
  vehicle_.reset(math::Time{}, config.start);
}

HilBoat::~HilBoat() = default;

math::Vec2 HilBoat::applied_thrust_n() const noexcept {
  return {nodes_[0]->applied_thrust_n(), nodes_[1]->applied_thrust_n()};
}

NmeaUtc HilBoat::utc_of(math::Time t) const noexcept {
  return config_.utc_at_zero + std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch());
}

void HilBoat::step(math::Time now, std::string& gnss, std::string& sensors) {
  if (!started_) {
    started_ = true;
    last_ = now;
    vehicle_.reset(now, config_.start);
  }
  if (now < last_) return;
  // The bus → the nodes; the nodes decide what thrust they apply; their frames → the bus.
  CanFrame f;
  while (bus_.receive(f)) {
    ++stats_.frames_in;
    (void)bridge_->send(f);
  }
  for (auto& n : nodes_) n->step(now);
  while (bridge_->receive(f)) {
    if (bus_.send(f)) ++stats_.frames_out;
  }
  stats_.setpoints = nodes_[0]->setpoints_received() + nodes_[1]->setpoints_received();

  const math::Duration dt = now - last_;
  last_ = now;
  const math::Vec2 applied = applied_thrust_n();
  vehicle_.step({now, applied.x(), applied.y()}, dt);
  const VehicleTruth& truth = vehicle_.truth();
  // The nodes report the motor's actual (first-order) thrust as speed and current.
  nodes_[0]->set_measured_thrust(truth.thruster_state_n.x());
  nodes_[1]->set_measured_thrust(truth.thruster_state_n.y());

  sensors_.sample(truth);
  math::GpsFix g;
  while (sensors_.pop_gps(now, g)) {
    const math::GeodeticPosition p = plane_.to_geodetic({g.pos_ned_m.x(), g.pos_ned_m.y(), 0.0});
    NmeaFixReport r;
    r.utc = utc_of(g.stamp);
    r.lat_rad = p.lat_rad;
    r.lon_rad = p.lon_rad;
    // Speed and course over ground from the model at delivery (a receiver's Doppler velocity;
    // the fix's latency, 0.1 s by default, is not modelled on them).
    r.speed_mps = truth.vel_ned_mps.norm();
    r.course_rad = std::atan2(truth.vel_ned_mps.y(), truth.vel_ned_mps.x());
    r.sigma_m = std::isnan(g.sigma_m) ? config_.sensors.gps.sigma_m : g.sigma_m;
    gnss += encode_gst(r);
    gnss += encode_gga(r);
    gnss += encode_rmc(r);
    gnss += encode_vtg(r);
    ++stats_.fixes;
  }
  math::HeadingSample h;
  while (sensors_.pop_heading(now, h)) {
    // ROT first: the onboard assembler attaches the latest ROT (≤ 1 s old) to each HDT.
    sensors += encode_rot(h.yaw_rate_rps);
    sensors += encode_hdt(h.heading_rad);
    ++stats_.headings;
  }
  math::ImuSample m;
  while (sensors_.pop_imu(now, m)) {
    sensors += encode_imu(utc_of(m.stamp), m.yaw_rate_rps, m.accel_body_mps2);
    ++stats_.imus;
  }
  math::DopplerSample d;
  while (sensors_.pop_doppler(now, d)) {
    sensors += encode_vbw(d.vel_water_body_mps);
    ++stats_.dopplers;
  }
}

}  // namespace gannet::drivers
