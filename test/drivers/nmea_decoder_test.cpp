#include "gannet/drivers/nmea_decoder.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "alloc_counter.hpp"
#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using nlohmann::json;

std::string with_checksum(const std::string& body, bool lower = false) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char cs[3];
  std::snprintf(cs, sizeof cs, lower ? "%02x" : "%02X", sum);
  return "$" + body + "*" + cs + "\r\n";
}

struct FeedResult {
  std::vector<NmeaSentence> accepted;
  std::vector<NmeaReject> rejected;
};

FeedResult feed_all(NmeaDecoder& d, std::string_view bytes) {
  FeedResult r;
  for (const char c : bytes) {
    const NmeaFeed f = d.feed(c);
    if (f == NmeaFeed::Accepted) r.accepted.push_back(d.sentence());
    if (f == NmeaFeed::Rejected) r.rejected.push_back(d.last_reject());
  }
  return r;
}

FeedResult feed_all(std::string_view bytes) {
  NmeaDecoder d;
  return feed_all(d, bytes);
}

template <class T>
T only_as(const FeedResult& r) {
  EXPECT_EQ(r.accepted.size(), 1u);
  EXPECT_TRUE(r.rejected.empty());
  if (r.accepted.size() != 1 || !std::holds_alternative<T>(r.accepted[0].data)) {
    ADD_FAILURE() << "not exactly one sentence of the expected type";
    return T{};
  }
  return std::get<T>(r.accepted[0].data);
}

NmeaReject only_reject(const FeedResult& r) {
  EXPECT_TRUE(r.accepted.empty());
  EXPECT_EQ(r.rejected.size(), 1u);
  return r.rejected.empty() ? NmeaReject::None : r.rejected[0];
}

double deg(double rad) { return math::rad_to_deg(rad); }

// ---------------------------------------------------------------------------------- framing

TEST(NmeaDecoder, AcceptsSentenceWithCorrectChecksum) {
  const auto g = only_as<NmeaGga>(feed_all(
      "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n"));
  EXPECT_NEAR(deg(g.lat_rad), 48.1173, 1e-9);
  EXPECT_NEAR(deg(g.lon_rad), 11.516666667, 1e-9);
  EXPECT_EQ(g.quality, 1);
  EXPECT_EQ(g.satellites, 8);
  EXPECT_DOUBLE_EQ(g.altitude_msl_m, 545.4);
  ASSERT_TRUE(g.utc.has_value());
  EXPECT_EQ(g.utc->count(), ((12 * 60 + 35) * 60 + 19) * 1000);
}

TEST(NmeaDecoder, RejectsSentenceWithBadChecksum) {
  NmeaDecoder d;
  const auto r = feed_all(d, "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48\r\n");
  EXPECT_EQ(only_reject(r), NmeaReject::BadChecksum);
  EXPECT_EQ(d.received_checksum(), 0x48);
  EXPECT_EQ(d.computed_checksum(), 0x47);
  EXPECT_EQ(d.stats().bad_checksum, 1u);
}

TEST(NmeaDecoder, CommitsNothingWhenChecksumFails) {
  NmeaDecoder d;
  feed_all(d, with_checksum("GPHDT,10.0,T"));
  ASSERT_EQ(d.sentence().type, NmeaType::Hdt);
  const auto r = feed_all(d, "$GPHDT,20.0,T*00\r\n");
  EXPECT_EQ(only_reject(r), NmeaReject::BadChecksum);
  EXPECT_NEAR(deg(std::get<NmeaHdt>(d.sentence().data).heading_rad), 10.0, 1e-12);
}

TEST(NmeaDecoder, AcceptsLowerCaseChecksum) {
  const std::string s = with_checksum("VWVBW,2.95,-0.02,A,2.91,0.05,A", true);
  ASSERT_NE(s.find("*6c"), std::string::npos);
  only_as<NmeaVbw>(feed_all(s));
}

TEST(NmeaDecoder, RejectsSentenceWithoutChecksum) {
  EXPECT_EQ(only_reject(feed_all("$GPHDT,10.0,T\r\n")), NmeaReject::NoChecksum);
}

