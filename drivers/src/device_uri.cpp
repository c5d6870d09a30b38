#include "gannet/drivers/device_uri.hpp"

#include <charconv>
#include <cmath>

namespace gannet::drivers {

std::optional<DeviceUri> parse_device_uri(std::string_view text) {
  const auto sep = text.find("://");
  if (sep == std::string_view::npos || sep == 0) return std::nullopt;
  DeviceUri u;
  u.scheme = std::string(text.substr(0, sep));
  std::string_view rest = text.substr(sep + 3);
  const auto q = rest.find('?');
  std::string_view query;
  if (q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  const auto slash = rest.find('/');
  u.authority = std::string(rest.substr(0, slash));
  if (slash != std::string_view::npos) u.path = std::string(rest.substr(slash));
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view kv = query.substr(0, amp);
    const auto eq = kv.find('=');
    if (eq == std::string_view::npos) return std::nullopt;
    u.query[std::string(kv.substr(0, eq))] = std::string(kv.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    query = query.substr(amp + 1);
  }
  return u;
}

std::optional<std::uint64_t> DeviceUri::query_uint(const std::string& key, std::uint64_t fallback) const {
  const auto it = query.find(key);
  if (it == query.end()) return fallback;
  std::uint64_t v = 0;
  const auto& s = it->second;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || p != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<double> DeviceUri::query_double(const std::string& key, double fallback) const {
  const auto it = query.find(key);
  if (it == query.end()) return fallback;
  double v = 0.0;
  const auto& s = it->second;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || p != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::pair<std::string, std::uint16_t>> DeviceUri::host_port() const {
  const auto colon = authority.rfind(':');
  if (colon == std::string::npos || colon == 0) return std::nullopt;
  unsigned port = 0;
  const char* b = authority.data() + colon + 1;
  const char* e = authority.data() + authority.size();
  const auto [p, ec] = std::from_chars(b, e, port);
  if (ec != std::errc{} || p != e || port == 0 || port > 65535) return std::nullopt;
  return std::pair{authority.substr(0, colon), static_cast<std::uint16_t>(port)};
}

}  // namespace gannet::drivers
