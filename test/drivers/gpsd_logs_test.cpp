#include "gannet/drivers/nmea_decoder.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "gannet/math/angles.hpp"

// The decoder against real receivers: gpsd's regression logs (GANNET_SHARED_DIR/gpsd-logs,
// read in place) and gpsd's own decoding of them (the .chk files). Every log of the collection
// with NMEA position sentences is tried (found in the directory, not listed here). Every TPV
// that gpsd built from a GGA, RMC, GLL or GNS of the log must be decoded by us at the same UTC
// time of day, to the 1e-9° gpsd prints, and with the same date where the RMC carries one; a
// TPV without a time (a GLL-only sounder: gpsd has no date to make one) at a position we
// decoded, in the log's order.

namespace gannet::drivers {
namespace {

using nlohmann::json;

const std::filesystem::path kLogs = std::filesystem::path(GANNET_SHARED_DIR) / "gpsd-logs";

std::string read_file(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Position {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<std::chrono::year_month_day> date;
};

/// "2019-04-06T23:57:24.020Z" -> milliseconds of the day and the date.
bool parse_iso(const std::string& t, std::int64_t& ms, std::chrono::year_month_day& date) {
  int y = 0, mo = 0, d = 0, hh = 0, mm = 0;
  double ss = 0.0;
  if (std::sscanf(t.c_str(), "%d-%d-%dT%d:%d:%lfZ", &y, &mo, &d, &hh, &mm, &ss) != 6) return false;
  ms = (static_cast<std::int64_t>(hh) * 3600 + mm * 60) * 1000 + std::llround(ss * 1000.0);
  date = std::chrono::year_month_day{std::chrono::year{y}, std::chrono::month{static_cast<unsigned>(mo)},
                                     std::chrono::day{static_cast<unsigned>(d)}};
  return true;
}

/// Where a position sentence keeps its UTC time and its latitude (0-based field numbers, the
/// address being field 0), or nullopt for a type that is not one.
std::optional<std::pair<std::size_t, std::size_t>> position_fields(const std::string& type) {
  if (type == "GGA" || type == "GNS") return std::pair<std::size_t, std::size_t>{1, 2};
  if (type == "RMC") return std::pair<std::size_t, std::size_t>{1, 3};
  if (type == "GLL") return std::pair<std::size_t, std::size_t>{5, 1};
  return std::nullopt;
}

/// UTC times (ms of day) of the log's GGA/RMC/GLL/GNS lines with a correct checksum and a
/// latitude: the fixes gpsd could have taken from a sentence we decode, found without our
/// decoder. `untimed` counts those with a latitude but no time.
std::set<std::int64_t> raw_fix_times(const std::string& log, std::size_t* untimed = nullptr) {
  std::set<std::int64_t> out;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
    const auto star = line.rfind('*');
    if (line.size() < 7 || line[0] != '$' || star == std::string::npos || star + 3 != line.size()) continue;
    const std::string type = line.substr(3, 3);
    const auto where = position_fields(type);
    if (!where) continue;
    unsigned sum = 0;
    for (std::size_t i = 1; i < star; ++i) sum ^= static_cast<unsigned char>(line[i]);
    if (std::strtoul(line.substr(star + 1).c_str(), nullptr, 16) != sum) continue;
    std::vector<std::string> f;
    std::stringstream ss(line.substr(1, star - 1));
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    const auto [time, lat] = *where;
    if (f.size() <= lat + 1 || f[lat].empty()) continue;
    if (f.size() <= time || f[time].size() < 6 || !std::isdigit(static_cast<unsigned char>(f[time][0]))) {
      if (untimed) ++*untimed;
      continue;
    }
    const int hh = std::stoi(f[time].substr(0, 2)), mm = std::stoi(f[time].substr(2, 2));
    const double s = std::stod(f[time].substr(4));
    out.insert((static_cast<std::int64_t>(hh) * 3600 + mm * 60) * 1000 + std::llround(s * 1000.0));
  }
  return out;
}

/// The logs of the collection with a .chk and NMEA position sentences (binary protocols such
/// as skytraq-A8 and ublox-neo-m8n, and AIS-only streams, have none).
std::vector<std::string> nmea_position_logs() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(kLogs, ec)) {
    const auto& path = e.path();
    if (path.extension() != ".log" || !std::filesystem::exists(path.string() + ".chk")) continue;
    std::size_t untimed = 0;
    if (!raw_fix_times(read_file(path), &untimed).empty() || untimed > 0) out.push_back(path.stem().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

class GpsdLog : public ::testing::TestWithParam<std::string> {};
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(GpsdLog);  // without the shared logs there are none

TEST_P(GpsdLog, EveryGpsdFixFromAPositionSentenceIsDecodedAtTheSamePosition) {
  const auto log_path = kLogs / (GetParam() + ".log");
  if (!std::filesystem::exists(log_path)) GTEST_SKIP() << "no " << log_path;
  const std::string log = read_file(log_path);
  const std::string chk = read_file(kLogs / (GetParam() + ".log.chk"));
  ASSERT_FALSE(log.empty());
  ASSERT_FALSE(chk.empty());

  NmeaDecoder d;
  std::multimap<std::int64_t, Position> decoded;
  std::vector<Position> in_order;  // every decoded position, in the log's order
  for (const char c : log) {
    if (d.feed(c) != NmeaFeed::Accepted) continue;
    const NmeaSentence& s = d.sentence();
    std::optional<NmeaTimeOfDay> utc;
    Position p;
    if (const auto* g = std::get_if<NmeaGga>(&s.data)) {
      utc = g->utc, p.lat_deg = math::rad_to_deg(g->lat_rad), p.lon_deg = math::rad_to_deg(g->lon_rad);
    } else if (const auto* r = std::get_if<NmeaRmc>(&s.data)) {
      utc = r->utc, p.lat_deg = math::rad_to_deg(r->lat_rad), p.lon_deg = math::rad_to_deg(r->lon_rad);
      p.date = r->date;
    } else if (const auto* l = std::get_if<NmeaGll>(&s.data)) {
      utc = l->utc, p.lat_deg = math::rad_to_deg(l->lat_rad), p.lon_deg = math::rad_to_deg(l->lon_rad);
    } else if (const auto* n = std::get_if<NmeaGns>(&s.data)) {
      utc = n->utc, p.lat_deg = math::rad_to_deg(n->lat_rad), p.lon_deg = math::rad_to_deg(n->lon_rad);
    }
    if (std::isnan(p.lat_deg) || std::isnan(p.lon_deg)) continue;
    in_order.push_back(p);
    if (utc) decoded.emplace(utc->count(), p);
  }
  const std::set<std::int64_t> raw = raw_fix_times(log);
  auto same_place = [](const Position& p, double lat, double lon) {
    // gpsd prints 9 decimals: half a unit of the last digit plus rounding.
    return std::abs(p.lat_deg - lat) <= 6e-10 && std::abs(p.lon_deg - lon) <= 6e-10;
  };
  std::size_t next = 0;  // in in_order: where the last untimed TPV was found

  std::size_t tpvs = 0, compared = 0, dates = 0, rollovers = 0;
  std::istringstream in(chk);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || j.value("class", "") != "TPV" || !j.contains("lat") || !j.contains("lon")) continue;
    const double lat = j["lat"].get<double>(), lon = j["lon"].get<double>();
    if (!j.contains("time")) {
      // Before gpsd knows the date (the receiver's first epochs; a GLL-only sounder never gives
      // one) it reports no time: the position must be one we decoded, in the log's order.
      const std::size_t from = next;
      while (next < in_order.size() && !same_place(in_order[next], lat, lon)) ++next;
      EXPECT_LT(next, in_order.size()) << GetParam() << ": gpsd's fix without a time " << lat << ", " << lon
                                       << " is not among our decoded positions from the "
                                       << from << "th on";
      if (next == in_order.size()) next = from;
      ++compared;
      continue;
    }
    ++tpvs;
    std::int64_t ms = 0;
    std::chrono::year_month_day date{};
    ASSERT_TRUE(parse_iso(j["time"].get<std::string>(), ms, date)) << j["time"];
    if (!raw.contains(ms)) continue;  // gpsd took it from a proprietary or binary sentence
    const auto [lo, hi] = decoded.equal_range(ms);
    ASSERT_NE(lo, hi) << GetParam() << ": gpsd's fix at " << j["time"] << " was not decoded";
    bool same = false;
    bool date_checked = false;
    for (auto it = lo; it != hi; ++it) {
      if (same_place(it->second, lat, lon)) same = true;
      if (it->second.date) {
        // gpsd moves dates it judges to be before a week-number rollover by 1024 weeks (the
        // neo-m8n log's 2015-03-18 is reported as 2034-11-01); the wire date is ours.
        const auto moved = std::chrono::year_month_day{std::chrono::sys_days{*it->second.date} + std::chrono::weeks{1024}};
        EXPECT_TRUE(*it->second.date == date || moved == date) << GetParam() << " " << j["time"];
        rollovers += (moved == date) ? 1u : 0u;
        date_checked = true;
      }
    }
    EXPECT_TRUE(same) << GetParam() << " " << j["time"] << ": gpsd " << lat << ", " << lon << "; ours "
                      << lo->second.lat_deg << ", " << lo->second.lon_deg;
    ++compared;
    dates += date_checked ? 1 : 0;
  }
  std::printf("%s: %zu TPV with time, %zu compared (%zu with an RMC date, %zu of them moved 1024 weeks by gpsd); decoder %llu accepted, "
              "%llu rejected by checksum, %llu malformed, %llu unsupported, %llu bad_field warnings\n",
              GetParam().c_str(), tpvs, compared, dates, rollovers, static_cast<unsigned long long>(d.stats().accepted),
              static_cast<unsigned long long>(d.stats().rejected_checksum()),
              static_cast<unsigned long long>(d.stats().malformed()),
              static_cast<unsigned long long>(d.stats().unsupported),
              static_cast<unsigned long long>(d.stats().bad_field_warnings));
  EXPECT_GT(compared, 0u) << GetParam() << ": no gpsd fix came from a position sentence";
}

INSTANTIATE_TEST_SUITE_P(ReceiverLogs, GpsdLog, ::testing::ValuesIn(nmea_position_logs()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string n = p.param;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

}  // namespace
}  // namespace gannet::drivers