TEST(NmeaDecoder, CommitsOnSecondChecksumDigitWithoutLineEnd) {
  NmeaDecoder d;
  const std::string s = with_checksum("GPHDT,10.0,T");
  const std::string no_eol = s.substr(0, s.size() - 2);
  for (std::size_t i = 0; i + 1 < no_eol.size(); ++i) ASSERT_EQ(d.feed(no_eol[i]), NmeaFeed::Pending);
  EXPECT_EQ(d.feed(no_eol.back()), NmeaFeed::Accepted);
}

TEST(NmeaDecoder, DoubleDollarStartIsARestart) {
  const std::string s = "$" + with_checksum("GPHDT,10.0,T");
  ASSERT_EQ(s.substr(0, 2), "$$");
  only_as<NmeaHdt>(feed_all(s));
}

TEST(NmeaDecoder, SentenceCutByNewStartIsFramingAndTheNextDecodes) {
  const auto r = feed_all("$GPRMC,160433,A,4717.11" + with_checksum("GPHDT,10.0,T"));
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0], NmeaReject::BadFraming);
  EXPECT_EQ(r.accepted.size(), 1u);
}

TEST(NmeaDecoder, KeepsTheTextOfASentenceCutByNewStart) {
  NmeaDecoder d;
  const std::string cut = "$GPRMC,160433,A,4717.11$";
  NmeaFeed last = NmeaFeed::Pending;
  for (const char c : cut) last = d.feed(c);
  EXPECT_EQ(last, NmeaFeed::Rejected);
  EXPECT_EQ(d.body(), "GPRMC,160433,A,4717.11");
}

TEST(NmeaDecoder, BinaryByteInsideSentenceIsFraming) {
  std::string s = with_checksum("GPHDT,10.0,T");
  s[5] = '\x81';
  EXPECT_EQ(only_reject(feed_all(s)), NmeaReject::BadFraming);
}

TEST(NmeaDecoder, NulByteInsideSentenceIsFraming) {
  std::string s = with_checksum("GPHDT,10.0,T");
  s[5] = '\0';
  EXPECT_EQ(only_reject(feed_all(s)), NmeaReject::BadFraming);
}

TEST(NmeaDecoder, OverlongSentenceIsFraming) {
  const std::string body = "GPTXT," + std::string(NmeaDecoder::kMaxBody, 'x');
  EXPECT_EQ(only_reject(feed_all(with_checksum(body))), NmeaReject::BadFraming);
}

TEST(NmeaDecoder, NonHexChecksumDigitIsFraming) {
  EXPECT_EQ(only_reject(feed_all("$GPHDT,10.0,T*G1\r\n")), NmeaReject::BadFraming);
}

TEST(NmeaDecoder, GarbageBetweenSentencesIsCountedAndIgnored) {
  NmeaDecoder d;
  const std::string noise = "\xB5\x62\x01\x07\x00\xFF\r\n";
  const auto r = feed_all(d, noise + with_checksum("GPHDT,10.0,T") + noise);
  EXPECT_EQ(r.accepted.size(), 1u);
  EXPECT_TRUE(r.rejected.empty());
  EXPECT_EQ(d.stats().garbage_bytes, 2 * noise.size() + 2);  // + the sentence's own CR LF
}

TEST(NmeaDecoder, ProprietarySentenceIsUnsupported) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("PGRME,7.2,M,11.4,M,13.5,M"))),
            NmeaReject::Unsupported);
}

TEST(NmeaDecoder, UnknownStandardSentenceIsUnsupported) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGSV,1,1,00"))), NmeaReject::Unsupported);
}

TEST(NmeaDecoder, LowerCaseAddressIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("gphdt,10.0,T"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, DecodesEveryTalker) {
  for (const char* talker : {"GP", "GN", "GL", "GA", "GB", "HE", "HC", "VD", "VW", "II", "IN"}) {
    const auto r = feed_all(with_checksum(std::string(talker) + "HDT,10.0,T"));
    ASSERT_EQ(r.accepted.size(), 1u) << talker;
    EXPECT_EQ(std::string(r.accepted[0].talker.data(), 2), talker);
  }
}

// ----------------------------------------------------------------------------------- fields

TEST(NmeaDecoder, EmptyFieldsDecodeAsAbsent) {
  const auto g = only_as<NmeaGga>(feed_all(with_checksum("GPGGA,,,,,,0,,,,,,,,")));
  EXPECT_FALSE(g.utc.has_value());
  EXPECT_TRUE(std::isnan(g.lat_rad));
  EXPECT_TRUE(std::isnan(g.lon_rad));
  EXPECT_EQ(g.satellites, -1);
  EXPECT_TRUE(std::isnan(g.hdop));
  EXPECT_TRUE(std::isnan(g.altitude_msl_m));
  EXPECT_EQ(g.dgps_station, -1);
}

TEST(NmeaDecoder, SouthAndWestAreNegative) {
  const auto g = only_as<NmeaGga>(feed_all(with_checksum("GPGGA,000000,3351.000,S,15112.000,W,1,,,,,,,,")));
  EXPECT_NEAR(deg(g.lat_rad), -33.85, 1e-12);
  EXPECT_NEAR(deg(g.lon_rad), -151.2, 1e-12);
}

TEST(NmeaDecoder, LatitudeMinutesOfSixtyIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGGA,000000,4860.000,N,01131.000,E,1,,,,,,,,"))),
            NmeaReject::BadField);
}

