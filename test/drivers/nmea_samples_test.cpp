#include "gannet/drivers/nmea_samples.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "gannet/drivers/nav_source.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using math::deg_to_rad;

std::string with_checksum(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char cs[3];
  std::snprintf(cs, sizeof cs, "%02X", sum);
  return "$" + body + "*" + cs + "\r\n";
}

const math::GeodeticPosition kOrigin{deg_to_rad(38.7433333333), deg_to_rad(-9.155), 0.0};  // 38°44.6' N 9°09.3' W

struct Fixture {
  math::LocalTangentPlane plane{kOrigin};
  NmeaSampleAssembler assembler{plane};
  NmeaDecoder decoder;
  std::vector<NmeaSamples> feed(const std::string& body, math::Time t = math::Time{}) {
    std::vector<NmeaSamples> out;
    for (const char c : with_checksum(body))
      if (decoder.feed(c) == NmeaFeed::Accepted) out.push_back(assembler.on_sentence(decoder.sentence(), t));
    return out;
  }
};

TEST(NmeaSamples, OneFixPerEpochFromAnRmcGgaPair) {
  Fixture f;
  const auto a = f.feed("GPRMC,120000.00,A,3844.60000,N,00909.30000,W,2.92,45.0,150623,,,A");
  const auto b = f.feed("GPGGA,120000.00,3844.60000,N,00909.30000,W,1,09,0.9,12.0,M,51.9,M,,");
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  ASSERT_TRUE(a[0].gps);
  EXPECT_FALSE(b[0].gps);  // same epoch
  EXPECT_NEAR(a[0].gps->pos_ned_m.norm(), 0.0, 1e-3);
  const auto c = f.feed("GPGGA,120001.00,3844.60100,N,00909.30000,W,1,09,0.9,12.0,M,51.9,M,,");
  ASSERT_TRUE(c[0].gps);
  // 0.001' of latitude: the meridian radius of curvature M at 38.74° gives M·(0.001/60)° = 1.85018 m.
  EXPECT_NEAR(c[0].gps->pos_ned_m.x(), 1.85018, 1e-4);
  EXPECT_NEAR(c[0].gps->pos_ned_m.y(), 0.0, 1e-3);
}

TEST(NmeaSamples, NoFixWithoutQualityOrValidity) {
  Fixture f;
  EXPECT_FALSE(f.feed("GPGGA,120000.00,3844.60000,N,00909.30000,W,0,00,,,M,,M,,")[0].gps);
  EXPECT_FALSE(f.feed("GPRMC,120001.00,V,3844.60000,N,00909.30000,W,,,150623,,,N")[0].gps);
  EXPECT_FALSE(f.feed("GPGGA,120002.00,,,,,1,09,0.9,12.0,M,51.9,M,,")[0].gps);
}

TEST(NmeaSamples, GstGivesTheFixItsSigma) {
  Fixture f;
  f.feed("GPGST,120000.00,0.5,0.3,0.2,10.0,0.25,0.30,0.6");
  const auto s = f.feed("GPGGA,120001.00,3844.60000,N,00909.30000,W,4,20,0.6,12.0,M,51.9,M,1.0,0031");
  ASSERT_TRUE(s[0].gps);
  EXPECT_DOUBLE_EQ(s[0].gps->sigma_m, 0.30);
  Fixture g;
  const auto n = g.feed("GPGGA,120001.00,3844.60000,N,00909.30000,W,1,09,0.9,12.0,M,51.9,M,,");
  EXPECT_TRUE(std::isnan(n[0].gps->sigma_m));
}

TEST(NmeaSamples, HeadingTakesItsRateFromARecentRot) {
  Fixture f;
  const auto alone = f.feed("HEHDT,271.1,T", math::time_at(0.0));
  ASSERT_TRUE(alone[0].heading);
  EXPECT_FALSE(alone[0].heading->yaw_rate_valid);
  f.feed("HEROT,-30.0,A", math::time_at(1.0));
  const auto with = f.feed("HEHDT,271.0,T", math::time_at(1.5));
  ASSERT_TRUE(with[0].heading);
  EXPECT_TRUE(with[0].heading->yaw_rate_valid);
  EXPECT_NEAR(with[0].heading->yaw_rate_rps, -deg_to_rad(0.5), 1e-12);
  EXPECT_NEAR(with[0].heading->heading_rad, deg_to_rad(271.0), 1e-12);
  const auto stale = f.feed("HEHDT,270.9,T", math::time_at(2.6));
  EXPECT_FALSE(stale[0].heading->yaw_rate_valid);
}

