#pragma once
// Simulated GPS, compass/attitude reference, IMU and Doppler log. Each samples the simulator's
// truth at its own rate, adds white noise and a constant bias, may drop samples (and, for the
// GPS, suffer outages), and delivers each sample `latency` after its measurement time,
// stamped with the measurement time. They produce the math/signals.hpp types that the real
// drivers will produce. Seeded: one independent random stream per sensor.

#include <cstdint>

#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/math/random.hpp"
#include "gannet/math/signals.hpp"
#include "gannet/math/static_ring.hpp"

namespace gannet::drivers {

/// Timing common to every simulated sensor. rate_hz = 0 disables the sensor.
struct SensorTiming {
  double rate_hz = 1.0;
  double latency_s = 0.0;            ///< delivery delay after the measurement time
  double dropout_probability = 0.0;  ///< independent loss of each sample
};

struct GpsSimConfig {
  SensorTiming timing{2.0, 0.1, 0.0};  // REFERENCE.md §1.1: GPS at 2 Hz
  double sigma_m = 1.5;                 ///< white noise per NED axis, 1 σ
  math::Vec2 bias_ned_m = math::Vec2::Zero();
  double outage_probability = 0.0;      ///< chance per sample that an outage starts
  double outage_duration_s = 10.0;
  bool report_sigma = true;             ///< fill GpsFix::sigma_m with sigma_m
};

struct CompassSimConfig {
  SensorTiming timing{10.0, 0.02, 0.0};
  double heading_sigma_rad = 0.0087;    ///< 0.5°
  double heading_bias_rad = 0.0;
  double yaw_rate_sigma_rps = 0.002;
  double yaw_rate_bias_rps = 0.0;
};

struct ImuSimConfig {
  SensorTiming timing{50.0, 0.0, 0.0};
  double gyro_sigma_rps = 0.002;
  double gyro_bias_rps = 0.0;
  double accel_sigma_mps2 = 0.02;
  math::Vec2 accel_bias_mps2 = math::Vec2::Zero();
};

struct DopplerSimConfig {
  SensorTiming timing{4.0, 0.05, 0.0};  // REFERENCE.md §1.1: Doppler log at 4 Hz
  double sigma_mps = 0.02;              ///< per body axis, 1 σ
  math::Vec2 bias_body_mps = math::Vec2::Zero();
};

struct SensorSuiteConfig {
  GpsSimConfig gps;
  CompassSimConfig compass;
  ImuSimConfig imu;
  DopplerSimConfig doppler;
  std::uint64_t seed = 1;

  /// The same rates, latencies and dropouts with every noise and bias set to zero:
  /// for deterministic step-response tests.
  SensorSuiteConfig noise_free() const noexcept;
};

/// The four simulated sensors. sample() after each vehicle step; pop_*() return the samples
/// delivered by `now`, oldest first. noexcept, allocation-free. Up to 64 samples per sensor
/// can be in flight; older ones are dropped if a consumer never pops (counted in overruns()).
class SimulatedSensorSuite {
 public:
  explicit SimulatedSensorSuite(const SensorSuiteConfig& config = {});

  /// Restarts every sensor's schedule and random stream.
  void reset() noexcept;

  /// Lets each sensor whose sampling instant has come measure `truth` (at truth.stamp).
  void sample(const VehicleTruth& truth) noexcept;

  bool pop_gps(math::Time now, math::GpsFix& out) noexcept;
  bool pop_heading(math::Time now, math::HeadingSample& out) noexcept;
  bool pop_imu(math::Time now, math::ImuSample& out) noexcept;
  bool pop_doppler(math::Time now, math::DopplerSample& out) noexcept;

  const SensorSuiteConfig& config() const noexcept { return config_; }
  std::uint64_t overruns() const noexcept;

 private:
  template <class Sample>
  class Channel {
   public:
    void configure(const SensorTiming& timing, std::uint64_t seed, std::uint64_t stream) noexcept;
    /// True if a sample is due at t (and advances the schedule).
    bool due(math::Time t) noexcept;
    void deliver(const Sample& s) noexcept;
    bool pop(math::Time now, Sample& out) noexcept;
    math::Rng& rng() noexcept { return rng_; }
    std::uint64_t overruns() const noexcept { return overruns_; }

   private:
    struct Pending {
      math::Time release{};
      Sample sample{};
    };
    SensorTiming timing_{};
    math::Duration period_{};
    math::Duration latency_{};
    bool started_ = false;
    math::Time next_{};
    math::Rng rng_;
    math::StaticRing<Pending, 64> queue_;
    std::uint64_t overruns_ = 0;
  };

  SensorSuiteConfig config_;
  Channel<math::GpsFix> gps_;
  Channel<math::HeadingSample> compass_;
  Channel<math::ImuSample> imu_;
  Channel<math::DopplerSample> doppler_;
  math::Time gps_outage_until_{};
};

}  // namespace gannet::drivers