TEST(NmeaDecoder, LatitudeBeyondNinetyIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGGA,000000,9100.000,N,01131.000,E,1,,,,,,,,"))),
            NmeaReject::BadField);
}

TEST(NmeaDecoder, LatitudeWithoutHemisphereIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGGA,000000,4807.038,,01131.000,E,1,,,,,,,,"))),
            NmeaReject::BadField);
}

TEST(NmeaDecoder, NonNumericFieldIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPHDT,1O.0,T"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, TruncatedSentenceIsTooFewFields) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGGA,123519,4807.038,N"))), NmeaReject::TooFewFields);
}

TEST(NmeaDecoder, TimeWithFractionKeepsMilliseconds) {
  const auto g = only_as<NmeaGst>(feed_all(with_checksum("GPGST,235959.987,1,1,1,0,1,1,1")));
  ASSERT_TRUE(g.utc.has_value());
  EXPECT_EQ(g.utc->count(), 86399 * 1000 + 987);
}

TEST(NmeaDecoder, TimeWithHoursPastTwentyThreeIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPGST,240000.00,1,1,1,0,1,1,1"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, RmcTwoDigitYearsPivotAtEighty) {
  using namespace std::chrono;
  const auto a = only_as<NmeaRmc>(feed_all(with_checksum("GPRMC,000000,A,,,,,,,311279,,")));
  const auto b = only_as<NmeaRmc>(feed_all(with_checksum("GPRMC,000000,A,,,,,,,010179,,")));
  ASSERT_TRUE(a.date && b.date);
  EXPECT_EQ(*a.date, year_month_day{year{2079} / December / 31});
  EXPECT_EQ(*b.date, year_month_day{year{2079} / January / 1});
  const auto c = only_as<NmeaRmc>(feed_all(with_checksum("GPRMC,000000,A,,,,,,,010180,,")));
  EXPECT_EQ(*c.date, year_month_day{year{1980} / January / 1});
}

TEST(NmeaDecoder, RmcImpossibleDateIsABadFieldWarning) {
  NmeaDecoder d;
  const auto r = feed_all(d, with_checksum("GPRMC,000000,A,,,,,,,300223,,"));
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_EQ(r.accepted[0].warning, NmeaReject::BadField);
  EXPECT_EQ(r.accepted[0].warning_field, 9);
  EXPECT_FALSE(std::get<NmeaRmc>(r.accepted[0].data).date.has_value());
  EXPECT_EQ(d.stats().bad_field_warnings, 1u);
  EXPECT_EQ(d.stats().bad_field, 0u);
}