TEST(NmeaSamples, MagneticHeadingIsCorrectedAndIgnoredOnceTrueHeadingIsSeen) {
  Fixture f;
  const auto m = f.feed("HCHDG,98.3,1.0,E,12.6,W");
  ASSERT_TRUE(m[0].heading);
  EXPECT_NEAR(m[0].heading->heading_rad, deg_to_rad(98.3 + 1.0 - 12.6), 1e-12);
  f.feed("HEHDT,90.0,T");
  EXPECT_FALSE(f.feed("HCHDG,98.3,1.0,E,12.6,W")[0].heading);
}

TEST(NmeaSamples, VbwWaterSpeedBecomesDoppler) {
  Fixture f;
  const auto d = f.feed("VDVBW,2.0,-0.5,A,1.9,-0.4,A");
  ASSERT_TRUE(d[0].doppler);
  EXPECT_NEAR(d[0].doppler->vel_water_body_mps.x(), 2.0 * 1852.0 / 3600.0, 1e-12);
  EXPECT_NEAR(d[0].doppler->vel_water_body_mps.y(), -0.5 * 1852.0 / 3600.0, 1e-12);
  EXPECT_FALSE(f.feed("VDVBW,2.0,-0.5,V,1.9,-0.4,A")[0].doppler);
}

// gpsd JSON as gpsd 3.2x sends it (gpsd_json(5)).
TEST(NmeaSamples, GllAndGnsGiveFixesOncePerEpochWithGgaAndRmc) {
  Fixture f;
  const auto gll = f.feed("GPGLL,3844.60000,N,00909.30000,W,120000.00,A,A");
  ASSERT_TRUE(gll[0].gps);  // a receiver (or sounder) that sends only GLL still gives positions
  EXPECT_NEAR(gll[0].gps->pos_ned_m.norm(), 0.0, 1e-3);
  EXPECT_FALSE(f.feed("GPGGA,120000.00,3844.60000,N,00909.30000,W,1,09,0.9,12.0,M,51.9,M,,")[0].gps);  // same epoch
  const auto gns = f.feed("GNGNS,120001.00,3844.60100,N,00909.30000,W,AN,09,0.9,12.0,51.9,,");
  ASSERT_TRUE(gns[0].gps);
  EXPECT_NEAR(gns[0].gps->pos_ned_m.x(), 1.85018, 1e-4);
  EXPECT_FALSE(f.feed("GPGLL,3844.60200,N,00909.30000,W,120002.00,V,N")[0].gps);
  EXPECT_FALSE(f.feed("GPGLL,3844.60200,N,00909.30000,W,120003.00,A,N")[0].gps);
  EXPECT_FALSE(f.feed("GNGNS,120004.00,3844.60200,N,00909.30000,W,NN,00,,,,,")[0].gps);
}

TEST(NmeaSamples, DbtAndDptGiveDepths) {
  Fixture f;
  const auto dbt = f.feed("SDDBT,7.7,f,2.3,M,1.3,F", math::Time{std::chrono::seconds(3)});
  ASSERT_TRUE(dbt[0].depth);
  EXPECT_DOUBLE_EQ(dbt[0].depth->depth_m, 2.3);
  EXPECT_TRUE(std::isnan(dbt[0].depth->offset_m));
  EXPECT_EQ(dbt[0].depth->stamp, math::Time{std::chrono::seconds(3)});
  const auto dpt = f.feed("SDDPT,12.4,0.5,100");
  ASSERT_TRUE(dpt[0].depth);
  EXPECT_DOUBLE_EQ(dpt[0].depth->depth_m, 12.4);
  EXPECT_DOUBLE_EQ(dpt[0].depth->offset_m, 0.5);
  EXPECT_FALSE(f.feed("SDDBT,,f,,M,,F")[0].depth);  // no bottom: no reading
  EXPECT_FALSE(dbt[0].gps);
}

