#pragma once
// NMEA 0183 decoding, fed one byte at a time (the ArduPilot AP_GPS_NMEA::_decode(char) model):
// nothing is committed until the sentence's checksum has been verified.
//
// Decoded sentences: GGA, RMC, GLL, GNS, VTG, GSA, GST, HDT, HDG, ROT, VBW, ZDA, and the depth
// sounder's DBT and DPT, from any talker, and Gannet's proprietary PGANIMU (IMU)
// (GP, GN, GL, GA, GB, HE, HC, VD, VW, II, ...). Values are SI and radians (math/frames.hpp):
// speeds m/s, angles rad, rates rad/s; a field the device left empty is NaN (or absent
// optional / -1 for counts). Latitude north and longitude east are positive.

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

namespace gannet::drivers {

inline constexpr double kNmeaAbsent = std::numeric_limits<double>::quiet_NaN();

/// UTC time of day, millisecond resolution (NMEA carries at most hundredths on most receivers).
using NmeaTimeOfDay = std::chrono::milliseconds;

/// GGA: fix data.
struct NmeaGga {
  std::optional<NmeaTimeOfDay> utc;
  double lat_rad = kNmeaAbsent;
  double lon_rad = kNmeaAbsent;
  int quality = 0;             ///< 0 invalid, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 dead reckoning
  int satellites = -1;         ///< in use; -1 if empty
  double hdop = kNmeaAbsent;
  double altitude_msl_m = kNmeaAbsent;
  double geoid_separation_m = kNmeaAbsent;
  double dgps_age_s = kNmeaAbsent;
  int dgps_station = -1;
};

/// RMC: recommended minimum. `status_valid` is the A/V status field ('A' = valid);
/// `mode` the NMEA 2.3 mode indicator ('A' autonomous, 'D' differential, 'E' estimated,
/// 'N' not valid, ...) or '\0' on older receivers.
struct NmeaRmc {
  std::optional<NmeaTimeOfDay> utc;
  bool status_valid = false;
  double lat_rad = kNmeaAbsent;
  double lon_rad = kNmeaAbsent;
  double speed_mps = kNmeaAbsent;
  double course_rad = kNmeaAbsent;                ///< over ground, true, [0, 2π)
  std::optional<std::chrono::year_month_day> date;
  double magnetic_variation_rad = kNmeaAbsent;    ///< east positive
  char mode = '\0';
};

/// GLL: geographic position. `status_valid` is the A/V status field; `mode` the NMEA 2.3 mode
/// indicator ('A' autonomous, 'D' differential, 'N' not valid, ...) or '\0' on older receivers
/// (NMEA 1.5 sends only the position, some not even the time).
struct NmeaGll {
  std::optional<NmeaTimeOfDay> utc;
  bool status_valid = false;
  double lat_rad = kNmeaAbsent;
  double lon_rad = kNmeaAbsent;
  char mode = '\0';
};

/// GNS: multi-constellation fix data (NMEA 3.0). `modes` holds one mode indicator per
/// constellation in the talker's order (GPS, GLONASS, Galileo, BeiDou, ...: "NDD" = GPS not
/// used, GLONASS and Galileo differential), `nav_status` the NMEA 4.10 safety field ('S' safe,
/// 'C' caution, 'U' unsafe, 'V' not valid for navigation) or '\0'.
struct NmeaGns {
  std::optional<NmeaTimeOfDay> utc;
  double lat_rad = kNmeaAbsent;
  double lon_rad = kNmeaAbsent;
  std::array<char, 8> modes{};  ///< NUL-terminated
  int satellites = -1;
  double hdop = kNmeaAbsent;
  double altitude_msl_m = kNmeaAbsent;
  double geoid_separation_m = kNmeaAbsent;
  double dgps_age_s = kNmeaAbsent;
  int dgps_station = -1;
  char nav_status = '\0';
  /// True when some constellation's mode is other than 'N' (not valid).
  bool has_fix() const noexcept {
    for (const char m : modes) {
      if (m == '\0') break;
      if (m != 'N' && m != 'V') return true;
    }
    return false;
  }
};

/// DBT: depth below the transducer, from whichever of its metres, feet and fathoms fields the
/// sounder filled (metres preferred).
struct NmeaDbt {
  double depth_m = kNmeaAbsent;
};

/// DPT: depth relative to the transducer and the transducer's offset: positive the distance
/// from the transducer up to the waterline, negative down to the keel (NMEA 0183 3.0; the
/// maximum range is NMEA 3.0 and often absent).
struct NmeaDpt {
  double depth_m = kNmeaAbsent;
  double offset_m = kNmeaAbsent;
  double max_range_m = kNmeaAbsent;
};

/// VTG: course and speed over ground (also the NMEA 1.5 form without unit letters).
struct NmeaVtg {
  double course_true_rad = kNmeaAbsent;
  double course_magnetic_rad = kNmeaAbsent;
  double speed_mps = kNmeaAbsent;
  char mode = '\0';
};

/// GSA: DOP and active satellites.
struct NmeaGsa {
  char selection = '\0';   ///< 'A' automatic, 'M' manual 2D/3D
  int fix_type = 0;        ///< 1 none, 2 2D, 3 3D; 0 if empty
  std::array<std::uint16_t, 12> prns{};
  std::uint8_t prn_count = 0;
  double pdop = kNmeaAbsent;
  double hdop = kNmeaAbsent;
  double vdop = kNmeaAbsent;
  int system_id = -1;      ///< NMEA 4.10 GNSS system id, -1 if absent
};

/// GST: pseudorange error statistics (1-σ, metres).
struct NmeaGst {
  std::optional<NmeaTimeOfDay> utc;
  double rms_m = kNmeaAbsent;
  double sigma_major_m = kNmeaAbsent;
  double sigma_minor_m = kNmeaAbsent;
  double orientation_rad = kNmeaAbsent;  ///< of the major axis, from true north
  double sigma_lat_m = kNmeaAbsent;
  double sigma_lon_m = kNmeaAbsent;
  double sigma_alt_m = kNmeaAbsent;
};

/// HDT: true heading (gyro / GNSS compass).
struct NmeaHdt {
  double heading_rad = kNmeaAbsent;
};

/// HDG: magnetic sensor heading with deviation and variation (east positive).
struct NmeaHdg {
  double heading_magnetic_rad = kNmeaAbsent;
  double deviation_rad = kNmeaAbsent;
  double variation_rad = kNmeaAbsent;
};

/// ROT: rate of turn, positive = bow turning to starboard (REFERENCE.md conventions).
struct NmeaRot {
  double rate_rps = kNmeaAbsent;
  bool valid = false;
};

/// VBW: dual ground/water speed (Doppler log), body axes: longitudinal positive ahead,
/// transverse positive to starboard.
struct NmeaVbw {
  double water_long_mps = kNmeaAbsent;
  double water_trans_mps = kNmeaAbsent;
  bool water_valid = false;
  double ground_long_mps = kNmeaAbsent;
  double ground_trans_mps = kNmeaAbsent;
  bool ground_valid = false;
};

/// ZDA: UTC date and time with the local zone offset.
struct NmeaZda {
  std::optional<NmeaTimeOfDay> utc;
  std::optional<std::chrono::year_month_day> date;
  int zone_hours = 0;
  int zone_minutes = 0;
};

/// PGANIMU: a levelled IMU's yaw rate and horizontal body acceleration (Gannet's proprietary
/// sentence, written by `gannet hil`; nmea_encoder.hpp has the format).
struct NmeaImu {
  std::optional<NmeaTimeOfDay> utc;
  double yaw_rate_rps = kNmeaAbsent;       ///< positive to starboard
  double accel_forward_mps2 = kNmeaAbsent;
  double accel_starboard_mps2 = kNmeaAbsent;
};

enum class NmeaType : std::uint8_t { Gga, Rmc, Vtg, Gsa, Gst, Hdt, Hdg, Rot, Vbw, Zda, Imu, Gll, Gns, Dbt, Dpt };

/// Three-letter formatter ("GGA") of a type.
std::string_view nmea_type_name(NmeaType type) noexcept;

/// Why the decoder dropped a sentence.
enum class NmeaReject : std::uint8_t {
  None,
  BadChecksum,     ///< the transmitted checksum does not match
  NoChecksum,      ///< the line ended before a '*hh' checksum
  BadFraming,      ///< control/binary byte, overlong, cut off by a new '$', bad hex digit
  BadField,        ///< checksum fine but a field is not what the sentence allows (as a
                   ///< warning on an accepted position sentence: its time or date field only)
  TooFewFields,    ///< checksum fine but the sentence is truncated
  Unsupported,     ///< checksum fine, a type this decoder does not decode (GSV, TXT, P...)
};
std::string_view nmea_reject_name(NmeaReject reason) noexcept;

/// One accepted sentence.
struct NmeaSentence {
  NmeaType type = NmeaType::Gga;
  std::array<char, 2> talker{};  ///< e.g. {'G','N'}
  std::variant<NmeaGga, NmeaRmc, NmeaVtg, NmeaGsa, NmeaGst, NmeaHdt, NmeaHdg, NmeaRot, NmeaVbw,
               NmeaZda, NmeaImu, NmeaGll, NmeaGns, NmeaDbt, NmeaDpt>
      data;
  /// BadField when a position sentence (GGA, RMC, GLL, GNS) was accepted although its time (or RMC date) field was malformed:
  /// that field reads as absent, the position and the rest are good (gpsd does the same).
  NmeaReject warning = NmeaReject::None;
  std::uint8_t warning_field = 0;  ///< 1-based field number of the warning, 0 if none
};


/// Counters since construction (or reset()).
struct NmeaStats {
  std::uint64_t accepted = 0;
  std::uint64_t bad_checksum = 0;
  std::uint64_t no_checksum = 0;
  std::uint64_t bad_framing = 0;
  std::uint64_t bad_field = 0;
  std::uint64_t too_few_fields = 0;
  std::uint64_t unsupported = 0;
  std::uint64_t garbage_bytes = 0;  ///< bytes outside any sentence (binary protocols, noise)
  /// Accepted position sentences whose time or date field was malformed (NmeaSentence::warning); these are
  /// in `accepted`, not in `bad_field`.
  std::uint64_t bad_field_warnings = 0;

