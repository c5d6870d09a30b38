#pragma once
// Device URIs of the vehicle config: scheme://authority/path?key=value&key=value
// (e.g. "socketcan://can0", "slcan:///dev/ttyACM0?bitrate=500000", "tcp://127.0.0.1:2947",
// "serial:///dev/ttyUSB0?baud=4800", "file:///logs/run.nmea?speed=2").

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace gannet::drivers {

struct DeviceUri {
  std::string scheme;
  std::string authority;  ///< "can0", "127.0.0.1:2947", "" for scheme:///path
  std::string path;       ///< "/dev/ttyACM0", "" if none
  std::map<std::string, std::string> query;

  /// Query value as an unsigned integer; `fallback` if absent, nullopt if present but invalid.
  std::optional<std::uint64_t> query_uint(const std::string& key, std::uint64_t fallback) const;
  /// Query value as a finite double; `fallback` if absent, nullopt if present but invalid.
  std::optional<double> query_double(const std::string& key, double fallback) const;
  /// host and port from authority "host:port" (IPv4 or name); nullopt if malformed.
  std::optional<std::pair<std::string, std::uint16_t>> host_port() const;
};

/// Parses a device URI; nullopt if there is no "scheme://".
std::optional<DeviceUri> parse_device_uri(std::string_view text);

}  // namespace gannet::drivers