TEST(GpsdReport, DecodesTpvWithErrorEstimates) {
  const auto r = parse_gpsd_report(
      R"({"class":"TPV","device":"/dev/pts/1","mode":3,"time":"2023-06-15T12:00:01.000Z","ept":0.005,)"
      R"("lat":38.743343333,"lon":-9.155012250,"altHAE":63.900,"altMSL":12.000,"epx":2.5,"epy":3.1,)"
      R"("epv":7.2,"track":45.0,"speed":1.502,"climb":0.0,"eps":6.2})");
  EXPECT_EQ(r.kind, GpsdReport::Kind::Tpv);
  EXPECT_EQ(r.mode, 3);
  ASSERT_TRUE(r.has_position);
  EXPECT_NEAR(math::rad_to_deg(r.lat_rad), 38.743343333, 1e-12);
  EXPECT_NEAR(math::rad_to_deg(r.lon_rad), -9.155012250, 1e-12);
  EXPECT_DOUBLE_EQ(r.sigma_m, 3.1);
  EXPECT_DOUBLE_EQ(r.speed_mps, 1.502);
  EXPECT_EQ(r.time, "2023-06-15T12:00:01.000Z");
  EXPECT_TRUE(std::isnan(r.depth_m));
}

// gpsd (3.22, Debian) puts an echo sounder's DBT into its TPV as "depth" (gpsfake on the shared
// sounder.log: {"class":"TPV",...,"mode":2,"lat":51.331350000,"lon":1.419483333,"depth":2.300}).
TEST(GpsdReport, TpvCarriesTheSoundersDepth) {
  const auto r = parse_gpsd_report(R"({"class":"TPV","device":"/dev/pts/3","status":2,"mode":2,"lat":51.331350000,)"
                                   R"("lon":1.419483333,"magvar":0.4,"depth":2.300})");
  EXPECT_EQ(r.kind, GpsdReport::Kind::Tpv);
  EXPECT_TRUE(r.has_position);
  EXPECT_DOUBLE_EQ(r.depth_m, 2.3);
  EXPECT_TRUE(std::isnan(parse_gpsd_report(R"({"class":"TPV","mode":2,"lat":51.3,"lon":1.4,"depth":-1})").depth_m));
}

// AIS reports as gpsd sends them unscaled (lines of the shared ais-nmea.log.chk and
// ais-18-27.log.chk): raw 1/10000 minute positions, 0.1 kn and 0.1° (type 27: 1/10 minute, kn, °).
TEST(GpsdReport, DecodesAisPositionReportsInRawUnits) {
  const auto a = parse_gpsd_report(
      R"({"class":"AIS","type":1,"repeat":0,"mmsi":244660274,"scaled":false,"status":0,"turn":-128,"speed":83,)"
      R"("accuracy":false,"lon":3406970,"lat":31713237,"course":2153,"heading":511,"second":47})");
  EXPECT_EQ(a.kind, GpsdReport::Kind::Ais);
  EXPECT_EQ(a.ais_type, 1);
  EXPECT_EQ(a.mmsi, 244660274u);
  ASSERT_TRUE(a.has_position);
  EXPECT_NEAR(math::rad_to_deg(a.lat_rad), 31713237 / 600000.0, 1e-12);  // 52.855395° N
  EXPECT_NEAR(math::rad_to_deg(a.lon_rad), 3406970 / 600000.0, 1e-12);   // 5.678283° E
  EXPECT_NEAR(a.speed_mps, 8.3 * 1852.0 / 3600.0, 1e-12);
  EXPECT_NEAR(a.course_rad, deg_to_rad(215.3), 1e-12);
  const auto b = parse_gpsd_report(
      R"({"class":"AIS","type":27,"repeat":0,"mmsi":230108610,"scaled":false,"status":0,"accuracy":false,)"
      R"("lon":14978,"lat":36098,"speed":1,"course":30,"raim":false,"gnss":true})");
  ASSERT_TRUE(b.has_position);
  EXPECT_NEAR(math::rad_to_deg(b.lat_rad), 36098 / 600.0, 1e-12);
  EXPECT_NEAR(b.speed_mps, 1852.0 / 3600.0, 1e-12);
  EXPECT_NEAR(b.course_rad, deg_to_rad(30.0), 1e-12);
  const auto scaled = parse_gpsd_report(
      R"({"class":"AIS","type":18,"mmsi":244014164,"scaled":true,"speed":12.5,"lon":5.70718,"lat":52.84119,"course":90.0})");
  EXPECT_NEAR(math::rad_to_deg(scaled.lat_rad), 52.84119, 1e-12);
  EXPECT_NEAR(scaled.speed_mps, 12.5 * 1852.0 / 3600.0, 1e-12);
}

