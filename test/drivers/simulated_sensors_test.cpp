#include "gannet/drivers/simulated_sensors.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"

namespace gannet::drivers {
namespace {

using std::chrono::milliseconds;

struct Counts {
  int gps = 0, heading = 0, imu = 0, doppler = 0;
};

/// Steps a Morvarid at 50 Hz for `seconds`, counting delivered samples; `on_gps` sees fixes.
template <class OnGps>
Counts run(SimulatedSensorSuite& sensors, double seconds, OnGps&& on_gps, SimulatedVehicle* out = nullptr) {
  SimulatedVehicle sim(load_builtin_vehicle("morvarid").vehicle.value());
  Counts c;
  const int steps = static_cast<int>(std::lround(seconds / 0.02));
  for (int i = 0; i < steps; ++i) {
    sim.step({sim.truth().stamp, 60.0, 55.0}, milliseconds(20));
    sensors.sample(sim.truth());
    const auto now = sim.truth().stamp;
    math::GpsFix g;
    math::HeadingSample h;
    math::ImuSample m;
    math::DopplerSample d;
    while (sensors.pop_gps(now, g)) {
      ++c.gps;
      on_gps(g, sim.truth());
    }
    while (sensors.pop_heading(now, h)) ++c.heading;
    while (sensors.pop_imu(now, m)) ++c.imu;
    while (sensors.pop_doppler(now, d)) ++c.doppler;
  }
  if (out != nullptr) *out = sim;
  return c;
}

TEST(SimulatedSensors, DeliverAtTheirRates) {
  SimulatedSensorSuite sensors;
  // 60 s: 2 Hz, 10 Hz, 50 Hz, 4 Hz; the last sample may still be in flight (latency).
  const Counts c = run(sensors, 60.0, [](auto&, auto&) {});
  EXPECT_NEAR(c.gps, 120, 1);
  EXPECT_NEAR(c.heading, 600, 1);
  EXPECT_NEAR(c.imu, 3000, 1);
  EXPECT_NEAR(c.doppler, 240, 1);
}

TEST(SimulatedSensors, SamplesArriveLateStampedWithMeasurementTime) {
  SensorSuiteConfig cfg;
  cfg.gps.timing.latency_s = 0.3;
  SimulatedSensorSuite sensors(cfg);
  SimulatedVehicle sim(load_builtin_vehicle("morvarid").vehicle.value());
  sim.step({}, milliseconds(20));
  sensors.sample(sim.truth());  // the first GPS measurement, at t = 0.02 s
  math::GpsFix fix;
  const auto measured = sim.truth().stamp;
  EXPECT_FALSE(sensors.pop_gps(measured + milliseconds(299), fix));
  ASSERT_TRUE(sensors.pop_gps(measured + milliseconds(300), fix));
  EXPECT_EQ(fix.stamp, measured);
}

TEST(SimulatedSensors, GpsNoiseHasConfiguredBiasAndSigma) {
  // 5000 fixes: standard error of the mean σ/√n ≈ 0.021 m, of σ about σ/√(2n) ≈ 0.015 m;
  // bounds are ~4 standard errors.
  SensorSuiteConfig cfg;
  cfg.gps.sigma_m = 1.5;
  cfg.gps.bias_ned_m = {2.0, -1.0};
  SimulatedSensorSuite sensors(cfg);
  math::Vec2 sum = math::Vec2::Zero();
  math::Vec2 sum2 = math::Vec2::Zero();
  int n = 0;
  run(sensors, 2500.0, [&](const math::GpsFix& g, const VehicleTruth& truth) {
    // The fix was measured ≤ 0.1 s ago at ≤ 1.2 m/s; compare with the truth at its stamp by
    // removing the motion since then (straight, slow turn: first order is exact to < 1 mm).
    const math::Vec2 e = g.pos_ned_m - (truth.pos_ned_m - math::to_seconds(truth.stamp - g.stamp) * truth.vel_ned_mps);
    sum += e;
    sum2 += e.cwiseProduct(e);
    ++n;
  });
  const math::Vec2 mean = sum / n;
  const math::Vec2 sd = (sum2 / n - mean.cwiseProduct(mean)).cwiseSqrt();
  EXPECT_NEAR(mean.x(), 2.0, 0.09);
  EXPECT_NEAR(mean.y(), -1.0, 0.09);
  EXPECT_NEAR(sd.x(), 1.5, 0.06);
  EXPECT_NEAR(sd.y(), 1.5, 0.06);
}

TEST(SimulatedSensors, DropoutsLoseTheConfiguredFraction) {
  // 4 Hz for 2500 s = 10000 samples at p = 0.3: binomial σ = √(n p q) ≈ 46 samples; ±200 is > 4σ.
  SensorSuiteConfig cfg;
  cfg.doppler.timing.dropout_probability = 0.3;
  SimulatedSensorSuite sensors(cfg);
  const Counts c = run(sensors, 2500.0, [](auto&, auto&) {});
  EXPECT_NEAR(c.doppler, 7000, 200);
}

TEST(SimulatedSensors, GpsOutageSilencesTheReceiver) {
  SensorSuiteConfig cfg;
  cfg.gps.outage_probability = 1.0;  // every fix due outside an outage starts one
  cfg.gps.outage_duration_s = 10.0;
  SimulatedSensorSuite sensors(cfg);
  const Counts c = run(sensors, 60.0, [](auto&, auto&) {});
  EXPECT_EQ(c.gps, 0);
}

TEST(SimulatedSensors, NoiseFreeSensorsReportTruth) {
  SensorSuiteConfig cfg = SensorSuiteConfig{}.noise_free();
  cfg.gps.timing.latency_s = 0.0;
  SimulatedSensorSuite sensors(cfg);
  double worst = 0.0;
  run(sensors, 20.0, [&](const math::GpsFix& g, const VehicleTruth& t) {
    worst = std::max(worst, (g.pos_ned_m - t.pos_ned_m).norm());
  });
  EXPECT_EQ(worst, 0.0);
}

TEST(SimulatedSensors, SameSeedSameSamplesOtherSeedOther) {
  auto first_fix = [](std::uint64_t seed) {
    SensorSuiteConfig cfg;
    cfg.seed = seed;
    SimulatedSensorSuite sensors(cfg);
    math::Vec2 p = math::Vec2::Zero();
    run(sensors, 1.0, [&](const math::GpsFix& g, auto&) { p = g.pos_ned_m; });
    return p;
  };
  EXPECT_EQ(first_fix(5), first_fix(5));
  EXPECT_NE(first_fix(5), first_fix(6));
}

TEST(SimulatedSensors, SamplingDoesNotAllocate) {
  SensorSuiteConfig cfg;
  cfg.gps.timing.dropout_probability = 0.1;
  cfg.gps.outage_probability = 0.01;
  SimulatedSensorSuite sensors(cfg);
  SimulatedVehicle sim(load_builtin_vehicle("morvarid").vehicle.value());
  test::AllocationCounter counter;
  math::GpsFix g;
  math::ImuSample m;
  for (int i = 0; i < 5000; ++i) {
    sim.step({sim.truth().stamp, 60.0, 60.0}, milliseconds(20));
    sensors.sample(sim.truth());
    while (sensors.pop_gps(sim.truth().stamp, g)) {
    }
    while (sensors.pop_imu(sim.truth().stamp, m)) {
    }
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(sensors.overruns(), 0u);  // heading and Doppler were never popped: the ring drops
}

}  // namespace
}  // namespace gannet::drivers