  std::uint64_t rejected_checksum() const noexcept { return bad_checksum + no_checksum; }
  std::uint64_t malformed() const noexcept { return bad_framing + bad_field + too_few_fields; }
};

/// Result of feeding one byte.
enum class NmeaFeed : std::uint8_t { Pending, Accepted, Rejected };

/// Byte-fed NMEA 0183 decoder. A sentence starts at '$' or '!' (a second '$' restarts, so
/// "$$GPGGA" decodes), is checked against its '*hh' checksum (either case) and only then
/// parsed; the sentence is committed when the second checksum digit arrives.
/// feed() is noexcept, allocation-free and O(1) per byte except on the committing byte
/// (O(sentence length)). Not thread-safe; one decoder per byte stream.
class NmeaDecoder {
 public:
  /// NMEA allows 82 characters; receivers exceed it (long GSA/GSV, proprietary), so allow more.
  static constexpr std::size_t kMaxBody = 160;

  NmeaFeed feed(char c) noexcept;

  /// The last accepted sentence; meaningful after feed() returned Accepted, until the next
  /// Accepted.
  const NmeaSentence& sentence() const noexcept { return sentence_; }
  /// Why the last Rejected happened.
  NmeaReject last_reject() const noexcept { return last_reject_; }
  /// The text between '$' and '*' of the sentence just accepted or rejected (valid until the
  /// next feed).
  std::string_view body() const noexcept { return last_body_; }
  /// For BadChecksum: the checksum computed over body() and the one the device sent.
  std::uint8_t computed_checksum() const noexcept { return sum_; }
  std::uint8_t received_checksum() const noexcept { return received_; }
  const NmeaStats& stats() const noexcept { return stats_; }
  void reset() noexcept { *this = NmeaDecoder{}; }