// The RMC of gpsd's GPS-320FW week-rollover log (gp-320fw-2019-04-06-overflow.log, line 14)
// with the date field as the issue reports it from that receiver: "2208-1". gpsd keeps the
// position (its .chk: lat 48.149963333, lon 11.584666667) and drops the date.
TEST(NmeaDecoder, RmcWithRolloverDateKeepsPositionAsBadFieldWarning) {
  NmeaDecoder d;
  const auto r = feed_all(d, with_checksum("GPRMC,235724.02,A,4808.9978,N,01135.0800,E,000.0,000.0,2208-1,003.0,E,A"));
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_TRUE(r.rejected.empty());
  const auto& rmc = std::get<NmeaRmc>(r.accepted[0].data);
  EXPECT_NEAR(deg(rmc.lat_rad), 48.149963333, 1e-9);
  EXPECT_NEAR(deg(rmc.lon_rad), 11.584666667, 1e-9);
  EXPECT_TRUE(rmc.status_valid);
  ASSERT_TRUE(rmc.utc.has_value());
  EXPECT_EQ(rmc.utc->count(), 86244 * 1000 + 20);
  EXPECT_FALSE(rmc.date.has_value());
  EXPECT_NEAR(deg(rmc.magnetic_variation_rad), 3.0, 1e-12);
  EXPECT_EQ(r.accepted[0].warning, NmeaReject::BadField);
  EXPECT_EQ(r.accepted[0].warning_field, 9);
  EXPECT_EQ(d.stats().accepted, 1u);
  EXPECT_EQ(d.stats().bad_field_warnings, 1u);
  EXPECT_EQ(d.stats().malformed(), 0u);
  const json j = json::parse(nmea_sentence_json(r.accepted[0]));
  EXPECT_EQ(j["warning"], "bad_field");
  EXPECT_EQ(j["warning_field"], 9);
  EXPECT_TRUE(j["date"].is_null());
}

TEST(NmeaDecoder, GgaWithMalformedTimeKeepsPositionAsBadFieldWarning) {
  NmeaDecoder d;
  const auto r = feed_all(d, with_checksum("GPGGA,23:57:24,4808.9978,N,01135.0800,E,1,04,01.4,00464.4,M,0046.2,M,,"));
  ASSERT_EQ(r.accepted.size(), 1u);
  const auto& g = std::get<NmeaGga>(r.accepted[0].data);
  EXPECT_FALSE(g.utc.has_value());
  EXPECT_NEAR(deg(g.lat_rad), 48.149963333, 1e-9);
  EXPECT_EQ(g.quality, 1);
  EXPECT_EQ(r.accepted[0].warning_field, 1);
  EXPECT_EQ(d.stats().bad_field_warnings, 1u);
}

TEST(NmeaDecoder, RmcWithMalformedTimeKeepsPositionAndDate) {
  const auto r = feed_all(with_checksum("GPRMC,2357x4,A,4808.9978,N,01135.0800,E,000.0,000.0,060419,003.0,E,A"));
  ASSERT_EQ(r.accepted.size(), 1u);
  const auto& rmc = std::get<NmeaRmc>(r.accepted[0].data);
  EXPECT_FALSE(rmc.utc.has_value());
  ASSERT_TRUE(rmc.date.has_value());
  EXPECT_EQ(*rmc.date, std::chrono::year_month_day{std::chrono::year{2019} / std::chrono::April / 6});
  EXPECT_EQ(r.accepted[0].warning_field, 1);
}

TEST(NmeaDecoder, RmcWithMalformedDateAndBadPositionIsRejected) {
  NmeaDecoder d;
  EXPECT_EQ(only_reject(feed_all(d, with_checksum("GPRMC,235724.02,A,4860.0000,N,01135.0800,E,0,0,2208-1,,"))),
            NmeaReject::BadField);
  EXPECT_EQ(d.stats().bad_field, 1u);
  EXPECT_EQ(d.stats().bad_field_warnings, 0u);
}

TEST(NmeaDecoder, RmcWithMalformedDateAndBadChecksumIsRejectedByChecksum) {
  std::string line = with_checksum("GPRMC,235724.02,A,4808.9978,N,01135.0800,E,000.0,000.0,2208-1,003.0,E,A");
  line[line.size() - 3] = line[line.size() - 3] == '0' ? '1' : '0';
  EXPECT_EQ(only_reject(feed_all(line)), NmeaReject::BadChecksum);
}

TEST(NmeaDecoder, ZdaWithMalformedDateIsStillRejected) {
  // ZDA carries nothing but the date and time: no position to keep.
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPZDA,235724.02,31,02,2019,00,00"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, RmcStatusOtherThanAOrVIsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("GPRMC,000000,X,,,,,,,150623,,"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, VtgLegacyFormWithoutUnitLetters) {
  const auto v = only_as<NmeaVtg>(feed_all(with_checksum("GPVTG,054.7,034.4,005.5,010.2")));
  EXPECT_NEAR(deg(v.course_true_rad), 54.7, 1e-12);
  EXPECT_NEAR(deg(v.course_magnetic_rad), 34.4, 1e-12);
  EXPECT_NEAR(v.speed_mps, 5.5 * 1852.0 / 3600.0, 1e-12);
}

