#include "gannet/drivers/nmea_encoder.hpp"

#include <cmath>
#include <cstdio>

#include "gannet/math/angles.hpp"

namespace gannet::drivers {
namespace {

using math::rad_to_deg;

std::string fmt(const char* f, auto... args) {
  char buf[160];
  const int n = std::snprintf(buf, sizeof buf, f, args...);
  return std::string(buf, n > 0 ? static_cast<std::size_t>(std::min<int>(n, sizeof buf - 1)) : 0);
}

/// hhmmss.ss (receivers print hundredths).
std::string time_field(NmeaUtc utc) {
  const auto day = std::chrono::floor<std::chrono::days>(utc);
  const auto ms = (utc - day).count();
  return fmt("%02lld%02lld%02lld.%02lld", static_cast<long long>(ms / 3600000), static_cast<long long>(ms / 60000 % 60),
             static_cast<long long>(ms / 1000 % 60), static_cast<long long>(ms % 1000 / 10));
}

/// ddmm.mmmmmmm / dddmm.mmmmmmm and the hemisphere letter: 1e-7 minute ≈ 0.2 mm, the
/// resolution RTK receivers print.
std::string coordinate(double rad, int deg_digits, char positive, char negative) {
  const double deg_total = std::abs(rad_to_deg(rad));
  auto deg = static_cast<long long>(std::floor(deg_total));
  double min = (deg_total - static_cast<double>(deg)) * 60.0;
  if (std::round(min * 1e7) >= 60.0 * 1e7) {  // 59.99999999 rounds up to the next degree
    ++deg;
    min = 0.0;
  }
  return fmt("%0*lld%010.7f,%c", deg_digits, deg, min, rad < 0.0 ? negative : positive);
}

double course_deg(double rad) { return rad_to_deg(math::wrap_two_pi(rad)); }

}  // namespace

std::string nmea_line(std::string_view body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  return "$" + std::string(body) + fmt("*%02X\r\n", sum);
}

std::string encode_gga(const NmeaFixReport& f, std::string_view talker) {
  return nmea_line(std::string(talker) + "GGA," + time_field(f.utc) + "," + coordinate(f.lat_rad, 2, 'N', 'S') + "," +
                   coordinate(f.lon_rad, 3, 'E', 'W') + fmt(",1,%02d,%.1f,0.0,M,0.0,M,,", f.satellites, f.hdop));
}

std::string encode_rmc(const NmeaFixReport& f, std::string_view talker) {
  const std::chrono::year_month_day ymd{std::chrono::floor<std::chrono::days>(f.utc)};
  return nmea_line(std::string(talker) + "RMC," + time_field(f.utc) + ",A," + coordinate(f.lat_rad, 2, 'N', 'S') + "," +
                   coordinate(f.lon_rad, 3, 'E', 'W') +
                   fmt(",%.3f,%.2f,%02u%02u%02d,,,A", math::mps_to_knots(f.speed_mps), course_deg(f.course_rad),
                       static_cast<unsigned>(ymd.day()), static_cast<unsigned>(ymd.month()),
                       static_cast<int>(ymd.year()) % 100));
}

std::string encode_vtg(const NmeaFixReport& f, std::string_view talker) {
  return nmea_line(std::string(talker) + fmt("VTG,%.2f,T,,M,%.3f,N,%.3f,K,A", course_deg(f.course_rad),
                                             math::mps_to_knots(f.speed_mps), f.speed_mps * 3.6));
}

std::string encode_gst(const NmeaFixReport& f, std::string_view talker) {
  const double s = f.sigma_m;
  return nmea_line(std::string(talker) + "GST," + time_field(f.utc) +
                   fmt(",%.2f,%.2f,%.2f,0.0,%.2f,%.2f,%.2f", s * std::sqrt(2.0), s, s, s, s, 2.0 * s));
}

std::string encode_hdt(double heading_rad, std::string_view talker) {
  return nmea_line(std::string(talker) + fmt("HDT,%.2f,T", course_deg(heading_rad)));
}

std::string encode_rot(double rate_rps, std::string_view talker) {
  return nmea_line(std::string(talker) + fmt("ROT,%.2f,A", rad_to_deg(rate_rps) * 60.0));
}

std::string encode_vbw(const math::Vec2& w, bool ground_valid, const math::Vec2& g, std::string_view talker) {
  const std::string ground =
      ground_valid ? fmt("%.3f,%.3f,A", math::mps_to_knots(g.x()), math::mps_to_knots(g.y())) : std::string(",,V");
  return nmea_line(std::string(talker) +
                   fmt("VBW,%.3f,%.3f,A,", math::mps_to_knots(w.x()), math::mps_to_knots(w.y())) + ground);
}

std::string encode_imu(NmeaUtc utc, double yaw_rate_rps, const math::Vec2& a) {
  const auto day = std::chrono::floor<std::chrono::days>(utc);
  const auto ms = (utc - day).count();
  const std::string t = fmt("%02lld%02lld%02lld.%03lld", static_cast<long long>(ms / 3600000),
                            static_cast<long long>(ms / 60000 % 60), static_cast<long long>(ms / 1000 % 60),
                            static_cast<long long>(ms % 1000));
  return nmea_line("PGANIMU," + t + fmt(",%.5f,%.5f,%.5f", rad_to_deg(yaw_rate_rps), a.x(), a.y()));
}

}  // namespace gannet::drivers