  NmeaDecoder() = default;
  NmeaDecoder(const NmeaDecoder&) = delete;  // body() views into the decoder's own buffers
  NmeaDecoder& operator=(const NmeaDecoder&) = delete;
  NmeaDecoder& operator=(NmeaDecoder&& other) noexcept;

 private:
  enum class State : std::uint8_t { Idle, Body, Checksum1, Checksum2 };
  NmeaFeed feed_special(char c) noexcept;
  NmeaFeed reject(NmeaReject reason) noexcept;
  NmeaFeed commit() noexcept;

  std::array<char, kMaxBody> buf_{};
  std::array<char, kMaxBody> cut_{};  // text of a sentence cut off by a new '$'
  std::string_view last_body_;
  std::size_t len_ = 0;
  std::uint8_t sum_ = 0;
  std::uint8_t received_ = 0;
  State state_ = State::Idle;
  NmeaReject last_reject_ = NmeaReject::None;
  NmeaStats stats_{};
  NmeaSentence sentence_{};
};

namespace detail {
/// Printable characters other than the sentence delimiters '$', '!' and '*'.
inline constexpr auto kNmeaBodyChar = [] {
  std::array<bool, 256> t{};
  for (int i = 0x20; i < 0x7f; ++i) t[static_cast<std::size_t>(i)] = i != '$' && i != '!' && i != '*';
  return t;
}();
}  // namespace detail

inline NmeaFeed NmeaDecoder::feed(char c) noexcept {
  const auto u = static_cast<unsigned char>(c);
  // The hot path: a printable body character (one table lookup).
  if (state_ == State::Body && detail::kNmeaBodyChar[u]) {
    if (len_ == kMaxBody) return reject(NmeaReject::BadFraming);
    buf_[len_++] = c;
    sum_ = static_cast<std::uint8_t>(sum_ ^ u);
    return NmeaFeed::Pending;
  }
  return feed_special(c);
}

/// Parses a whole sentence body (between '$' and '*', checksum already verified) into `out`.
/// Exposed for tests and fuzzing; NmeaDecoder uses it on commit.
NmeaReject parse_nmea_body(std::string_view body, NmeaSentence& out) noexcept;

/// Compact JSON of an accepted sentence, degrees and m/s at this edge ("lat_deg", "speed_mps",
/// "time" "hh:mm:ss.sss", "date" "YYYY-MM-DD"); a field the device left empty is null.
/// `line` > 0 is included as "line". Allocates; not for the real-time path.
std::string nmea_sentence_json(const NmeaSentence& s, std::uint64_t line = 0);

}  // namespace gannet::drivers