TEST(NmeaDecoder, VtgUsesKilometresPerHourWhenKnotsAreEmpty) {
  const auto v = only_as<NmeaVtg>(feed_all(with_checksum("GPVTG,10.0,T,,M,,N,36.0,K,A")));
  EXPECT_NEAR(v.speed_mps, 10.0, 1e-12);
}

TEST(NmeaDecoder, RotNegativeIsBowToPort) {
  const auto r = only_as<NmeaRot>(feed_all(with_checksum("HEROT,-60.0,A")));
  EXPECT_TRUE(r.valid);
  EXPECT_NEAR(r.rate_rps, -math::deg_to_rad(1.0), 1e-15);
}

TEST(NmeaDecoder, HdgWestIsNegative) {
  const auto h = only_as<NmeaHdg>(feed_all(with_checksum("HCHDG,98.3,1.5,W,12.6,E")));
  EXPECT_NEAR(deg(h.deviation_rad), -1.5, 1e-12);
  EXPECT_NEAR(deg(h.variation_rad), 12.6, 1e-12);
}

TEST(NmeaDecoder, HeadingAbove360IsBadField) {
  EXPECT_EQ(only_reject(feed_all(with_checksum("HEHDT,360.5,T"))), NmeaReject::BadField);
}

TEST(NmeaDecoder, VbwBodyAxesAndValidity) {
  const auto v = only_as<NmeaVbw>(feed_all(with_checksum("VDVBW,-1.0,2.0,A,3.0,-4.0,V")));
  const double k = 1852.0 / 3600.0;
  EXPECT_NEAR(v.water_long_mps, -1.0 * k, 1e-12);
  EXPECT_NEAR(v.water_trans_mps, 2.0 * k, 1e-12);
  EXPECT_TRUE(v.water_valid);
  EXPECT_NEAR(v.ground_trans_mps, -4.0 * k, 1e-12);
  EXPECT_FALSE(v.ground_valid);
}

TEST(NmeaDecoder, ZdaDateAndZone) {
  using namespace std::chrono;
  const auto z = only_as<NmeaZda>(feed_all(with_checksum("GPZDA,201530.00,04,07,2002,-03,30")));
  ASSERT_TRUE(z.date);
  EXPECT_EQ(*z.date, year_month_day{year{2002} / July / 4});
  EXPECT_EQ(z.zone_hours, -3);
  EXPECT_EQ(z.zone_minutes, 30);
}

TEST(NmeaDecoder, GsaListsOnlyNonEmptyPrns) {
  const auto g = only_as<NmeaGsa>(feed_all(with_checksum("GPGSA,M,2,,07,,,,,,,,,,19,3.0,2.0,2.2")));
  ASSERT_EQ(g.prn_count, 2u);
  EXPECT_EQ(g.prns[0], 7);
  EXPECT_EQ(g.prns[1], 19);
  EXPECT_EQ(g.selection, 'M');
  EXPECT_EQ(g.fix_type, 2);
}

// ---------------------------------------------------------------- properties and real-time

// GLL, the position sentence of sounders, older receivers and the NMEA 2.3 mode field
// (NMEA 0183 4.10 §GLL: lat, N/S, lon, E/W, UTC, status A/V, mode).
TEST(NmeaDecoder, GllPositionTimeStatusAndMode) {
  const auto r = feed_all(with_checksum("ECGLL,3844.600,N,00909.300,W,164326.50,A,D"));
  const auto g = only_as<NmeaGll>(r);
  EXPECT_EQ(r.accepted[0].type, NmeaType::Gll);
  EXPECT_NEAR(deg(g.lat_rad), 38.743333333, 1e-9);
  EXPECT_NEAR(deg(g.lon_rad), -9.155, 1e-9);
  ASSERT_TRUE(g.utc.has_value());
  EXPECT_EQ(g.utc->count(), (16 * 3600 + 43 * 60 + 26) * 1000 + 500);
  EXPECT_TRUE(g.status_valid);
  EXPECT_EQ(g.mode, 'D');
  const json j = json::parse(nmea_sentence_json(r.accepted[0]));
  EXPECT_EQ(j["type"], "GLL");
  EXPECT_EQ(j["mode"], "D");
}