TEST(GpsdReport, AisNotAvailableValuesGiveNoPositionCourseOrSpeed) {
  const auto a = parse_gpsd_report(
      R"({"class":"AIS","type":18,"mmsi":244014164,"scaled":false,"speed":1023,"lon":108600000,"lat":54600000,"course":3600})");
  EXPECT_EQ(a.kind, GpsdReport::Kind::Ais);
  EXPECT_FALSE(a.has_position);
  EXPECT_TRUE(std::isnan(a.speed_mps));
  EXPECT_TRUE(std::isnan(a.course_rad));
}

TEST(GpsdReport, DecodesAisStaticDataNameAndLength) {
  const auto s = parse_gpsd_report(
      R"({"class":"AIS","type":5,"repeat":0,"mmsi":371255000,"scaled":false,"imo":9266633,"callsign":"HP6683",)"
      R"("shipname":"SEA ENTERPRISE","shiptype":90,"to_bow":13,"to_stern":15,"to_port":1,"to_starboard":6})");
  EXPECT_EQ(s.ais_type, 5);
  EXPECT_FALSE(s.has_position);
  EXPECT_EQ(s.shipname, "SEA ENTERPRISE");
  EXPECT_EQ(s.length_m, 28.0);
  const auto b = parse_gpsd_report(
      R"({"class":"AIS","type":24,"repeat":0,"mmsi":211736530,"scaled":false,"shipname":"LIBERTAS","shiptype":37,)"
      R"("to_bow":8,"to_stern":3,"to_port":3,"to_starboard":1})");
  EXPECT_EQ(b.shipname, "LIBERTAS");
  EXPECT_EQ(b.length_m, 11.0);
}

TEST(GpsdReport, TpvWithoutFixHasNoPosition) {
  const auto r = parse_gpsd_report(R"({"class":"TPV","device":"/dev/ttyUSB0","mode":1})");
  EXPECT_EQ(r.kind, GpsdReport::Kind::Tpv);
  EXPECT_EQ(r.mode, 1);
  EXPECT_FALSE(r.has_position);
}

TEST(GpsdReport, DecodesAttSkyVersionAndError) {
  const auto att = parse_gpsd_report(R"({"class":"ATT","device":"/dev/pts/1","heading":271.1,"rot":-3.2})");
  EXPECT_EQ(att.kind, GpsdReport::Kind::Att);
  EXPECT_NEAR(att.heading_rad, deg_to_rad(271.1), 1e-12);
  EXPECT_NEAR(att.rot_rps, deg_to_rad(-3.2) / 60.0, 1e-15);
  const auto sky = parse_gpsd_report(
      R"({"class":"SKY","satellites":[{"PRN":5,"used":true},{"PRN":13,"used":false},{"PRN":15,"used":true}]})");
  EXPECT_EQ(sky.kind, GpsdReport::Kind::Sky);
  EXPECT_EQ(sky.satellites_used, 2);
  const auto ver = parse_gpsd_report(R"({"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14})");
  EXPECT_EQ(ver.kind, GpsdReport::Kind::Version);
  EXPECT_EQ(ver.message, "3.22");
  const auto err = parse_gpsd_report(R"({"class":"ERROR","message":"Unrecognized request '?FOO'"})");
  EXPECT_EQ(err.kind, GpsdReport::Kind::Error);
}

TEST(GpsdReport, IgnoresGarbageAndWrongTypes) {
  EXPECT_EQ(parse_gpsd_report("not json").kind, GpsdReport::Kind::None);
  EXPECT_EQ(parse_gpsd_report(R"({"class":7})").kind, GpsdReport::Kind::None);
  EXPECT_EQ(parse_gpsd_report(R"([1,2])").kind, GpsdReport::Kind::None);
  const auto r = parse_gpsd_report(R"({"class":"TPV","mode":3,"lat":"38.7","lon":-9.1})");
  EXPECT_FALSE(r.has_position);
  const auto far = parse_gpsd_report(R"({"class":"TPV","mode":3,"lat":91.0,"lon":-9.1})");
  EXPECT_FALSE(far.has_position);
}

}  // namespace
}  // namespace gannet::drivers
