#include "gannet/drivers/simulated_sensors.hpp"

#include "gannet/math/angles.hpp"

namespace gannet::drivers {

SensorSuiteConfig SensorSuiteConfig::noise_free() const noexcept {
  SensorSuiteConfig c = *this;
  c.gps.sigma_m = 0.0;
  c.gps.bias_ned_m.setZero();
  c.compass.heading_sigma_rad = c.compass.heading_bias_rad = 0.0;
  c.compass.yaw_rate_sigma_rps = c.compass.yaw_rate_bias_rps = 0.0;
  c.imu.gyro_sigma_rps = c.imu.gyro_bias_rps = c.imu.accel_sigma_mps2 = 0.0;
  c.imu.accel_bias_mps2.setZero();
  c.doppler.sigma_mps = 0.0;
  c.doppler.bias_body_mps.setZero();
  return c;
}

template <class Sample>
void SimulatedSensorSuite::Channel<Sample>::configure(const SensorTiming& timing, std::uint64_t seed,
                                                      std::uint64_t stream) noexcept {
  timing_ = timing;
  period_ = timing.rate_hz > 0.0 ? math::from_seconds(1.0 / timing.rate_hz) : math::Duration::zero();
  latency_ = math::from_seconds(timing.latency_s > 0.0 ? timing.latency_s : 0.0);
  started_ = false;
  rng_ = math::Rng(seed, stream);
  queue_.clear();
  overruns_ = 0;
}

template <class Sample>
bool SimulatedSensorSuite::Channel<Sample>::due(math::Time t) noexcept {
  if (period_ <= math::Duration::zero()) return false;
  if (!started_) {
    started_ = true;
    next_ = t + period_;
    return true;
  }
  if (t < next_) return false;
  next_ += period_;
  // A caller stepping slower than the sensor rate gets one sample per step, not a burst.
  if (next_ <= t) next_ = t + period_;
  return true;
}

template <class Sample>
void SimulatedSensorSuite::Channel<Sample>::deliver(const Sample& s) noexcept {
  if (timing_.dropout_probability > 0.0 && rng_.bernoulli(timing_.dropout_probability)) return;
  if (queue_.full()) {
    queue_.pop();
    ++overruns_;
  }
  queue_.push({s.stamp + latency_, s});
}

template <class Sample>
bool SimulatedSensorSuite::Channel<Sample>::pop(math::Time now, Sample& out) noexcept {
  if (queue_.empty() || queue_.front().release > now) return false;
  out = queue_.front().sample;
  queue_.pop();
  return true;
}

SimulatedSensorSuite::SimulatedSensorSuite(const SensorSuiteConfig& config) : config_(config) { reset(); }

void SimulatedSensorSuite::reset() noexcept {
  gps_.configure(config_.gps.timing, config_.seed, 1);
  compass_.configure(config_.compass.timing, config_.seed, 2);
  imu_.configure(config_.imu.timing, config_.seed, 3);
  doppler_.configure(config_.doppler.timing, config_.seed, 4);
  gps_outage_until_ = math::Time::min();
}

bool SimulatedSensorSuite::pop_gps(math::Time now, math::GpsFix& out) noexcept { return gps_.pop(now, out); }
bool SimulatedSensorSuite::pop_heading(math::Time now, math::HeadingSample& out) noexcept {
  return compass_.pop(now, out);
}
bool SimulatedSensorSuite::pop_imu(math::Time now, math::ImuSample& out) noexcept { return imu_.pop(now, out); }
bool SimulatedSensorSuite::pop_doppler(math::Time now, math::DopplerSample& out) noexcept {
  return doppler_.pop(now, out);
}

std::uint64_t SimulatedSensorSuite::overruns() const noexcept {
  return gps_.overruns() + compass_.overruns() + imu_.overruns() + doppler_.overruns();
}

void SimulatedSensorSuite::sample(const VehicleTruth& truth) noexcept {
  const math::Time t = truth.stamp;
  if (gps_.due(t)) {
    const auto& c = config_.gps;
    auto& rng = gps_.rng();
    // Draw the noise before deciding on outages so an outage does not shift later noise.
    const math::Vec2 noise{c.sigma_m * rng.normal(), c.sigma_m * rng.normal()};
    if (c.outage_probability > 0.0 && t >= gps_outage_until_ && rng.bernoulli(c.outage_probability)) {
      gps_outage_until_ = t + math::from_seconds(c.outage_duration_s);
    }
    if (t >= gps_outage_until_) {
      math::GpsFix fix;
      fix.stamp = t;
      fix.pos_ned_m = truth.pos_ned_m + c.bias_ned_m + noise;
      if (c.report_sigma) fix.sigma_m = c.sigma_m;
      gps_.deliver(fix);
    }
  }
  if (compass_.due(t)) {
    const auto& c = config_.compass;
    auto& rng = compass_.rng();
    math::HeadingSample s;
    s.stamp = t;
    s.heading_rad = math::wrap_pi(truth.heading_rad + c.heading_bias_rad + c.heading_sigma_rad * rng.normal());
    s.yaw_rate_rps = truth.nu_water.z() + c.yaw_rate_bias_rps + c.yaw_rate_sigma_rps * rng.normal();
    compass_.deliver(s);
  }
  if (imu_.due(t)) {
    const auto& c = config_.imu;
    auto& rng = imu_.rng();
    math::ImuSample s;
    s.stamp = t;
    s.yaw_rate_rps = truth.nu_water.z() + c.gyro_bias_rps + c.gyro_sigma_rps * rng.normal();
    s.accel_body_mps2 = truth.accel_body_mps2 + c.accel_bias_mps2 +
                        math::Vec2{c.accel_sigma_mps2 * rng.normal(), c.accel_sigma_mps2 * rng.normal()};
    imu_.deliver(s);
  }
  if (doppler_.due(t)) {
    const auto& c = config_.doppler;
    auto& rng = doppler_.rng();
    math::DopplerSample s;
    s.stamp = t;
    s.vel_water_body_mps = truth.nu_water.head<2>() + c.bias_body_mps +
                           math::Vec2{c.sigma_mps * rng.normal(), c.sigma_mps * rng.normal()};
    doppler_.deliver(s);
  }
}


}  // namespace gannet::drivers