TEST(NmeaDecoder, GllWithoutFixAndTheNmea15FormWithPositionOnly) {
  const auto none = only_as<NmeaGll>(feed_all(with_checksum("GPGLL,,,,,,V,N")));
  EXPECT_TRUE(std::isnan(none.lat_rad));
  EXPECT_FALSE(none.status_valid);
  EXPECT_EQ(none.mode, 'N');
  // NMEA 1.5: the position alone, no time and no status: nothing says it is bad.
  const auto old = only_as<NmeaGll>(feed_all(with_checksum("GPGLL,5213.1439,S,02100.6511,E")));
  EXPECT_NEAR(deg(old.lat_rad), -52.219065, 1e-9);
  EXPECT_FALSE(old.utc.has_value());
  EXPECT_TRUE(old.status_valid);
  EXPECT_EQ(old.mode, '\0');
  EXPECT_EQ(feed_all(with_checksum("GPGLL,5213.1439,N,02100.6511,E,093802,X,A")).rejected,
            std::vector<NmeaReject>{NmeaReject::BadField});
  EXPECT_EQ(feed_all(with_checksum("GPGLL,5213.1439,N,02100.6511")).rejected, std::vector<NmeaReject>{NmeaReject::TooFewFields});
}

TEST(NmeaDecoder, GllWithMalformedTimeKeepsPositionAsBadFieldWarning) {
  const auto r = feed_all(with_checksum("GPGLL,5213.1439,N,02100.6511,E,09:38:02,A,A"));
  const auto g = only_as<NmeaGll>(r);
  EXPECT_FALSE(g.utc.has_value());
  EXPECT_NEAR(deg(g.lat_rad), 52.219065, 1e-9);
  EXPECT_EQ(r.accepted[0].warning, NmeaReject::BadField);
  EXPECT_EQ(r.accepted[0].warning_field, 5);
}

// GNS: one mode letter per constellation; the fix is good when any constellation's is.
TEST(NmeaDecoder, GnsModesPerConstellationAndNavigationalStatus) {
  const auto r = feed_all(with_checksum("GNGNS,120213.000,5957.0062,N,01100.6429,E,NDD,11,1.3,168.9,39.5,,,V"));
  const auto g = only_as<NmeaGns>(r);
  EXPECT_EQ(r.accepted[0].type, NmeaType::Gns);
  EXPECT_NEAR(deg(g.lat_rad), 59.950103333, 1e-9);
  EXPECT_NEAR(deg(g.lon_rad), 11.010715, 1e-9);
  EXPECT_EQ(std::string(g.modes.data()), "NDD");
  EXPECT_TRUE(g.has_fix());
  EXPECT_EQ(g.satellites, 11);
  EXPECT_DOUBLE_EQ(g.hdop, 1.3);
  EXPECT_DOUBLE_EQ(g.altitude_msl_m, 168.9);
  EXPECT_DOUBLE_EQ(g.geoid_separation_m, 39.5);
  EXPECT_TRUE(std::isnan(g.dgps_age_s));
  EXPECT_EQ(g.nav_status, 'V');
  EXPECT_FALSE(only_as<NmeaGns>(feed_all(with_checksum("GPGNS,120214.000,,,,,NN,00,,,,,"))).has_fix());
  EXPECT_EQ(feed_all(with_checksum("GNGNS,120213.000,5957.0062,N,01100.6429,E,N1D,11,1.3,168.9,39.5,,")).rejected,
            std::vector<NmeaReject>{NmeaReject::BadField});
  EXPECT_EQ(json::parse(nmea_sentence_json(r.accepted[0]))["modes"], "NDD");
}

// DBT: depth below the transducer in feet, metres and fathoms; metres preferred, else feet,
// else fathoms.
TEST(NmeaDecoder, DbtDepthFromWhicheverUnitIsFilled) {
  const auto r = feed_all(with_checksum("SDDBT,7.7,f,2.3,M,1.3,F"));
  EXPECT_DOUBLE_EQ(only_as<NmeaDbt>(r).depth_m, 2.3);
  EXPECT_EQ(r.accepted[0].type, NmeaType::Dbt);
  EXPECT_NEAR(only_as<NmeaDbt>(feed_all(with_checksum("SDDBT,10.0,f,,M,,F"))).depth_m, 3.048, 1e-12);
  EXPECT_NEAR(only_as<NmeaDbt>(feed_all(with_checksum("SDDBT,,f,,M,2.0,F"))).depth_m, 3.6576, 1e-12);
  EXPECT_TRUE(std::isnan(only_as<NmeaDbt>(feed_all(with_checksum("SDDBT,,f,,M,,F"))).depth_m));  // lost the bottom
  EXPECT_EQ(feed_all(with_checksum("SDDBT,7.7,f,2.3,F,1.3,F")).rejected, std::vector<NmeaReject>{NmeaReject::BadField});
  EXPECT_EQ(feed_all(with_checksum("SDDBT,-7.7,f,-2.3,M,-1.3,F")).rejected, std::vector<NmeaReject>{NmeaReject::BadField});
}

