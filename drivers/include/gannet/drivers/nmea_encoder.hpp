#pragma once
// NMEA 0183 sentences written as a receiver writes them: what `gannet hil` sends to gpsd or to
// Gannet's own NMEA drivers. The inverse of nmea_decoder.hpp for the sentences a boat's
// navigation sensors send: GGA, RMC, VTG, GST (GNSS), HDT, ROT (heading reference), VBW
// (Doppler log) and PGANIMU (a levelled IMU; Gannet's own proprietary sentence, see below).
//
// SI and radians in; degrees, knots and degrees per minute on the wire (REFERENCE.md
// conventions: heading from north clockwise, rate positive to starboard). Each function
// returns one whole line, "$...*hh\r\n", with the XOR checksum. Allocates; not for a control
// loop's real-time path.
//
// PGANIMU (proprietary, manufacturer code "GAN", not an NMEA-registered code):
//   $PGANIMU,hhmmss.sss,r,ax,ay*hh   r: yaw rate deg/s (positive to starboard);
//                                    ax, ay: body-frame acceleration m/s² (forward, starboard),
//                                    gravity removed, earth-relative (math::ImuSample)

#include <chrono>
#include <string>

#include "gannet/math/signals.hpp"

namespace gannet::drivers {

/// UTC of a sentence: time of day and date (system_clock precision).
using NmeaUtc = std::chrono::sys_time<std::chrono::milliseconds>;

/// A GNSS fix as a receiver reports it.
struct NmeaFixReport {
  NmeaUtc utc{};
  double lat_rad = 0.0;
  double lon_rad = 0.0;
  double speed_mps = 0.0;    ///< over ground
  double course_rad = 0.0;   ///< over ground, from north
  double sigma_m = 1.5;      ///< 1-σ horizontal error per axis (GST)
  int satellites = 10;
  double hdop = 0.9;
};

/// The body and checksum of one sentence: "$" + body + "*hh\r\n".
std::string nmea_line(std::string_view body);

std::string encode_gga(const NmeaFixReport& fix, std::string_view talker = "GP");
std::string encode_rmc(const NmeaFixReport& fix, std::string_view talker = "GP");
std::string encode_vtg(const NmeaFixReport& fix, std::string_view talker = "GP");
std::string encode_gst(const NmeaFixReport& fix, std::string_view talker = "GP");
std::string encode_hdt(double heading_rad, std::string_view talker = "HE");
std::string encode_rot(double rate_rps, std::string_view talker = "HE");
/// Water-referenced (and, if `ground_valid`, ground-referenced) body velocity, m/s.
std::string encode_vbw(const math::Vec2& water_body_mps, bool ground_valid = false,
                       const math::Vec2& ground_body_mps = math::Vec2::Zero(), std::string_view talker = "VD");
std::string encode_imu(NmeaUtc utc, double yaw_rate_rps, const math::Vec2& accel_body_mps2);

}  // namespace gannet::drivers
