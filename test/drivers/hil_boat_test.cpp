#include "gannet/drivers/hil_boat.hpp"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "gannet/drivers/actuator_task.hpp"
#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/drivers/nmea_encoder.hpp"
#include "gannet/drivers/nmea_samples.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using namespace std::chrono_literals;
using math::Time;

const math::GeodeticPosition kOrigin{math::deg_to_rad(38.53), math::deg_to_rad(-28.63), 0.0};

VehicleDefinition morvarid() { return resolve_vehicle("morvarid").vehicle.value(); }

/// What the onboard side makes of the boat's text: the same decoder and assembler as its
/// serial:// driver, projected about the same origin.
struct Onboard {
  NmeaDecoder decoder;
  NmeaSampleAssembler assembler{math::LocalTangentPlane(kOrigin)};
  std::vector<math::GpsFix> fixes;
  std::vector<math::HeadingSample> headings;
  std::vector<math::ImuSample> imus;
  std::vector<math::DopplerSample> dopplers;
  std::uint64_t vtg = 0;
  void feed(const std::string& text, Time now) {
    for (const char c : text) {
      if (decoder.feed(c) != NmeaFeed::Accepted) continue;
      if (decoder.sentence().type == NmeaType::Vtg) ++vtg;
      const NmeaSamples s = assembler.on_sentence(decoder.sentence(), now);
      if (s.gps) fixes.push_back(*s.gps);
      if (s.heading) headings.push_back(*s.heading);
      if (s.imu) imus.push_back(*s.imu);
      if (s.doppler) dopplers.push_back(*s.doppler);
    }
  }
};

/// A controller on the same loopback bus as the boat, as `gannet run` puts it on the slcan pty.
struct Rig {
  explicit Rig(const std::string& bus_name, HilBoatConfig cfg = {})
      : controller_bus(open_loopback_bus(bus_name)), boat_bus(open_loopback_bus(bus_name)), task(*controller_bus) {
    cfg.origin = kOrigin;
    boat.emplace(morvarid(), cfg, *boat_bus);
    EXPECT_TRUE(task.configure({}).empty());
    EXPECT_TRUE(task.start(Time{}));
  }
  std::unique_ptr<CanBus> controller_bus, boat_bus;
  ActuatorTask task;
  std::optional<HilBoat> boat;
  Onboard onboard;
  Time t{};
  /// `seconds` at 100 Hz, the controller demanding `port_n`/`stbd_n` (or silent if `send` is false).
  void run(double seconds, double port_n, double stbd_n, bool send = true) {
    const math::Duration dt = 10ms;
    std::string gnss, sensors;
    for (int k = 0; k < static_cast<int>(std::lround(seconds * 100)); ++k) {
      t += dt;
      if (send) {
        task.set_command({t, port_n, stbd_n});
        task.update(t, dt);
      }
      gnss.clear();
      sensors.clear();
      boat->step(t, gnss, sensors);
      onboard.feed(gnss + sensors, t);
    }
  }
};

TEST(NmeaEncoder, EverySentenceDecodesBackToItsValues) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> lat(-89.9, 89.9), lon(-179.9, 179.9), unit(0.0, 1.0);
  const NmeaUtc utc = std::chrono::sys_days{std::chrono::year{2026} / 12 / 18} + 9h + 15min + 42s + 500ms;
  for (int i = 0; i < 500; ++i) {
    NmeaFixReport f;
    f.utc = utc;
    f.lat_rad = math::deg_to_rad(lat(rng));
    f.lon_rad = math::deg_to_rad(lon(rng));
    f.speed_mps = 3.0 * unit(rng);
    f.course_rad = 2 * math::kPi * unit(rng);
    NmeaDecoder d;
    std::vector<NmeaSentence> got;
    for (const char c : encode_gga(f) + encode_rmc(f) + encode_vtg(f) + encode_gst(f))
      if (d.feed(c) == NmeaFeed::Accepted) got.push_back(d.sentence());
    ASSERT_EQ(got.size(), 4u) << encode_gga(f);
    const auto& gga = std::get<NmeaGga>(got[0].data);
    const auto& rmc = std::get<NmeaRmc>(got[1].data);
    const auto& vtg = std::get<NmeaVtg>(got[2].data);
    const auto& gst = std::get<NmeaGst>(got[3].data);
    // 1e-7 minute of arc on the wire = 1.7e-9 degree.
    EXPECT_NEAR(math::rad_to_deg(gga.lat_rad), math::rad_to_deg(f.lat_rad), 1e-9);
    EXPECT_NEAR(math::rad_to_deg(gga.lon_rad), math::rad_to_deg(f.lon_rad), 1e-9);
    EXPECT_NEAR(math::rad_to_deg(rmc.lat_rad), math::rad_to_deg(f.lat_rad), 1e-9);
    ASSERT_TRUE(gga.utc && rmc.utc && rmc.date);
    EXPECT_EQ(gga.utc->count(), (9 * 3600 + 15 * 60 + 42) * 1000 + 500);
    EXPECT_EQ(*rmc.date, std::chrono::year_month_day{std::chrono::year{2026} / 12 / 18});
    EXPECT_NEAR(rmc.speed_mps, f.speed_mps, 0.0006 * 0.5144 + 1e-9);  // knots to 3 decimals
    EXPECT_NEAR(vtg.speed_mps, f.speed_mps, 0.0006 * 0.5144 + 1e-9);
    EXPECT_NEAR(std::remainder(vtg.course_true_rad - f.course_rad, 2 * math::kPi), 0.0, math::deg_to_rad(0.006));
    EXPECT_EQ(gga.quality, 1);
    EXPECT_TRUE(rmc.status_valid);
    EXPECT_DOUBLE_EQ(gst.sigma_lat_m, 1.5);
  }
}