// DPT: depth relative to the transducer and its offset (+ to the waterline, - to the keel).
TEST(NmeaDecoder, DptDepthOffsetAndRange) {
  const auto d = only_as<NmeaDpt>(feed_all(with_checksum("SDDPT,12.4,0.5,100")));
  EXPECT_DOUBLE_EQ(d.depth_m, 12.4);
  EXPECT_DOUBLE_EQ(d.offset_m, 0.5);
  EXPECT_DOUBLE_EQ(d.max_range_m, 100.0);
  const auto keel = only_as<NmeaDpt>(feed_all(with_checksum("SDDPT,3.2,-0.8")));  // NMEA 2.x: no range
  EXPECT_DOUBLE_EQ(keel.offset_m, -0.8);
  EXPECT_TRUE(std::isnan(keel.max_range_m));
  EXPECT_EQ(feed_all(with_checksum("SDDPT,deep,0.5")).rejected, std::vector<NmeaReject>{NmeaReject::BadField});
}

TEST(NmeaDecoder, RandomPositionsRoundTripThroughTheText) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> lat(-89.999, 89.999);
  std::uniform_real_distribution<double> lon(-179.999, 179.999);
  NmeaDecoder d;
  for (int i = 0; i < 2000; ++i) {
    const double la = lat(rng);
    const double lo = lon(rng);
    const double ala = std::abs(la);
    const double alo = std::abs(lo);
    char body[128];
    // 7 decimals of minutes: 1.9e-4 m resolution, as RTK receivers print.
    std::snprintf(body, sizeof body, "GNGGA,120000.00,%02d%010.7f,%c,%03d%010.7f,%c,4,20,0.6,1.0,M,,M,,",
                  static_cast<int>(ala), (ala - std::floor(ala)) * 60.0, la < 0 ? 'S' : 'N',
                  static_cast<int>(alo), (alo - std::floor(alo)) * 60.0, lo < 0 ? 'W' : 'E');
    const auto r = feed_all(d, with_checksum(body));
    ASSERT_EQ(r.accepted.size(), 1u) << body;
    const auto& g = std::get<NmeaGga>(r.accepted[0].data);
    EXPECT_NEAR(deg(g.lat_rad), la, 0.5e-7 / 60.0 + 1e-12) << body;  // half the last printed digit of the minutes
    EXPECT_NEAR(deg(g.lon_rad), lo, 0.5e-7 / 60.0 + 1e-12) << body;
  }
}

TEST(NmeaDecoder, EverySingleByteCorruptionOfTheBodyIsRejected) {
  const std::string good = with_checksum("GNRMC,083559.00,A,3844.61522,N,00909.26611,W,2.351,87.52,150623,,,A");
  const std::size_t star = good.find('*');
  std::size_t trials = 0;
  for (std::size_t pos = 1; pos < star; ++pos) {
    for (int v = 0x20; v < 0x7f; ++v) {
      const char c = static_cast<char>(v);
      if (c == good[pos] || c == '*' || c == '$' || c == '!') continue;
      std::string bad = good;
      bad[pos] = c;
      const auto r = feed_all(bad);
      ASSERT_TRUE(r.accepted.empty()) << bad;
      ++trials;
    }
  }
  EXPECT_GT(trials, 5000u);
}

TEST(NmeaDecoder, RandomBytesNeverCrashAndCountersAddUp) {
  std::mt19937_64 rng(11);
  NmeaDecoder d;
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  const std::string alphabet = "$!*,.0123456789ABCDEFGPNSEWMTV\r\n\x01\xb5";
  for (int i = 0; i < 200000; ++i) {
    const char c = alphabet[rng() % alphabet.size()];
    const NmeaFeed f = d.feed(c);
    accepted += f == NmeaFeed::Accepted;
    rejected += f == NmeaFeed::Rejected;
  }
  const NmeaStats& s = d.stats();
  EXPECT_EQ(s.accepted, accepted);
  EXPECT_EQ(s.rejected_checksum() + s.malformed() + s.unsupported, rejected);
  EXPECT_GT(rejected, 0u);
}

