#include "gannet/math/geodesy.hpp"

#include <cmath>

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>

#include "gannet/math/angles.hpp"

namespace gannet::math {
namespace {

const GeographicLib::Geocentric& earth() { return GeographicLib::Geocentric::WGS84(); }

}  // namespace

LocalTangentPlane::LocalTangentPlane(const GeodeticPosition& origin) noexcept : origin_(origin) {
  earth().Forward(rad_to_deg(origin.lat_rad), rad_to_deg(origin.lon_rad), origin.height_m,
                  origin_ecef_m_.x(), origin_ecef_m_.y(), origin_ecef_m_.z());
  const double sl = std::sin(origin.lat_rad);
  const double cl = std::cos(origin.lat_rad);
  const double so = std::sin(origin.lon_rad);
  const double co = std::cos(origin.lon_rad);
  // Rows: the north, east and down unit vectors at the origin, in ECEF.
  ecef_to_ned_ << -sl * co, -sl * so, cl,
                  -so,       co,      0.0,
                  -cl * co, -cl * so, -sl;
}

Vec3 LocalTangentPlane::to_ned(const GeodeticPosition& p) const noexcept {
  Vec3 ecef;
  earth().Forward(rad_to_deg(p.lat_rad), rad_to_deg(p.lon_rad), p.height_m, ecef.x(), ecef.y(),
                  ecef.z());
  return ecef_to_ned_ * (ecef - origin_ecef_m_);
}

Vec2 LocalTangentPlane::to_ned_horizontal(double lat_rad, double lon_rad) const noexcept {
  return to_ned({lat_rad, lon_rad, origin_.height_m}).head<2>();
}

GeodeticPosition LocalTangentPlane::to_geodetic(const Vec3& ned_m) const noexcept {
  const Vec3 ecef = origin_ecef_m_ + ecef_to_ned_.transpose() * ned_m;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double h = 0.0;
  earth().Reverse(ecef.x(), ecef.y(), ecef.z(), lat_deg, lon_deg, h);
  return {deg_to_rad(lat_deg), deg_to_rad(lon_deg), h};
}

double geodesic_distance_m(const GeodeticPosition& a, const GeodeticPosition& b) noexcept {
  double s12 = 0.0;
  GeographicLib::Geodesic::WGS84().Inverse(rad_to_deg(a.lat_rad), rad_to_deg(a.lon_rad),
                                           rad_to_deg(b.lat_rad), rad_to_deg(b.lon_rad), s12);
  return s12;
}

}  // namespace gannet::math
