#pragma once
// Navigation-sensor drivers chosen by URI in the vehicle config, running on the DriverIo
// thread, connect / read / reconnect with back-off (DUNE RestartNeeded), handing samples to
// the control loop through NavSensorChannels:
//
//   serial:///dev/ttyUSB0?baud=4800    NMEA 0183 on a serial port (4800 ... 921600 baud)
//   tcp://192.168.1.20:10110           NMEA over a TCP stream (client; e.g. a Digital Yacht / GNSS box)
//   udp://0.0.0.0:10110                NMEA datagrams (listens on that address and port)
//   file:///logs/run.nmea?speed=1      an NMEA log replayed at its own timing (the sentences' UTC
//                                      times; speed=0 as fast as possible; loop=1 to repeat)
//   gpsd://127.0.0.1:2947              gpsd's JSON protocol (?WATCH; TPV incl. depth, ATT, SKY; AIS as contacts)

#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

#include "gannet/drivers/nav_sensor.hpp"
#include "gannet/math/geodesy.hpp"

namespace gannet::drivers {

class DriverIo;

/// A running navigation-sensor driver. Destruction closes the device (pending I/O completes on
/// the DriverIo thread). channels() is what the control loop reads.
class NavSource {
 public:
  virtual ~NavSource() = default;
  NavSource(const NavSource&) = delete;
  NavSource& operator=(const NavSource&) = delete;

  NavSensorChannels& channels() noexcept { return *channels_; }
  const NavSensorChannels& channels() const noexcept { return *channels_; }
  NavSensorStatus status() const { return channels_->status(); }
  const std::string& uri() const noexcept { return uri_; }

 protected:
  NavSource(std::string uri, std::shared_ptr<NavSensorChannels> channels)
      : uri_(std::move(uri)), channels_(std::move(channels)) {}

 private:
  std::string uri_;
  std::shared_ptr<NavSensorChannels> channels_;
};

/// Opens a navigation source by URI; positions are projected on `plane`. A malformed URI or an
/// unknown scheme sets `ec` and returns nullptr; an unreachable device is retried with back-off
/// and shows in status().
std::unique_ptr<NavSource> open_nav_source(std::string_view uri, const math::LocalTangentPlane& plane,
                                           DriverIo& io, std::error_code& ec);

/// One gpsd JSON report decoded (exposed for tests). Unknown classes and unusable reports give
/// `kind == None`. Allocates (JSON); runs on the I/O thread only.
struct GpsdReport {
  enum class Kind : std::uint8_t { None, Tpv, Att, Sky, Version, Devices, Watch, Error, Ais } kind = Kind::None;
  int mode = 0;                  ///< TPV: 0 unknown, 1 no fix, 2 2D, 3 3D
  double lat_rad = 0.0, lon_rad = 0.0, alt_hae_m = 0.0;
  bool has_position = false;
  double sigma_m = std::numeric_limits<double>::quiet_NaN();  ///< TPV max(epx, epy) if present
  double speed_mps = std::numeric_limits<double>::quiet_NaN();
  double track_rad = std::numeric_limits<double>::quiet_NaN();
  double depth_m = std::numeric_limits<double>::quiet_NaN();  ///< TPV depth (an echo sounder's DBT / DPT through gpsd)
  double heading_rad = std::numeric_limits<double>::quiet_NaN();  ///< ATT heading
  double rot_rps = std::numeric_limits<double>::quiet_NaN();      ///< ATT rot (deg/min on the wire)
  int satellites_used = -1;      ///< SKY
  std::string time;              ///< ISO 8601 as sent
  std::string message;           ///< ERROR message / VERSION release
  /// AIS (types 1/2/3, 18/19 and 27 positions; 5, 19 and 24 static data), in SI units whether
  /// gpsd sent them scaled or raw (lat/lon 1/600000° — 1/600° for type 27 —, speed 0.1 kn, course
  /// 0.1°); "not available" values (lat 91, lon 181, speed 102.3 kn, course 360) are NaN / no position.
  int ais_type = 0;
  std::uint32_t mmsi = 0;
  double course_rad = std::numeric_limits<double>::quiet_NaN();  ///< AIS course over ground
  std::string shipname;          ///< AIS 5, 19, 24 (part A)
  double length_m = std::numeric_limits<double>::quiet_NaN();     ///< AIS to_bow + to_stern
};
GpsdReport parse_gpsd_report(std::string_view json_line);

}  // namespace gannet::drivers