TEST(NmeaDecoder, FeedingAllocatesNothing) {
  const std::string log = with_checksum("GNRMC,083559.00,A,3844.61522,N,00909.26611,W,2.351,87.52,150623,,,A") +
                          with_checksum("GNGGA,083559.00,3844.61522,N,00909.26611,W,1,12,0.79,12.3,M,51.9,M,,") +
                          with_checksum("GNGSA,A,3,05,13,15,18,20,23,24,29,,,,,1.41,0.79,1.17,1") +
                          with_checksum("VDVBW,3.12,-0.08,A,3.05,0.11,A") + "$GPHDT,1*00\r\n";
  NmeaDecoder d;
  std::uint64_t accepted = 0;
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i)
    for (const char c : log) accepted += d.feed(c) == NmeaFeed::Accepted;
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(accepted, 400u);
}

// ------------------------------------------------------------------ corpus of receiver logs

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

class NmeaCorpus : public ::testing::TestWithParam<const char*> {};

void expect_field(const json& actual, const std::string& key, const json& expected,
                  const std::string& where) {
  ASSERT_TRUE(actual.contains(key)) << where << ": no field " << key;
  const json& a = actual[key];
  if (expected.is_number()) {
    ASSERT_TRUE(a.is_number()) << where << " " << key << " = " << a;
    // lat/lon are printed to 1e-9 degree, everything else to 1e-6; the expected values are
    // written to the same digits, so allow one unit of the last digit.
    const double tol = (key == "lat_deg" || key == "lon_deg") ? 1.1e-9 : 1.1e-6;
    EXPECT_NEAR(a.get<double>(), expected.get<double>(), tol) << where << " " << key;
  } else {
    EXPECT_EQ(a, expected) << where << " " << key;
  }
}

TEST_P(NmeaCorpus, DecodesLikeTheHandWrittenExpectation) {
  const std::string dir = std::string(GANNET_SOURCE_DIR) + "/test/drivers/data/";
  const std::string log = read_file(dir + GetParam() + ".nmea");
  const json expected = json::parse(read_file(dir + GetParam() + ".expected.json"));
  ASSERT_FALSE(log.empty());

  NmeaDecoder d;
  std::vector<json> got;
  std::uint64_t line = 1;
  for (const char c : log) {
    if (d.feed(c) == NmeaFeed::Accepted) got.push_back(json::parse(nmea_sentence_json(d.sentence(), line)));
    if (c == '\n') ++line;
  }
  const NmeaStats& s = d.stats();
  const json& sum = expected["summary"];
  EXPECT_EQ(s.accepted, sum["accepted"].get<std::uint64_t>());
  EXPECT_EQ(s.rejected_checksum(), sum["rejected_checksum"].get<std::uint64_t>());
  EXPECT_EQ(s.malformed(), sum["malformed"].get<std::uint64_t>());
  EXPECT_EQ(s.unsupported, sum["unsupported"].get<std::uint64_t>());
  const json& det = expected["detail"];
  EXPECT_EQ(s.bad_checksum, det["bad_checksum"].get<std::uint64_t>());
  EXPECT_EQ(s.no_checksum, det["no_checksum"].get<std::uint64_t>());
  EXPECT_EQ(s.bad_framing, det["bad_framing"].get<std::uint64_t>());
  EXPECT_EQ(s.bad_field, det["bad_field"].get<std::uint64_t>());
  EXPECT_EQ(s.too_few_fields, det["too_few_fields"].get<std::uint64_t>());

  const json& want = expected["sentences"];
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    const std::string where = std::string(GetParam()) + " #" + std::to_string(i);
    for (const auto& [key, value] : want[i].items()) expect_field(got[i], key, value, where);
  }
}

INSTANTIATE_TEST_SUITE_P(ReceiverLogs, NmeaCorpus,
                         ::testing::Values("ublox_m8n", "garmin_gps18", "sirf_nofix",
                                           "trimble_heading", "doppler_vbw"));

}  // namespace
}  // namespace gannet::drivers
