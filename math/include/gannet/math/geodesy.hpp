#pragma once
// WGS-84 geodetic positions and the mission's local NED tangent plane (math/frames.hpp: x north,
// y east, z down) about the plan origin. The conversions go through earth-centred earth-fixed
// coordinates with GeographicLib's exact geocentric transformation (no flat-earth or spherical
// approximation), so a round trip is exact to well below a millimetre at any range, and the
// plane's coordinates are exact tangent-plane coordinates: over tens of kilometres they differ
// from distances along the ellipsoid only by the curvature of the earth (z grows as d²/2R).

#include "gannet/math/types.hpp"

namespace gannet::math {

/// A WGS-84 position: geodetic latitude and longitude (north and east positive) and height
/// above the ellipsoid (not above mean sea level: add the geoid separation NMEA GGA reports).
struct GeodeticPosition {
  double lat_rad = 0.0;
  double lon_rad = 0.0;
  double height_m = 0.0;
};

/// The local NED tangent plane at an origin. Construction validates nothing beyond finite
/// values; conversions are noexcept, allocation-free, about 0.1 µs.
class LocalTangentPlane {
 public:
  explicit LocalTangentPlane(const GeodeticPosition& origin) noexcept;

  /// NED coordinates (metres) of `p` in this plane.
  Vec3 to_ned(const GeodeticPosition& p) const noexcept;
  /// Horizontal part (north, east) of to_ned for a point at the origin's height.
  Vec2 to_ned_horizontal(double lat_rad, double lon_rad) const noexcept;
  /// The geodetic position of NED coordinates `ned_m`.
  GeodeticPosition to_geodetic(const Vec3& ned_m) const noexcept;

  const GeodeticPosition& origin() const noexcept { return origin_; }

 private:
  GeodeticPosition origin_;
  Vec3 origin_ecef_m_ = Vec3::Zero();
  Mat3 ecef_to_ned_ = Mat3::Identity();
};

/// Distance along the WGS-84 ellipsoid between two positions (heights ignored), metres
/// (GeographicLib Geodesic::Inverse; accurate to nanometres).
double geodesic_distance_m(const GeodeticPosition& a, const GeodeticPosition& b) noexcept;

}  // namespace gannet::math