TEST(NmeaEncoder, HeadingRateDopplerAndImuDecodeBack) {
  NmeaDecoder d;
  std::vector<NmeaSentence> got;
  const NmeaUtc utc = std::chrono::sys_days{std::chrono::year{2026} / 1 / 1} + 1h + 2min + 3s + 456ms;
  for (const char c : encode_rot(-0.05) + encode_hdt(math::deg_to_rad(-10.0)) + encode_vbw({1.2, -0.1}) +
                          encode_imu(utc, 0.03, {0.2, -0.05}))
    if (d.feed(c) == NmeaFeed::Accepted) got.push_back(d.sentence());
  ASSERT_EQ(got.size(), 4u);
  EXPECT_NEAR(std::get<NmeaRot>(got[0].data).rate_rps, -0.05, math::deg_to_rad(0.006) / 60);
  EXPECT_NEAR(math::rad_to_deg(std::get<NmeaHdt>(got[1].data).heading_rad), 350.0, 0.006);
  const auto& vbw = std::get<NmeaVbw>(got[2].data);
  EXPECT_TRUE(vbw.water_valid);
  EXPECT_FALSE(vbw.ground_valid);
  EXPECT_NEAR(vbw.water_long_mps, 1.2, 3e-4);
  EXPECT_NEAR(vbw.water_trans_mps, -0.1, 3e-4);
  const auto& imu = std::get<NmeaImu>(got[3].data);
  EXPECT_EQ(got[3].type, NmeaType::Imu);
  ASSERT_TRUE(imu.utc);
  EXPECT_EQ(imu.utc->count(), 3723456);
  EXPECT_NEAR(imu.yaw_rate_rps, 0.03, math::deg_to_rad(6e-6));
  EXPECT_NEAR(imu.accel_forward_mps2, 0.2, 6e-6);
  EXPECT_NEAR(imu.accel_starboard_mps2, -0.05, 6e-6);
}

TEST(HilBoat, FliesOnItsCanSetpointsAndReportsLikeAReceiver) {
  Rig r("hil-test-flies");
  r.run(60.0, 60.0, 60.0);
  const VehicleTruth& truth = r.boat->truth();
  // REFERENCE.md §2.1: Morvarid at 2 × 60 N settles at ≈ 1.18 m/s, straight ahead (north).
  EXPECT_NEAR(truth.nu_water.x(), 1.185, 0.02);
  EXPECT_GT(truth.pos_ned_m.x(), 50.0);
  EXPECT_NEAR(truth.pos_ned_m.y(), 0.0, 1.0);
  // The controller sees both nodes' status: healthy, reporting the thrust applied.
  EXPECT_EQ(r.task.health().level, tasks::HealthLevel::Ok) << r.task.health().reason;
  EXPECT_NEAR(r.task.applied().port_n, 60.0, 0.1);
  EXPECT_NEAR(r.task.applied().stbd_n, 60.0, 0.1);
  EXPECT_GT(r.boat->stats().setpoints, 2000u);  // 20 Hz × 2 nodes × 60 s

  // Rates of the default sensor suite (GPS 2 Hz, compass 10 Hz, IMU 50 Hz, Doppler 4 Hz).
  EXPECT_NEAR(static_cast<double>(r.onboard.fixes.size()), 120.0, 2.0);
  EXPECT_EQ(r.onboard.vtg, r.onboard.fixes.size());
  EXPECT_NEAR(static_cast<double>(r.onboard.headings.size()), 600.0, 2.0);
  EXPECT_NEAR(static_cast<double>(r.onboard.imus.size()), 3000.0, 2.0);
  EXPECT_NEAR(static_cast<double>(r.onboard.dopplers.size()), 240.0, 2.0);
  EXPECT_EQ(r.onboard.decoder.stats().rejected_checksum() + r.onboard.decoder.stats().malformed(), 0u);
  EXPECT_EQ(r.onboard.decoder.stats().unsupported, 0u);
  // Every heading carries the ROT sent just before it.
  for (const auto& h : r.onboard.headings) ASSERT_TRUE(h.yaw_rate_valid);
  // The last fix: 1.5 m noise per axis about a position at most 0.1 s latency × 1.2 m/s behind.
  const math::GpsFix& last = r.onboard.fixes.back();
  EXPECT_LT((last.pos_ned_m - truth.pos_ned_m).norm(), 1.5 * 5 + 0.2);
  EXPECT_DOUBLE_EQ(last.sigma_m, 1.5);
  EXPECT_NEAR(r.onboard.dopplers.back().vel_water_body_mps.x(), truth.nu_water.x(), 0.1);
}

