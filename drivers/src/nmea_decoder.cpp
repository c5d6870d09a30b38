#include "gannet/drivers/nmea_decoder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using math::deg_to_rad;
using math::knots_to_mps;

constexpr int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;  // some Chinese modules send lower case
  return -1;
}

/// The comma-separated fields of a body; fields past the end read as empty, so optional
/// trailing fields added by later NMEA versions need no special casing.
class Fields {
 public:
  static constexpr std::size_t kMax = 40;
  explicit Fields(std::string_view body) noexcept {
    std::size_t start = 0;
    while (count_ < kMax) {
      const std::size_t comma = body.find(',', start);
      if (comma == std::string_view::npos) {
        f_[count_++] = body.substr(start);
        break;
      }
      f_[count_++] = body.substr(start, comma - start);
      start = comma + 1;
    }
  }
  std::size_t size() const noexcept { return count_; }
  std::string_view operator[](std::size_t i) const noexcept {
    return i < count_ ? f_[i] : std::string_view{};
  }

 private:
  std::array<std::string_view, kMax> f_{};
  std::size_t count_ = 0;
};

bool parse_double(std::string_view s, double& out) noexcept {
  if (s.empty()) {
    out = kNmeaAbsent;
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  double v = 0.0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, std::chars_format::fixed);
  if (ec != std::errc{} || p != s.data() + s.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_int(std::string_view s, int& out, int absent) noexcept {
  if (s.empty()) {
    out = absent;
    return true;
  }
  if (s.front() == '+' && s.size() > 1) s.remove_prefix(1);  // "+02" zone hours (Trimble ZDA)
  int v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || p != s.data() + s.size()) return false;
  out = v;
  return true;
}

bool parse_char(std::string_view s, char& out) noexcept {
  out = s.empty() ? '\0' : s.front();
  return s.size() <= 1;
}

/// ddmm.mmmm / dddmm.mmmm with hemisphere. Both empty = absent; one without the other is bad.
bool parse_coordinate(std::string_view value, std::string_view hemi, char positive,
                      char negative, double max_deg, double& out_rad) noexcept {
  if (value.empty() && hemi.empty()) {
    out_rad = kNmeaAbsent;
    return true;
  }
  if (value.empty() || hemi.size() != 1) return false;
  if (hemi[0] != positive && hemi[0] != negative) return false;
  double v = 0.0;
  if (!parse_double(value, v) || v < 0.0) return false;
  const double deg = std::floor(v / 100.0);
  const double min = v - 100.0 * deg;
  if (min >= 60.0 || deg + min / 60.0 > max_deg) return false;
  const double d = deg + min / 60.0;
  out_rad = deg_to_rad(hemi[0] == negative ? -d : d);
  return true;
}

bool digits(std::string_view s, std::size_t pos, std::size_t n, int& out) noexcept {
  int v = 0;
  for (std::size_t i = pos; i < pos + n; ++i) {
    if (i >= s.size() || s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  out = v;
  return true;
}

/// hhmmss[.s...]; empty = absent.
bool parse_time(std::string_view s, std::optional<NmeaTimeOfDay>& out) noexcept {
  out.reset();
  if (s.empty()) return true;
  int hh = 0;
  int mm = 0;
  int ss = 0;
  if (!digits(s, 0, 2, hh) || !digits(s, 2, 2, mm) || !digits(s, 4, 2, ss)) return false;
  if (hh > 23 || mm > 59 || ss > 60) return false;  // 60: leap second
  int ms = 0;
  if (s.size() > 6) {
    if (s[6] != '.') return false;
    int scale = 100;
    for (std::size_t i = 7; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      ms += (s[i] - '0') * scale;  // digits beyond milliseconds are truncated
      scale /= 10;
    }
  }
  out = NmeaTimeOfDay{((hh * 60 + mm) * 60 + ss) * 1000 + ms};
  return true;
}

/// ddmmyy (RMC); two-digit years 80..99 are 19xx, else 20xx *(choice; GPS week rollover)*.
bool parse_date6(std::string_view s, std::optional<std::chrono::year_month_day>& out) noexcept {
  out.reset();
  if (s.empty()) return true;
  int dd = 0;
  int mo = 0;
  int yy = 0;
  if (s.size() != 6 || !digits(s, 0, 2, dd) || !digits(s, 2, 2, mo) || !digits(s, 4, 2, yy))
    return false;
  const std::chrono::year_month_day ymd{std::chrono::year{yy < 80 ? 2000 + yy : 1900 + yy},
                                        std::chrono::month{static_cast<unsigned>(mo)},
                                        std::chrono::day{static_cast<unsigned>(dd)}};
  if (!ymd.ok()) return false;
  out = ymd;
  return true;
}

bool parse_angle_deg(std::string_view s, double& out_rad) noexcept {
  double v = 0.0;
  if (!parse_double(s, v)) return false;
  if (!std::isnan(v) && (v < 0.0 || v > 360.0)) return false;
  out_rad = std::isnan(v) ? kNmeaAbsent : deg_to_rad(v);
  return true;
}

bool parse_knots(std::string_view s, double& out_mps) noexcept {
  double v = 0.0;
  if (!parse_double(s, v)) return false;
  out_mps = std::isnan(v) ? kNmeaAbsent : knots_to_mps(v);
  return true;
}

/// A value with an E/W letter (magnetic variation, deviation): east positive.
bool parse_east_west(std::string_view value, std::string_view dir, double& out_rad) noexcept {
  double v = 0.0;
  if (!parse_double(value, v)) return false;
  if (std::isnan(v)) {
    out_rad = kNmeaAbsent;
    return dir.size() <= 1;
  }
  if (dir == "W") {
    v = -v;
  } else if (dir != "E" && !dir.empty()) {
    return false;
  }
  out_rad = deg_to_rad(v);
  return true;
}

bool parse_status(std::string_view s, bool& valid) noexcept {
  valid = s == "A";
  return s.empty() || s == "A" || s == "V";
}

using R = NmeaReject;

R parse_gga(const Fields& f, NmeaGga& g, std::uint8_t& warning_field) noexcept {
  if (f.size() < 10) return R::TooFewFields;
  // A malformed time costs the time only (as gpsd does): the position stands on its own fields.
  if (!parse_time(f[1], g.utc)) warning_field = 1;
  if (!parse_coordinate(f[2], f[3], 'N', 'S', 90.0, g.lat_rad) ||
      !parse_coordinate(f[4], f[5], 'E', 'W', 180.0, g.lon_rad) ||
      !parse_int(f[6], g.quality, 0) || g.quality < 0 || g.quality > 9 ||
      !parse_int(f[7], g.satellites, -1) || !parse_double(f[8], g.hdop) ||
      !parse_double(f[9], g.altitude_msl_m) || !(f[10].empty() || f[10] == "M") ||
      !parse_double(f[11], g.geoid_separation_m) || !(f[12].empty() || f[12] == "M") ||
      !parse_double(f[13], g.dgps_age_s) || !parse_int(f[14], g.dgps_station, -1))
    return R::BadField;
  return R::None;
}

R parse_rmc(const Fields& f, NmeaRmc& r, std::uint8_t& warning_field) noexcept {
  if (f.size() < 10) return R::TooFewFields;
  if (!parse_status(f[2], r.status_valid) ||
      !parse_coordinate(f[3], f[4], 'N', 'S', 90.0, r.lat_rad) ||
      !parse_coordinate(f[5], f[6], 'E', 'W', 180.0, r.lon_rad) ||
      !parse_knots(f[7], r.speed_mps) || !parse_angle_deg(f[8], r.course_rad) ||
      !parse_east_west(f[10], f[11], r.magnetic_variation_rad) || !parse_char(f[12], r.mode))
    return R::BadField;
  // Receivers hit by the GPS week rollover send dates like "2208-1" next to a good position
  // (gpsd's gp-320fw regression log): drop the date or time, keep the fix, warn.
  if (!parse_time(f[1], r.utc)) warning_field = 1;
  if (!parse_date6(f[9], r.date) && warning_field == 0) warning_field = 9;
  return R::None;
}

R parse_gll(const Fields& f, NmeaGll& g, std::uint8_t& warning_field) noexcept {
  if (f.size() < 5) return R::TooFewFields;
  if (!parse_coordinate(f[1], f[2], 'N', 'S', 90.0, g.lat_rad) ||
      !parse_coordinate(f[3], f[4], 'E', 'W', 180.0, g.lon_rad) ||
      !parse_status(f[6], g.status_valid) || !parse_char(f[7], g.mode))
    return R::BadField;
  // NMEA 1.5 receivers send the position alone: no status field means nothing says it is bad.
  if (f.size() <= 6) g.status_valid = true;
  if (!parse_time(f[5], g.utc)) warning_field = 5;
  return R::None;
}

R parse_gns(const Fields& f, NmeaGns& g, std::uint8_t& warning_field) noexcept {
  if (f.size() < 10) return R::TooFewFields;
  const std::string_view modes = f[6];
  if (modes.size() >= g.modes.size()) return R::BadField;
  for (const char m : modes)
    if (m < 'A' || m > 'Z') return R::BadField;
  modes.copy(g.modes.data(), modes.size());
  if (!parse_coordinate(f[2], f[3], 'N', 'S', 90.0, g.lat_rad) ||
      !parse_coordinate(f[4], f[5], 'E', 'W', 180.0, g.lon_rad) ||
      !parse_int(f[7], g.satellites, -1) || !parse_double(f[8], g.hdop) ||
      !parse_double(f[9], g.altitude_msl_m) || !parse_double(f[10], g.geoid_separation_m) ||
      !parse_double(f[11], g.dgps_age_s) || !parse_int(f[12], g.dgps_station, -1) ||
      !parse_char(f[13], g.nav_status))
    return R::BadField;
  if (!parse_time(f[1], g.utc)) warning_field = 1;
  return R::None;
}

/// A length with its unit letter; empty value = absent, a unit other than `unit` is bad.
bool parse_length(std::string_view value, std::string_view letter, char unit, double scale, double& out_m) noexcept {
  double v = 0.0;
  if (!parse_double(value, v) || !(letter.empty() || (letter.size() == 1 && letter[0] == unit))) return false;
  out_m = std::isnan(v) ? kNmeaAbsent : v * scale;
  return true;
}

R parse_dbt(const Fields& f, NmeaDbt& d) noexcept {
  if (f.size() < 5) return R::TooFewFields;
  double feet = 0.0, metres = 0.0, fathoms = 0.0;
  if (!parse_length(f[1], f[2], 'f', 0.3048, feet) || !parse_length(f[3], f[4], 'M', 1.0, metres) ||
      !parse_length(f[5], f[6], 'F', 1.8288, fathoms))
    return R::BadField;
  d.depth_m = !std::isnan(metres) ? metres : !std::isnan(feet) ? feet : fathoms;
  if (d.depth_m < 0.0) return R::BadField;
  return R::None;
}

R parse_dpt(const Fields& f, NmeaDpt& d) noexcept {
  if (f.size() < 3) return R::TooFewFields;
  if (!parse_double(f[1], d.depth_m) || !parse_double(f[2], d.offset_m) || !parse_double(f[3], d.max_range_m) ||
      d.depth_m < 0.0)
    return R::BadField;
  return R::None;
}

R parse_vtg(const Fields& f, NmeaVtg& v) noexcept {
  if (f.size() == 5) {  // NMEA 1.5: course true, course magnetic, knots, km/h, no letters
    double kmh = 0.0;
    if (!parse_angle_deg(f[1], v.course_true_rad) || !parse_angle_deg(f[2], v.course_magnetic_rad) ||
        !parse_knots(f[3], v.speed_mps) || !parse_double(f[4], kmh))
      return R::BadField;
    if (std::isnan(v.speed_mps) && !std::isnan(kmh)) v.speed_mps = kmh / 3.6;
    return R::None;
  }
  if (f.size() < 9) return R::TooFewFields;
  double kmh = 0.0;
  if (!parse_angle_deg(f[1], v.course_true_rad) || !(f[2].empty() || f[2] == "T") ||
      !parse_angle_deg(f[3], v.course_magnetic_rad) || !(f[4].empty() || f[4] == "M") ||
      !parse_knots(f[5], v.speed_mps) || !(f[6].empty() || f[6] == "N") ||
      !parse_double(f[7], kmh) || !(f[8].empty() || f[8] == "K") || !parse_char(f[9], v.mode))
    return R::BadField;
  if (std::isnan(v.speed_mps) && !std::isnan(kmh)) v.speed_mps = kmh / 3.6;
  return R::None;
}

R parse_gsa(const Fields& f, NmeaGsa& g) noexcept {
  if (f.size() < 18) return R::TooFewFields;
  if (!parse_char(f[1], g.selection) || !parse_int(f[2], g.fix_type, 0) || g.fix_type < 0 ||
      g.fix_type > 3)
    return R::BadField;
  for (std::size_t i = 3; i < 15; ++i) {
    int prn = 0;
    if (!parse_int(f[i], prn, -1) || prn > 65535) return R::BadField;
    if (prn >= 0) g.prns[g.prn_count++] = static_cast<std::uint16_t>(prn);
  }
  if (!parse_double(f[15], g.pdop) || !parse_double(f[16], g.hdop) ||
      !parse_double(f[17], g.vdop) || !parse_int(f[18], g.system_id, -1))
    return R::BadField;
  return R::None;
}

R parse_gst(const Fields& f, NmeaGst& g) noexcept {
  if (f.size() < 9) return R::TooFewFields;
  if (!parse_time(f[1], g.utc) || !parse_double(f[2], g.rms_m) ||
      !parse_double(f[3], g.sigma_major_m) || !parse_double(f[4], g.sigma_minor_m) ||
      !parse_angle_deg(f[5], g.orientation_rad) || !parse_double(f[6], g.sigma_lat_m) ||
      !parse_double(f[7], g.sigma_lon_m) || !parse_double(f[8], g.sigma_alt_m))
    return R::BadField;
  return R::None;
}

R parse_hdt(const Fields& f, NmeaHdt& h) noexcept {
  if (f.size() < 2) return R::TooFewFields;
  if (!parse_angle_deg(f[1], h.heading_rad) || !(f[2].empty() || f[2] == "T")) return R::BadField;
  return R::None;
}

R parse_hdg(const Fields& f, NmeaHdg& h) noexcept {
  if (f.size() < 6) return R::TooFewFields;
  if (!parse_angle_deg(f[1], h.heading_magnetic_rad) ||
      !parse_east_west(f[2], f[3], h.deviation_rad) ||
      !parse_east_west(f[4], f[5], h.variation_rad))
    return R::BadField;
  return R::None;
}

R parse_rot(const Fields& f, NmeaRot& r) noexcept {
  if (f.size() < 3) return R::TooFewFields;
  double deg_per_min = 0.0;
  if (!parse_double(f[1], deg_per_min) || !parse_status(f[2], r.valid)) return R::BadField;
  r.rate_rps = std::isnan(deg_per_min) ? kNmeaAbsent : deg_to_rad(deg_per_min) / 60.0;
  return R::None;
}

R parse_vbw(const Fields& f, NmeaVbw& v) noexcept {
  if (f.size() < 7) return R::TooFewFields;
  if (!parse_knots(f[1], v.water_long_mps) || !parse_knots(f[2], v.water_trans_mps) ||
      !parse_status(f[3], v.water_valid) || !parse_knots(f[4], v.ground_long_mps) ||
      !parse_knots(f[5], v.ground_trans_mps) || !parse_status(f[6], v.ground_valid))
    return R::BadField;
  return R::None;
}

R parse_zda(const Fields& f, NmeaZda& z) noexcept {
  if (f.size() < 5) return R::TooFewFields;
  if (!parse_time(f[1], z.utc)) return R::BadField;
  if (!f[2].empty() || !f[3].empty() || !f[4].empty()) {
    int d = 0;
    int m = 0;
    int y = 0;
    if (!parse_int(f[2], d, -1) || !parse_int(f[3], m, -1) || !parse_int(f[4], y, -1) ||
        d < 1 || m < 1 || y < 1980 || f[4].size() != 4)
      return R::BadField;
    const std::chrono::year_month_day ymd{std::chrono::year{y},
                                          std::chrono::month{static_cast<unsigned>(m)},
                                          std::chrono::day{static_cast<unsigned>(d)}};
    if (!ymd.ok()) return R::BadField;
    z.date = ymd;
  }
  if (!parse_int(f[5], z.zone_hours, 0) || !parse_int(f[6], z.zone_minutes, 0) ||
      z.zone_hours < -13 || z.zone_hours > 14 || z.zone_minutes < -59 || z.zone_minutes > 59)
    return R::BadField;
  return R::None;
}

R parse_imu(const Fields& f, NmeaImu& m) noexcept {
  if (f.size() < 5) return R::TooFewFields;
  double r_deg_s = 0.0;
  if (!parse_time(f[1], m.utc) || !parse_double(f[2], r_deg_s) || !parse_double(f[3], m.accel_forward_mps2) ||
      !parse_double(f[4], m.accel_starboard_mps2))
    return R::BadField;
  m.yaw_rate_rps = std::isnan(r_deg_s) ? kNmeaAbsent : deg_to_rad(r_deg_s);
  return R::None;
}

template <class T, class F>
R decode_as(const Fields& f, NmeaSentence& out, NmeaType type, F parse) noexcept {
  T data{};
  const R r = parse(f, data);
  if (r != R::None) return r;
  out.type = type;
  out.data = data;
  return R::None;
}

/// A position sentence (GGA, RMC, GLL, GNS): a malformed date or time field is a warning, not a reject.
template <class T, class F>
R decode_fix_as(const Fields& f, NmeaSentence& out, NmeaType type, F parse) noexcept {
  T data{};
  std::uint8_t warning_field = 0;
  const R r = parse(f, data, warning_field);
  if (r != R::None) return r;
  out.type = type;
  out.data = data;
  out.warning = warning_field != 0 ? R::BadField : R::None;
  out.warning_field = warning_field;
  return R::None;
}

}  // namespace

std::string_view nmea_type_name(NmeaType type) noexcept {
  switch (type) {
    case NmeaType::Gga: return "GGA";
    case NmeaType::Rmc: return "RMC";
    case NmeaType::Vtg: return "VTG";
    case NmeaType::Gsa: return "GSA";
    case NmeaType::Gst: return "GST";
    case NmeaType::Hdt: return "HDT";
    case NmeaType::Hdg: return "HDG";
    case NmeaType::Rot: return "ROT";
    case NmeaType::Vbw: return "VBW";
    case NmeaType::Zda: return "ZDA";
    case NmeaType::Imu: return "IMU";
    case NmeaType::Gll: return "GLL";
    case NmeaType::Gns: return "GNS";
    case NmeaType::Dbt: return "DBT";
    case NmeaType::Dpt: return "DPT";
  }
  return "?";
}

std::string_view nmea_reject_name(NmeaReject reason) noexcept {
  switch (reason) {
    case NmeaReject::None: return "none";
    case NmeaReject::BadChecksum: return "bad_checksum";
    case NmeaReject::NoChecksum: return "no_checksum";
    case NmeaReject::BadFraming: return "bad_framing";
    case NmeaReject::BadField: return "bad_field";
    case NmeaReject::TooFewFields: return "too_few_fields";
    case NmeaReject::Unsupported: return "unsupported";
  }
  return "?";
}

NmeaReject parse_nmea_body(std::string_view body, NmeaSentence& out) noexcept {
  const Fields f(body);
  const std::string_view address = f[0];
  if (address.empty()) return R::BadField;
  for (const char c : address)
    if (!((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'))) return R::BadField;
  if (address == "PGANIMU") {
    out.talker = {'P', 'G'};
    return decode_as<NmeaImu>(f, out, NmeaType::Imu, parse_imu);
  }
  // Other proprietary ("PGRME", "PUBX") and encapsulated AIS ("AIVDM" arrives with '!') sentences
  // are valid NMEA we do not decode.
  if (address.size() != 5 || address[0] == 'P') return R::Unsupported;
  out.talker = {address[0], address[1]};
  const std::string_view fmt = address.substr(2);
  if (fmt == "GGA") return decode_fix_as<NmeaGga>(f, out, NmeaType::Gga, parse_gga);
  if (fmt == "RMC") return decode_fix_as<NmeaRmc>(f, out, NmeaType::Rmc, parse_rmc);
  if (fmt == "GLL") return decode_fix_as<NmeaGll>(f, out, NmeaType::Gll, parse_gll);
  if (fmt == "GNS") return decode_fix_as<NmeaGns>(f, out, NmeaType::Gns, parse_gns);
  if (fmt == "DBT") return decode_as<NmeaDbt>(f, out, NmeaType::Dbt, parse_dbt);
  if (fmt == "DPT") return decode_as<NmeaDpt>(f, out, NmeaType::Dpt, parse_dpt);
  if (fmt == "VTG") return decode_as<NmeaVtg>(f, out, NmeaType::Vtg, parse_vtg);
  if (fmt == "GSA") return decode_as<NmeaGsa>(f, out, NmeaType::Gsa, parse_gsa);
  if (fmt == "GST") return decode_as<NmeaGst>(f, out, NmeaType::Gst, parse_gst);
  if (fmt == "HDT") return decode_as<NmeaHdt>(f, out, NmeaType::Hdt, parse_hdt);
  if (fmt == "HDG") return decode_as<NmeaHdg>(f, out, NmeaType::Hdg, parse_hdg);
  if (fmt == "ROT") return decode_as<NmeaRot>(f, out, NmeaType::Rot, parse_rot);
  if (fmt == "VBW") return decode_as<NmeaVbw>(f, out, NmeaType::Vbw, parse_vbw);
  if (fmt == "ZDA") return decode_as<NmeaZda>(f, out, NmeaType::Zda, parse_zda);
  return R::Unsupported;
}

NmeaDecoder& NmeaDecoder::operator=(NmeaDecoder&& other) noexcept {
  buf_ = other.buf_;
  cut_ = other.cut_;
  len_ = other.len_;
  last_body_ = {};
  sum_ = other.sum_;
  received_ = other.received_;
  state_ = other.state_;
  last_reject_ = other.last_reject_;
  stats_ = other.stats_;
  sentence_ = other.sentence_;
  return *this;
}

NmeaFeed NmeaDecoder::reject(NmeaReject reason) noexcept {
  state_ = State::Idle;
  last_body_ = {buf_.data(), len_};
  last_reject_ = reason;
  switch (reason) {
    case NmeaReject::BadChecksum: ++stats_.bad_checksum; break;
    case NmeaReject::NoChecksum: ++stats_.no_checksum; break;
    case NmeaReject::BadFraming: ++stats_.bad_framing; break;
    case NmeaReject::BadField: ++stats_.bad_field; break;
    case NmeaReject::TooFewFields: ++stats_.too_few_fields; break;
    case NmeaReject::Unsupported: ++stats_.unsupported; break;
    case NmeaReject::None: break;
  }
  return NmeaFeed::Rejected;
}

NmeaFeed NmeaDecoder::commit() noexcept {
  state_ = State::Idle;
  last_body_ = {buf_.data(), len_};
  NmeaSentence parsed{};
  const NmeaReject r = parse_nmea_body(last_body_, parsed);
  if (r != NmeaReject::None) return reject(r);
  sentence_ = parsed;
  last_reject_ = NmeaReject::None;
  ++stats_.accepted;
  if (parsed.warning == NmeaReject::BadField) ++stats_.bad_field_warnings;
  return NmeaFeed::Accepted;
}

NmeaFeed NmeaDecoder::feed_special(char c) noexcept {
  const bool start = c == '$' || c == '!';
  switch (state_) {
    case State::Idle:
      if (start) {
        state_ = State::Body;
        len_ = 0;
        sum_ = 0;
      } else {
        ++stats_.garbage_bytes;
      }
      return NmeaFeed::Pending;
    case State::Body:
      if (c == '*') {
        state_ = State::Checksum1;
        return NmeaFeed::Pending;
      }
      if (start) {
        // "$$GPGGA": an empty sentence is just a restart; otherwise the device dropped bytes
        // and a new sentence began inside the old one.
        NmeaFeed result = NmeaFeed::Pending;
        if (len_ > 0) {
          result = reject(NmeaReject::BadFraming);
          std::copy(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(len_), cut_.begin());
          last_body_ = {cut_.data(), len_};
        }
        state_ = State::Body;
        len_ = 0;
        sum_ = 0;
        return result;
      }
      if (c == '\r' || c == '\n') {
        if (len_ == 0) {
          state_ = State::Idle;
          return NmeaFeed::Pending;
        }
        return reject(NmeaReject::NoChecksum);
      }
      // Overlong (the hot path refused it) or a control / binary byte inside a sentence.
      return reject(NmeaReject::BadFraming);
    case State::Checksum1:
    case State::Checksum2: {
      const int h = hex_value(c);
      if (h < 0) {
        const NmeaFeed result = reject(NmeaReject::BadFraming);
        if (start) {
          std::copy(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(len_), cut_.begin());
          last_body_ = {cut_.data(), len_};
          state_ = State::Body;
          len_ = 0;
          sum_ = 0;
        }
        return result;
      }
      if (state_ == State::Checksum1) {
        received_ = static_cast<std::uint8_t>(h << 4);
        state_ = State::Checksum2;
        return NmeaFeed::Pending;
      }
      received_ = static_cast<std::uint8_t>(received_ | h);
      if (received_ != sum_) return reject(NmeaReject::BadChecksum);
      return commit();
    }
  }
  return NmeaFeed::Pending;
}

namespace {

using Json = nlohmann::ordered_json;

// Rounded to 10^-digits: dividing the rounded integer by the power of ten gives the double
// nearest the decimal value, which prints short ("415.3", not "415.29999999999995").
Json rounded(double v, int digits = 6) {
  if (std::isnan(v)) return nullptr;
  const double scale = std::pow(10.0, digits);
  return std::round(v * scale) / scale;
}
Json deg(double rad, int digits = 6) {
  return std::isnan(rad) ? Json(nullptr) : rounded(math::rad_to_deg(rad), digits);
}
Json mps(double v) { return rounded(v); }
Json count(int v) { return v < 0 ? Json(nullptr) : Json(v); }
Json character(char c) { return c == '\0' ? Json(nullptr) : Json(std::string(1, c)); }
Json time_json(const std::optional<NmeaTimeOfDay>& t) {
  if (!t) return nullptr;
  const auto ms = t->count();
  char buf[40];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld.%03lld", static_cast<long long>(ms / 3600000),
                static_cast<long long>(ms / 60000 % 60), static_cast<long long>(ms / 1000 % 60),
                static_cast<long long>(ms % 1000));
  return std::string(buf);
}
Json date_json(const std::optional<std::chrono::year_month_day>& d) {
  if (!d) return nullptr;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02u", static_cast<int>(d->year()),
                static_cast<unsigned>(d->month()), static_cast<unsigned>(d->day()));
  return std::string(buf);
}

/// The fix data GGA and GNS share.
template <class FixData>
void fix_data_json(Json& j, const FixData& d) {
  j["satellites"] = count(d.satellites);
  j["hdop"] = rounded(d.hdop);
  j["altitude_m"] = rounded(d.altitude_msl_m);
  j["geoid_separation_m"] = rounded(d.geoid_separation_m);
  j["dgps_age_s"] = rounded(d.dgps_age_s);
  j["dgps_station"] = count(d.dgps_station);
}

}  // namespace

std::string nmea_sentence_json(const NmeaSentence& s, std::uint64_t line) {
  Json j;
  if (line > 0) j["line"] = line;
  j["type"] = std::string(nmea_type_name(s.type));
  j["talker"] = std::string(s.talker.data(), 2);
  if (s.warning != NmeaReject::None) {
    j["warning"] = std::string(nmea_reject_name(s.warning));
    j["warning_field"] = s.warning_field;
  }
  std::visit(
      [&j](const auto& d) {
        using T = std::decay_t<decltype(d)>;
        if constexpr (std::is_same_v<T, NmeaGga>) {
          j["time"] = time_json(d.utc);
          j["lat_deg"] = deg(d.lat_rad, 9);
          j["lon_deg"] = deg(d.lon_rad, 9);
          j["fix_quality"] = d.quality;
          fix_data_json(j, d);
        } else if constexpr (std::is_same_v<T, NmeaRmc>) {
          j["time"] = time_json(d.utc);
          j["date"] = date_json(d.date);
          j["valid"] = d.status_valid;
          j["lat_deg"] = deg(d.lat_rad, 9);
          j["lon_deg"] = deg(d.lon_rad, 9);
          j["speed_mps"] = mps(d.speed_mps);
          j["course_deg"] = deg(d.course_rad);
          j["magnetic_variation_deg"] = deg(d.magnetic_variation_rad);
          j["mode"] = character(d.mode);
        } else if constexpr (std::is_same_v<T, NmeaGll>) {
          j["time"] = time_json(d.utc);
          j["valid"] = d.status_valid;
          j["lat_deg"] = deg(d.lat_rad, 9);
          j["lon_deg"] = deg(d.lon_rad, 9);
          j["mode"] = character(d.mode);
        } else if constexpr (std::is_same_v<T, NmeaGns>) {
          j["time"] = time_json(d.utc);
          j["lat_deg"] = deg(d.lat_rad, 9);
          j["lon_deg"] = deg(d.lon_rad, 9);
          j["modes"] = std::string(d.modes.data());
          fix_data_json(j, d);
          j["nav_status"] = character(d.nav_status);
        } else if constexpr (std::is_same_v<T, NmeaDbt>) {
          j["depth_m"] = rounded(d.depth_m);
        } else if constexpr (std::is_same_v<T, NmeaDpt>) {
          j["depth_m"] = rounded(d.depth_m);
          j["offset_m"] = rounded(d.offset_m);
          j["max_range_m"] = rounded(d.max_range_m);
        } else if constexpr (std::is_same_v<T, NmeaVtg>) {
          j["course_deg"] = deg(d.course_true_rad);
          j["course_magnetic_deg"] = deg(d.course_magnetic_rad);
          j["speed_mps"] = mps(d.speed_mps);
          j["mode"] = character(d.mode);
        } else if constexpr (std::is_same_v<T, NmeaGsa>) {
          j["selection"] = character(d.selection);
          j["fix_type"] = d.fix_type;
          Json prns = Json::array();
          for (std::size_t i = 0; i < d.prn_count; ++i) prns.push_back(d.prns[i]);
          j["prns"] = prns;
          j["pdop"] = rounded(d.pdop);
          j["hdop"] = rounded(d.hdop);
          j["vdop"] = rounded(d.vdop);
          j["system_id"] = count(d.system_id);
        } else if constexpr (std::is_same_v<T, NmeaGst>) {
          j["time"] = time_json(d.utc);
          j["rms_m"] = rounded(d.rms_m);
          j["sigma_major_m"] = rounded(d.sigma_major_m);
          j["sigma_minor_m"] = rounded(d.sigma_minor_m);
          j["orientation_deg"] = deg(d.orientation_rad);
          j["sigma_lat_m"] = rounded(d.sigma_lat_m);
          j["sigma_lon_m"] = rounded(d.sigma_lon_m);
          j["sigma_alt_m"] = rounded(d.sigma_alt_m);
        } else if constexpr (std::is_same_v<T, NmeaHdt>) {
          j["heading_deg"] = deg(d.heading_rad);
        } else if constexpr (std::is_same_v<T, NmeaHdg>) {
          j["heading_magnetic_deg"] = deg(d.heading_magnetic_rad);
          j["deviation_deg"] = deg(d.deviation_rad);
          j["variation_deg"] = deg(d.variation_rad);
        } else if constexpr (std::is_same_v<T, NmeaRot>) {
          j["rate_deg_s"] = deg(d.rate_rps);
          j["valid"] = d.valid;
        } else if constexpr (std::is_same_v<T, NmeaVbw>) {
          j["water_long_mps"] = mps(d.water_long_mps);
          j["water_trans_mps"] = mps(d.water_trans_mps);
          j["water_valid"] = d.water_valid;
          j["ground_long_mps"] = mps(d.ground_long_mps);
          j["ground_trans_mps"] = mps(d.ground_trans_mps);
          j["ground_valid"] = d.ground_valid;
        } else if constexpr (std::is_same_v<T, NmeaImu>) {
          j["time"] = time_json(d.utc);
          j["yaw_rate_deg_s"] = deg(d.yaw_rate_rps);
          j["accel_forward_mps2"] = rounded(d.accel_forward_mps2);
          j["accel_starboard_mps2"] = rounded(d.accel_starboard_mps2);
        } else if constexpr (std::is_same_v<T, NmeaZda>) {
          j["time"] = time_json(d.utc);
          j["date"] = date_json(d.date);
          j["zone_hours"] = d.zone_hours;
          j["zone_minutes"] = d.zone_minutes;
        }
      },
      s.data);
  return j.dump();
}

}  // namespace gannet::drivers