TEST(HilBoat, NoiseFreeSensorsGiveTheTruthThroughTheText) {
  HilBoatConfig cfg;
  cfg.sensors = cfg.sensors.noise_free();
  cfg.sensors.gps.timing.latency_s = 0.0;
  cfg.sensors.compass.timing.latency_s = 0.0;
  cfg.start.heading_rad = math::deg_to_rad(90.0);
  Rig r("hil-test-noise-free", cfg);
  r.run(20.0, 80.0, 40.0);  // turning to starboard
  const VehicleTruth& truth = r.boat->truth();
  // Sampled at the last step's truth: the last fix and heading equal the model's within the
  // wire's resolution (1e-7 minute ≈ 0.2 mm; 0.01°).
  ASSERT_FALSE(r.onboard.fixes.empty());
  EXPECT_LT((r.onboard.fixes.back().pos_ned_m - truth.pos_ned_m).norm(), truth.vel_ned_mps.norm() * 0.5 + 1e-3);
  EXPECT_GT(truth.nu_water.z(), 0.01);
  const auto& h = r.onboard.headings.back();
  EXPECT_NEAR(std::remainder(h.heading_rad - truth.heading_rad, 2 * math::kPi), 0.0,
              math::deg_to_rad(0.006) + std::abs(truth.nu_water.z()) * 0.1);
}

TEST(HilBoat, NodesStopTheThrustersWhenTheControllerFallsSilent) {
  Rig r("hil-test-watchdog");
  r.run(20.0, 100.0, 100.0);
  EXPECT_GT(r.boat->truth().nu_water.x(), 1.0);
  r.run(0.6, 0.0, 0.0, /*send=*/false);  // the controller dies: > 500 ms without a setpoint
  EXPECT_EQ(r.boat->applied_thrust_n(), math::Vec2::Zero());
  r.run(40.0, 0.0, 0.0, false);
  EXPECT_LT(r.boat->truth().nu_water.x(), 0.1);
}

TEST(HilBoat, WithoutSetpointsTheBoatDriftsWithTheCurrent) {
  HilBoatConfig cfg;
  cfg.simulation.current.mean_ned_mps = {0.0, 0.3};
  Rig r("hil-test-current", cfg);
  r.run(30.0, 0.0, 0.0, false);
  EXPECT_NEAR(r.boat->truth().pos_ned_m.y(), 9.0, 0.5);
  EXPECT_EQ(r.boat->stats().setpoints, 0u);
}

TEST(HilBoat, SameSeedSameSentences) {
  std::string a, b;
  for (int run = 0; run < 2; ++run) {
    HilBoatConfig cfg;
    cfg.origin = kOrigin;
    auto bus = open_loopback_bus("hil-test-seed-" + std::to_string(run));
    HilBoat boat(morvarid(), cfg, *bus);
    std::string gnss, sensors;
    for (int k = 1; k <= 500; ++k) boat.step(Time{} + k * 10ms, gnss, sensors);
    (run == 0 ? a : b) = gnss + sensors;
  }
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

TEST(HilBoat, GnssRateOutsideOneToTenHertzIsRefused) {
  HilBoatConfig cfg;
  cfg.sensors.gps.timing.rate_hz = 20.0;
  auto bus = open_loopback_bus("hil-test-rate");
  EXPECT_THROW(HilBoat(morvarid(), cfg, *bus), std::invalid_argument);
  cfg.sensors.gps.timing.rate_hz = 10.0;
  EXPECT_NO_THROW(HilBoat(morvarid(), cfg, *bus));
}

}  // namespace
}  // namespace gannet::drivers
